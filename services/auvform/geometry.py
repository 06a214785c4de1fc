"""Formation geometry shared by the controllers, the recorder's scene and the metrics (pure).

Angles are radians, NED yaw. A follower's slot is its leader's position plus
R(psi_L) R(alpha_d) [l_d, 0] in the horizontal plane, at the leader's depth plus `depth_offset`
(the paper's eqs. 3-4). Each rule comes in a scalar form, for the per-tick control path (plain
`math`: a numpy call on one float costs more than the whole formula), and an array form for logs;
the two do the same floating-point operations.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle to (-pi, pi] (so that pi and -pi both map to +pi); one inside is returned as is."""
    if -math.pi < angle <= math.pi:
        return angle
    a = math.fmod(angle + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def wrap_angles(angles: np.ndarray) -> np.ndarray:
    """`wrap_angle` element by element, with the same result for every element."""
    a = np.asarray(angles, dtype=float)
    w = np.fmod(a + math.pi, _TWO_PI)
    w = np.where(w <= 0.0, w + _TWO_PI, w) - math.pi
    return np.where((a > -math.pi) & (a <= math.pi), a, w)


def slot_xy(x_l: float, y_l: float, psi_l: float, l_d: float, alpha_d: float) -> tuple[float, float]:
    """The horizontal NED slot of a follower for one leader pose and formation (scalar form)."""
    bearing = psi_l + alpha_d
    return x_l + l_d * math.cos(bearing), y_l + l_d * math.sin(bearing)


def slot_position(x_l: np.ndarray | float, y_l: np.ndarray | float, z_l: np.ndarray | float,
                  psi_l: np.ndarray | float, l_d: np.ndarray | float, alpha_d: np.ndarray | float,
                  depth_offset: np.ndarray | float) -> tuple[Any, Any, Any]:
    """The NED slot (x, y, z) of a follower for leader poses and formations (array form, broadcast)."""
    a = psi_l + alpha_d
    return x_l + l_d * np.cos(a), y_l + l_d * np.sin(a), z_l + depth_offset
