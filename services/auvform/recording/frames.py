"""NED to ENU conversion for display (Foxglove's 3D panel expects ENU with FLU bodies, REP-103).

Our data is NED with FRD bodies (x forward, y starboard, z down). For display:
position x_enu = y_ned, y_enu = x_ned, z_enu = -z_ned; orientation
q_enu_flu = q(NED->ENU) * q_ned_frd(phi, theta, psi) * q(FLU->FRD).
"""

from __future__ import annotations

import math

from auvform.ros.conventions import quaternion_from_rpy

_H = math.sqrt(0.5)
# Both frame changes are half turns: NED->ENU about the axis (1, 1, 0)/sqrt(2), FLU->FRD about x.
_Q_NED_TO_ENU = (_H, _H, 0.0, 0.0)
_Q_FLU_TO_FRD = (1.0, 0.0, 0.0, 0.0)

Quaternion = tuple[float, float, float, float]
"""(x, y, z, w), the order Foxglove uses."""


def ned_to_enu(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A NED position (north, east, down) as ENU (east, north, up)."""
    return y, x, 0.0 - z  # 0.0 - z, not -z: no -0.0 in the output


def quaternion_multiply(a: Quaternion, b: Quaternion) -> Quaternion:
    """Hamilton product a * b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def ned_euler_to_enu_quaternion(phi: float, theta: float, psi: float) -> Quaternion:
    """Orientation of a vehicle with NED Euler angles as an ENU/FLU quaternion (x, y, z, w), w >= 0."""
    # quaternion_from_rpy(phi, theta, psi): the body (FRD) to NED rotation (ZYX, tf2's order too).
    q = quaternion_multiply(quaternion_multiply(_Q_NED_TO_ENU, quaternion_from_rpy(phi, theta, psi)),
                            _Q_FLU_TO_FRD)
    # q and -q are the same rotation: one sign keeps the output reproducible (and + 0.0 drops -0.0).
    sign = 1.0 if q[3] >= 0.0 else -1.0
    return (sign * q[0] + 0.0, sign * q[1] + 0.0, sign * q[2] + 0.0, sign * q[3] + 0.0)
