"""Vehicle state types shared by the vehicle wrapper, the controllers and the messages.

Frames: positions are NED (x north, y east, z down, metres); angles are Euler angles in radians with
yaw `psi` measured from north, positive clockwise seen from above (towards east). Body velocities are
`u v w` (surge, sway, heave) and `p q r` (roll, pitch, yaw rates).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple


class Pose(NamedTuple):
    """A timestamped pose in the NED frame (simulation time `t` in seconds).

    A NamedTuple, as the other per-tick values: several are built every control tick, and a tuple
    is built several times faster than a frozen dataclass.
    """

    t: float
    x: float
    y: float
    z: float
    psi: float
    phi: float = 0.0
    theta: float = 0.0


@dataclass(frozen=True, slots=True)
class BodyVelocity:
    """Body-frame linear (m/s) and angular (rad/s) velocity."""

    u: float
    v: float
    w: float
    p: float
    q: float
    r: float


class AutopilotCommand(NamedTuple):
    """What a trajectory planner hands to the vehicle's low-level controller (FMU autopilot inputs)."""

    u_ref: float
    r_ref: float
    z_ref: float
