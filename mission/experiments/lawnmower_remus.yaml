# Base mission of the link-degradation study (link_degradation.yaml): a leader and two REMUS 100
# followers line abreast fly lawnmower survey legs (two 180 degree turns of 40 m radius, one to port, one
# to starboard) over a TDMA acoustic link of Micro-Modem PSK modems. The study overrides the cycle, the
# loss and the followers' estimator or controller.
#
# Why these numbers: with l_d = 8 m the inner follower turns on a 32 m radius (1.2 m/s), well above the
# REMUS 100's ~20 m minimum turning radius, and the outer one on 48 m (1.8 m/s, below its 2.55 m/s top
# speed), so the errors measured come from what the followers know of the leader, not from the vehicle's
# limits. At a 1 s cycle each of the 3 slots (0.33 s) holds the 0.2 s guard + 42 ms of airtime.
name: lawnmower-remus
description: >
  Lawnmower survey legs (line, 180 degree turn to port, line, 180 degree turn to starboard, line) at
  1.5 m/s and 10 m depth, 300 s. Two followers hold line abreast 8 m either side of the leader
  (l-alpha controller, paper gains Kv = 1, Kw = 10, 5 s horizon, paper estimator). The link: 5 kbit/s
  PSK modems (42 ms airtime), TDMA with a 2 s cycle for the three vehicles, 0.2 s guard, 0.1 s jitter,
  no loss.
seed: 100
timing:
  duration_s: 300
  control_dt_s: 0.1
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: los
    initial: {x: 0, y: 0, z: 10, psi: 0, u: 1.5}
  - id: f1
    role: follower
    model: Remus100
    leader: leader
    initial: {x: -1, y: 8, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 8, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: f2
    role: follower
    model: Remus100
    leader: leader
    initial: {x: -1, y: -8, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 8, alpha_d: -pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
leader_trajectory:
  type: blended
  start: [0, 0]
  heading: 0
  speed: 1.5
  depth: 10
  segments:
    - {type: line, length: 60}
    - {type: turn, radius: 40, direction: port}
    - {type: line, length: 60}
    - {type: turn, radius: 40, direction: starboard}
    - {type: line, length: 80}
channel:
  preset: micromodem_psk
  tdma: {cycle_s: 2, guard_s: 0.2}
  jitter_s: 0.1
  loss: {model: none}
