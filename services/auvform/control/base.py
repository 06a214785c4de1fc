"""Types shared by the follower controllers: formation slot, gains, vehicle limits and the tick output."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

from auvform.control.estimators import LeaderEstimator
from auvform.errors import ConfigError
from auvform.state import AutopilotCommand, Pose


def _require_finite(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        if not math.isfinite(value):
            raise ConfigError(name, f"must be a finite number (got {value})")


@dataclass(frozen=True, slots=True)
class FormationParams:
    """The follower's slot relative to its leader (eqs. 3-4).

    `l_d` is the separation in metres; `alpha_d` the bearing of the follower seen from the leader,
    measured from the leader's bow and positive to starboard (NED, radians): pi/2 is abeam to
    starboard, pi is astern. `depth_offset` is added to the leader's depth (positive = deeper).
    """

    l_d: float
    alpha_d: float
    depth_offset: float = 0.0

    def __post_init__(self) -> None:
        _require_finite(self, "l_d", "alpha_d", "depth_offset")
        if self.l_d <= 0.0:
            raise ConfigError("l_d", f"must be positive (got {self.l_d})")


@dataclass(frozen=True, slots=True)
class Gains:
    """Gains of the improved l-alpha controller (eqs. 9 and 12) and its prediction horizon.

    `horizon` is the paper's time step between two states (the "t+1" of eqs. 3, 5, 6 and the divisor
    of eqs. 9 and 12), in seconds; see departure 1 in auvform.control.lalpha for why it is not the
    control period.
    """

    kv: float = 1.0
    kw: float = 10.0
    horizon: float = 1.0

    def __post_init__(self) -> None:
        _require_finite(self, "kv", "kw", "horizon")
        for name in ("kv", "kw"):
            if getattr(self, name) < 0.0:
                raise ConfigError(name, f"must be >= 0 (got {getattr(self, name)})")
        if self.horizon <= 0.0:
            raise ConfigError("horizon", f"must be positive (got {self.horizon})")


@dataclass(frozen=True, slots=True)
class VehicleLimits:
    """What the vehicle's low-level controller accepts: surge speed range (m/s), |yaw rate| (rad/s).

    `u_cruise` is the speed a controller asks for when it has nothing better to go by.
    """

    u_min: float = 0.0
    u_max: float = 3.0
    r_max: float = 1.0
    u_cruise: float = 1.0

    def __post_init__(self) -> None:
        _require_finite(self, "u_min", "u_max", "r_max", "u_cruise")
        if self.u_max <= self.u_min:
            raise ConfigError("u_max", f"must exceed u_min = {self.u_min} (got {self.u_max})")
        if self.r_max <= 0.0:
            raise ConfigError("r_max", f"must be positive (got {self.r_max})")
        if not self.u_min <= self.u_cruise <= self.u_max:
            raise ConfigError("u_cruise",
                              f"must lie in [{self.u_min}, {self.u_max}] (got {self.u_cruise})")


class ControllerInternals(NamedTuple):
    """A follower controller's view at one tick, in the field order of messages.CONTROLLER_DTYPE.

    `est_*` is the leader estimate for the tick time t and `est_age` the age of the newest leader
    sample; `des_*` the desired point and `drv_*` the driven point (both at t + horizon for the l-alpha
    controller); `d_*` and `psi_*` the quantities of eqs. 7-8 and 10-11. NaN where undefined.
    A NamedTuple rather than a frozen dataclass because one is built every tick, and a frozen
    dataclass with 21 fields costs about 5 us to construct (a NamedTuple under 1 us).
    """

    t: float
    mode: int
    est_x: float
    est_y: float
    est_z: float
    est_psi: float
    est_age: float
    des_x: float
    des_y: float
    des_z: float
    drv_x: float
    drv_y: float
    d_driven: float
    d_desired: float
    psi_driven: float
    psi_desired: float
    l_d: float
    alpha_d: float
    u_ref: float
    r_ref: float
    z_ref: float

    def as_tuple(self, leader_address: int) -> tuple[float | int, ...]:
        """The values as one CONTROLLER_DTYPE row (the leader's address goes after t; -1 if none)."""
        return (self[0], leader_address, *self[1:])


class ControlOutput(NamedTuple):
    """What a follower controller returns each tick: the command and how it got there."""

    command: AutopilotCommand
    internals: ControllerInternals


class FollowerController(Protocol):
    """The interface the agent drives: leader samples in, one command per control tick out."""

    @property
    def estimator(self) -> LeaderEstimator | None:
        """What it believes of its leader (None: it estimates the leader itself, as a ROS 2 node does)."""

    def observe_leader(self, sample: Pose) -> None: ...

    def set_formation(self, params: FormationParams) -> None: ...

    def reset_leader(self) -> None: ...

    def set_leader(self, leader_id: str) -> None: ...

    def step(self, own: Pose, t: float) -> ControlOutput: ...


class LeaderTracking:
    """What every follower controller does with its leader: feed received poses to its estimator,
    hold a formation, and forget the samples when the leader changes.

    Subclasses set `self.estimator` (a LeaderEstimator) and `self.formation` (FormationParams).
    """

    estimator: Any
    formation: FormationParams

    def observe_leader(self, sample: Pose) -> None:
        """A leader pose received over the link (late, irregular or missing ones are fine)."""
        self.estimator.observe(sample)

    def set_formation(self, params: FormationParams) -> None:
        """Hold a new slot from the next tick on."""
        self.formation = params

    def reset_leader(self) -> None:
        """Forget all leader samples."""
        self.estimator.reset()

    def set_leader(self, leader_id: str) -> None:
        """Whom it follows from now on (by id; these controllers need only its samples)."""


def clamp(value: float, lo: float, hi: float) -> float:
    """`value` limited to [lo, hi]."""
    return lo if value < lo else hi if value > hi else value
