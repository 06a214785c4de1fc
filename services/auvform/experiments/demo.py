"""`auvsim demo`: fly one vehicle FMU through a short manoeuvre and print its track.

The smallest end-to-end check of a fresh install: the FMU builds, loads in fmpy and flies.
"""

from __future__ import annotations

import math


def run_demo(model: str = "Remus100", duration: float = 60.0, dt: float = 0.1) -> list[tuple[float, ...]]:
    """Dive to 5 m at 1.5 m/s, then turn to starboard at 3 deg/s half-way; print a line every 5 s."""
    from auvform.vehicle import FmuVehicle, fmu_path

    path = fmu_path(model)
    params = {"u0": 1.5, "control_mode": 1.0} if model == "Remus100" else {"u0": 1.5}
    print(f"{model}: {path}")
    print(f"{'t (s)':>7} {'north (m)':>10} {'east (m)':>9} {'depth (m)':>9} {'yaw (deg)':>9} {'u (m/s)':>8}")
    track: list[tuple[float, ...]] = []
    with FmuVehicle(path, params, instance_name=f"demo-{model}") as vehicle:
        n = round(duration / dt)
        for k in range(n + 1):
            t = k * dt
            pose, vel = vehicle.pose(), vehicle.velocity()
            track.append((t, pose.x, pose.y, pose.z, pose.psi, vel.u))
            if k % round(5.0 / dt) == 0:
                print(f"{t:7.1f} {pose.x:10.2f} {pose.y:9.2f} {pose.z:9.2f} {math.degrees(pose.psi):9.1f} "
                      f"{vel.u:8.2f}")
            if k == n:
                break
            r_ref = math.radians(3.0) if t >= duration / 2 else 0.0
            vehicle.set_inputs(1.5, r_ref, 5.0)
            vehicle.step(dt)
    return track
