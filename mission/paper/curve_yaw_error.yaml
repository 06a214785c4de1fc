# Paper fig. 6: curved trajectory (quintic through three points), initial yaw errors of pi/12, pi/4 and pi/2.
name: paper-curve-yaw-error
description: "Paper fig. 6: curved trajectory (quintic through three points), initial yaw errors of pi/12, pi/4 and pi/2."
seed: 1
timing:
  duration_s: 60
  control_dt_s: 0.1
channel: perfect
vehicles:
  - id: leader
    role: leader
    model: Unicycle
    initial: {x: 0, y: 0, z: 0, psi: 0, u: 1.0}
  - id: yaw15
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 0, psi: pi/12, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
  - id: yaw45
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 0, psi: pi/4, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
  - id: yaw90
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 0, psi: pi/2, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
leader_trajectory:
  type: quintic
  points:
    - {t: 0, x: 0, y: 0, vx: 1.0, vy: 0.0}
    - {t: 30, x: 27, y: 8, vx: 0.8, vy: 0.6}
    - {t: 60, x: 45, y: 30, vx: 0.3, vy: 0.9}
