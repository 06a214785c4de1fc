"""ROS 2 names, topics and frames for the fleet, and the NED/FRD <-> ENU/FLU conversions (pure).

The simulator works in NED with body frames FRD (Fossen's convention, like the FMUs); ROS 2 works in
ENU with body frames FLU (REP 103), with a `map` world frame and one `<id>/base_link` per vehicle
(REP 105). Everything that crosses into ROS 2 (live topics, exported bags) or comes back from it (a ROS 2
vehicle's odometry, a field bag) goes through these functions, so the two directions cannot disagree.

Conversions (REP 103): ENU position (east, north, up) = (y, x, -z) of NED; a FLU body's yaw is
pi/2 - psi, its pitch is -theta and its roll phi; FLU body velocities are (u, -v, -w), body rates
(p, -q, -r).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

MAP_FRAME = "map"
"""The world frame of every pose we publish or read (REP 105), ENU."""

CLOCK_TOPIC = "/clock"
MARKERS_TOPIC = "/formation/markers"

_INVALID = re.compile(r"[^A-Za-z0-9_]")
_REPEATED_UNDERSCORES = re.compile(r"__+")


def ros_name(vehicle_id: str) -> str:
    """The ROS 2 name token for a vehicle id.

    Mission ids are letters, digits, '-' and '_'; a ROS 2 name token is letters, digits and single
    underscores, not starting with a digit. So '-' becomes '_', repeated underscores collapse to
    one, a trailing underscore goes, and an id that starts with a digit gets a 'v' in front
    ('2-b' -> 'v2_b'). `ros_names` checks that a fleet's names stay distinct.
    """
    name = _REPEATED_UNDERSCORES.sub("_", _INVALID.sub("_", vehicle_id)).strip("_")
    if not name:
        name = "v"
    if name[0].isdigit():
        name = "v" + name
    return name


# A ROS 2 namespace: tokens of letters, digits and underscores (not starting with a digit), joined by '/'.
_NAMESPACE = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")


def is_namespace(text: str) -> bool:
    """Whether `text` is a ROS 2 namespace a mission may give ('auv1', '/team/auv1')."""
    return bool(_NAMESPACE.fullmatch(text))


def absolute_namespace(text: str) -> str:
    """A namespace as an absolute ROS 2 name ('auv1' -> '/auv1')."""
    return "/" + text.strip("/")


def ros_names(vehicle_ids: Iterable[str]) -> dict[str, str]:
    """`ros_name` of every id of a fleet; ValueError when two ids map to the same ROS 2 name."""
    names: dict[str, str] = {}
    taken: dict[str, str] = {}
    for vid in vehicle_ids:
        name = ros_name(vid)
        if name in taken:
            raise ValueError(
                f"vehicles {taken[name]!r} and {vid!r} both become the ROS 2 name {name!r}: rename one"
            )
        taken[name] = vid
        names[vid] = name
    return names


@dataclass(frozen=True)
class VehicleTopics:
    """The ROS 2 topics and frames of one vehicle of the fleet."""

    name: str

    @property
    def odom(self) -> str:
        """True pose and velocity, `nav_msgs/msg/Odometry`."""
        return f"/{self.name}/odom"

    @property
    def believed_odom(self) -> str:
        """What the vehicle's modelled navigation believes, `nav_msgs/msg/Odometry`."""
        return f"/{self.name}/believed/odom"

    @property
    def leader_pose(self) -> str:
        """Leader poses the follower's modem delivered, `geometry_msgs/msg/PoseStamped`, stamped with
        the pose's own time (so stamp vs. receive time is the age of information)."""
        return f"/{self.name}/leader_pose"

    @property
    def base_link(self) -> str:
        """The vehicle's body frame (FLU)."""
        return f"{self.name}/base_link"


def topics_for(vehicle_id: str) -> VehicleTopics:
    """The topics of a vehicle, by mission id."""
    return VehicleTopics(ros_name(vehicle_id))


# ------------------------------------------------------------------------------------------------
# NED/FRD <-> ENU/FLU
# ------------------------------------------------------------------------------------------------

# The elementwise conversions take scalars (live topics) or arrays (bags) alike.
Scalars = TypeVar("Scalars", float, np.ndarray)


def ned_to_enu(x: Scalars, y: Scalars, z: Scalars) -> tuple[Scalars, Scalars, Scalars]:
    """A NED position (north, east, down) as ENU (east, north, up)."""
    return y, x, -z


def enu_to_ned(e: Scalars, n: Scalars, u: Scalars) -> tuple[Scalars, Scalars, Scalars]:
    """An ENU position as NED."""
    return n, e, -u


def yaw_ned_to_enu(psi: Scalars) -> Scalars:
    """A NED heading (clockwise from north) as an ENU yaw (counter-clockwise from east)."""
    return math.pi / 2.0 - psi


def yaw_enu_to_ned(yaw: Scalars) -> Scalars:
    """An ENU yaw as a NED heading (not wrapped)."""
    return math.pi / 2.0 - yaw


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation R = Rz(yaw) Ry(pitch) Rx(roll), as ROS's tf2 builds it."""
    cr, sr = math.cos(roll / 2.0), math.sin(roll / 2.0)
    cp, sp = math.cos(pitch / 2.0), math.sin(pitch / 2.0)
    cy, sy = math.cos(yaw / 2.0), math.sin(yaw / 2.0)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def rpy_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Roll, pitch and yaw of the rotation of quaternion (x, y, z, w), the inverse of `quaternion_from_rpy`.

    ROS asks for unit quaternions, but a message's is often a little off (float32 arithmetic, a
    driver that does not normalise): the angles are those of its direction, as tf2's `Matrix3x3`
    reads them (products scaled by 2 / |q|^2), so a quaternion 1 % long gives the same yaw as the
    unit one instead of one up to a degree off. Raises `ValueError` for a quaternion of length 0
    (an orientation left unset) or one that is not finite.
    """
    d = x * x + y * y + z * z + w * w
    if not (d > 0.0 and math.isfinite(d)):
        raise ValueError(f"the quaternion ({x:g}, {y:g}, {z:g}, {w:g}) is not a rotation")
    s = 2.0 / d
    roll = math.atan2(s * (w * x + y * z), 1.0 - s * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, s * (w * y - z * x))))
    yaw = math.atan2(s * (w * z + x * y), 1.0 - s * (y * y + z * z))
    return roll, pitch, yaw


def attitude_ned_to_enu(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The orientation quaternion (x, y, z, w) of an FLU body in ENU for NED/FRD Euler angles."""
    return quaternion_from_rpy(phi, -theta, yaw_ned_to_enu(psi))


def attitude_enu_to_ned(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """NED/FRD Euler angles (phi, theta, psi) of an FLU body's ENU orientation quaternion."""
    roll, pitch, yaw = rpy_from_quaternion(x, y, z, w)
    return roll, -pitch, yaw_enu_to_ned(yaw)


def body_frd_to_flu(a: Scalars, b: Scalars, c: Scalars) -> tuple[Scalars, Scalars, Scalars]:
    """A body-frame vector (velocity or rate) from FRD to FLU; the map is its own inverse."""
    return a, -b, -c


def _scales(x: np.ndarray, y: np.ndarray, z: np.ndarray, w: np.ndarray) -> np.ndarray:
    """2 / |q|^2 of arrays of quaternions (`rpy_from_quaternion`), NaN where one is not a rotation."""
    d = x * x + y * y + z * z + w * w
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((d > 0.0) & np.isfinite(d), 2.0 / d, np.nan)


def attitude_enu_to_ned_arrays(x: np.ndarray, y: np.ndarray, z: np.ndarray,
                               w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Array form of `attitude_enu_to_ned`: NED/FRD (phi, theta, psi) of FLU orientations in ENU
    (NaN where a quaternion is not a rotation)."""
    s = _scales(x, y, z, w)
    roll = np.arctan2(s * (w * x + y * z), 1.0 - s * (x * x + y * y))
    pitch = np.arcsin(np.clip(s * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(s * (w * z + x * y), 1.0 - s * (y * y + z * z))
    return roll, -pitch, yaw_enu_to_ned(yaw)
