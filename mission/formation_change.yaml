# Line abreast -> column -> line abreast, four vehicles, perfect link (the paper's assumption).
name: formation-change
description: >
  A leader and three followers fly a straight line. They start line abreast, form a column behind
  the leader at t = 100 s and go back to line abreast at t = 200 s.
seed: 1
timing:
  duration_s: 300
  control_dt_s: 0.1
vehicles:
  - id: leader
    role: leader
    model: Unicycle
    initial: {x: 0, y: 0, z: 5, psi: 0, u: 1.0}
  - id: f1
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: -1, y: 4, z: 5, psi: 0, u: 1.0}
    formation: {l_d: 4, alpha_d: pi/2}
  - id: f2
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 1, y: -5, z: 5, psi: 0, u: 1.0}
    formation: {l_d: 4, alpha_d: -pi/2}
  - id: f3
    role: follower
    model: Unicycle
    leader: leader
    initial: {x: 0, y: 9, z: 5, psi: 0, u: 1.0}
    formation: {l_d: 8, alpha_d: pi/2}
leader_trajectory:
  type: line
  start: [0, 0]
  heading: 0
  speed: 1.0
  depth: 5
inflection_points:
  - at: {t: 100}
    label: column
    shape: column
    spacing: 4
  - at: {t: 200}
    label: line abreast
    shape: line_abreast
    spacing: 4
channel: perfect
