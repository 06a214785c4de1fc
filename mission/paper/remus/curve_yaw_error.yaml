# Fig. 6 with REMUS 100 vehicles: a curve wider than the turning radius, initial yaw errors pi/12, pi/4, pi/2.
name: remus-curve-yaw-error
description: "Fig. 6 with REMUS 100 vehicles: a curve wider than the turning radius, initial yaw errors pi/12, pi/4, pi/2."
seed: 1
timing:
  duration_s: 150
  control_dt_s: 0.1
channel: perfect
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: los
    initial: {x: 0, y: 0, z: 10, psi: 0, u: 1.5}
  - id: yaw15
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 10, psi: pi/12, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: yaw45
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 10, psi: pi/4, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: yaw90
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 10, psi: pi/2, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
leader_trajectory:
  type: quintic
  depth: 10
  points:
    - {t: 0, x: 0, y: 0, vx: 1.5, vy: 0.0}
    - {t: 75, x: 105, y: 25, vx: 1.3, vy: 0.75}
    - {t: 150, x: 185, y: 100, vx: 0.75, vy: 1.3}
