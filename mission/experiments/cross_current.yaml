# Base mission of the cross-current study (currents_study.yaml): a REMUS 100 leader and two REMUS 100
# followers line abreast 8 m either side on a straight leg north at 1.5 m/s, in a uniform current
# towards east (across the leg). The study varies the current's speed (0 to 0.5 m/s), the leader's
# guidance (los, ilos) and the link (perfect, or a TDMA PSK link: Micro-Modem PSK, 2 s cycle, 0.2 s
# guard, 0.1 s jitter). Followers fly the paper's l-alpha controller with the paper's estimator and
# ignore the current (current_compensation: none), as the paper's controller does.
name: cross-current
description: >
  A REMUS 100 leader and two followers line abreast (8 m) on a straight leg north at 1.5 m/s and 10 m
  depth, 300 s, in a 0.3 m/s current towards east; leader guidance ilos; TDMA PSK link (2 s cycle).
seed: 500
timing:
  duration_s: 300
  control_dt_s: 0.1
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: ilos
    initial: {x: 0, y: 0, z: 10, psi: 0, u: 1.5}
  - id: f1
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0, y: 8, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 8, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: f2
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0, y: -8, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 8, alpha_d: -pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
leader_trajectory: {type: line, start: [0, 0], heading: 0, speed: 1.5, depth: 10}
environment:
  current: {kind: uniform, speed: 0.3, direction: 90deg}
channel:
  preset: micromodem_psk
  tdma: {cycle_s: 2, guard_s: 0.2}
  jitter_s: 0.1
  loss: {model: none}
