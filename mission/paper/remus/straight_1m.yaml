# Fig. 5 with REMUS 100 vehicles at 1.5 m/s: straight line, initial position error 1 m at four angles.
name: remus-straight-1m
description: "Fig. 5 with REMUS 100 vehicles at 1.5 m/s: straight line, initial position error 1 m at four angles."
seed: 1
timing:
  duration_s: 120
  control_dt_s: 0.1
channel: perfect
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: los
    initial: {x: 0, y: 0, z: 10, psi: 0, u: 1.5}
  - id: e0
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 1.0000, y: 2.0000, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: e90
    role: follower
    model: Remus100
    leader: leader
    initial: {x: 0.0000, y: 3.0000, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: e180
    role: follower
    model: Remus100
    leader: leader
    initial: {x: -1.0000, y: 2.0000, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
  - id: e270
    role: follower
    model: Remus100
    leader: leader
    initial: {x: -0.0000, y: 1.0000, z: 10, psi: 0, u: 1.5}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10, horizon_s: 5}
    estimator: {kind: paper}
leader_trajectory:
  type: line
  start: [0, 0]
  heading: 0
  speed: 1.5
  depth: 10
