# Paper fig. 7: blended path - a straight line, a curve, then a 180 degree turn, continuous in velocity at the joins.
name: paper-blended
description: "Paper fig. 7: blended path - a straight line, a curve, then a 180 degree turn, continuous in velocity at the joins."
seed: 1
timing:
  duration_s: 110
  control_dt_s: 0.1
channel: perfect
vehicles:
  - id: leader
    role: leader
    model: Unicycle
    initial: {x: 0, y: 0, z: 0, psi: 0, u: 1.0}
  - id: f1
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0.0000, y: 2.0000, z: 0, psi: 0, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
leader_trajectory:
  type: blended
  start: [0, 0]
  heading: 0
  speed: 1.0
  segments:
    - {type: line, length: 30}
    - {type: curve, radius: 20, angle: pi/4}
    - {type: line, length: 15}
    - {type: turn, radius: 8, direction: port}
    - {type: line, length: 10}
