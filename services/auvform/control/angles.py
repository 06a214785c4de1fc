"""Angle helpers shared by the trajectories, estimators and controllers (radians, NED yaw)."""

from __future__ import annotations

import math

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle to (-pi, pi] (so that pi and -pi both map to +pi); one inside is returned as is."""
    if -math.pi < angle <= math.pi:
        return angle
    a = math.fmod(angle + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi
