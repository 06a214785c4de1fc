# The `model:` of a mission vehicle flying KinAuv.py (built to models/KinAuv.fmu beside the mission):
# its own variable names, degrees and ENU, mapped onto the autopilot's roles.
fmu: models/KinAuv.fmu
inputs: {u_ref: speed_set, r_ref: turn_set, z_ref: up_set}
outputs: {x: east, y: north, z: up, psi: yaw_deg, u: speed}
initial: {x: east0, y: north0, z: up0, psi: yaw0, u: speed0}
units: {turn_set: deg/s, yaw_deg: deg, yaw0: deg}
frame: ENU
limits: {u_min: 0.0, u_max: 2.0, r_max: 0.17}
