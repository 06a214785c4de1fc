# Paper fig. 5: straight line, initial position error of 1 m at four angles (l_d = 2, alpha_d = pi/2, Kv = 1, Kw = 10).
name: paper-straight-1m
description: "Paper fig. 5: straight line, initial position error of 1 m at four angles (l_d = 2, alpha_d = pi/2, Kv = 1, Kw = 10)."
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
  - id: e0
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 1.0000, y: 2.0000, z: 0, psi: 0, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
  - id: e90
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0.0000, y: 3.0000, z: 0, psi: 0, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
  - id: e180
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: -1.0000, y: 2.0000, z: 0, psi: 0, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
  - id: e270
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: -0.0000, y: 1.0000, z: 0, psi: 0, u: 1.0}
    formation: {l_d: 2, alpha_d: pi/2}
    controller: {kind: lalpha, kv: 1, kw: 10}
    estimator: {kind: paper}
leader_trajectory:
  type: line
  start: [0, 0]
  heading: 0
  speed: 1.0
