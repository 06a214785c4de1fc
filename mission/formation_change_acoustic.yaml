# The same formation change over a realistic acoustic link: REMUS 100 vehicles, 600 bit/s FSK modems
# sharing the medium by TDMA (4 s cycle, 1 s slots with 0.2 s guard), 1-8 s old poses, 5 % loss.
name: formation-change-acoustic
description: >
  Four REMUS 100 vehicles (Fossen's 6-DOF model) in line abreast, then column at t = 150 s, then line
  abreast again at t = 300 s. The leader flies its path by line-of-sight guidance. Poses travel
  over a TDMA acoustic link with propagation delay, airtime, jitter and Bernoulli loss.
seed: 7
timing:
  duration_s: 450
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
    initial: {x: -3, y: 12, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 10, alpha_d: pi/2}
    estimator: {kind: paper}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
  - id: f2
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 2, y: -8, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 10, alpha_d: -pi/2}
    estimator: {kind: paper}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
  - id: f3
    role: follower
    model: Remus100
    leader: leader
    fallback_leader: f1
    initial: {x: 0, y: 22, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 20, alpha_d: pi/2}
    estimator: {kind: paper}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
leader_trajectory:
  type: line
  start: [0, 0]
  heading: 0
  speed: 1.5
  depth: 10
inflection_points:
  - at: {t: 150}
    label: column
    shape: column
    spacing: 10
  - at: {t: 300}
    label: line abreast
    shape: line_abreast
    spacing: 10
channel:
  preset: fsk_600
  tdma: {slot_s: 1.0, guard_s: 0.2}
  jitter_s: 0.1
  loss: {model: bernoulli, p: 0.05}
