# Fig. 7 with REMUS 100 vehicles: line, curve and a 180 degree turn of 40 m radius.
name: remus-blended
description: "Fig. 7 with REMUS 100 vehicles: line, curve and a 180 degree turn of 40 m radius."
seed: 1
timing:
  duration_s: 200
  control_dt_s: 0.1
channel: perfect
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
    initial: {x: 0.0000, y: 2.0000, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
leader_trajectory:
  type: blended
  start: [0, 0]
  heading: 0
  speed: 1.5
  depth: 10
  segments:
    - {type: line, length: 45}
    - {type: curve, radius: 60, angle: pi/4}
    - {type: line, length: 20}
    - {type: turn, radius: 40, direction: port}
    - {type: line, length: 30}
