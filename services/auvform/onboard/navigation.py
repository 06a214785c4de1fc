"""What an agent asks of its vehicle's navigation at every control tick (pure: no I/O).

`OnboardNavigation` turns the vehicle's true state into the pose it believes, measures a one-way-
travel-time range from every frame it decodes, and applies the USBL fixes another vehicle sends it.
An agent has one only when its vehicle's navigation is not perfect or its leader estimator fuses
ranges (`make_onboard_navigation`), so that other runs do exactly what they did. The agent's receiver
hands it every frame heard and every delivery (`comms.receiver.Receiver.observe`).

USBL fixes from another vehicle (the smallest mechanism that keeps them honest): every `interval_s`
the source measures this vehicle and puts the fix in its next frame, the first it transmits in a new
interval. The fix is what the source believes of its own position plus the measured offset to this
vehicle, so it carries the source's navigation error. It reaches this vehicle only if that frame is
delivered to it, when it is delivered: a frame lost, collided or out of range loses the fix, a late
frame brings it late (it is compared with this vehicle's estimate of the frame's time). Which frame
carries a fix is decided as frames are heard on the medium, in each sender's send order, so the
outcome does not depend on when the agent takes them. The fix's bits are not added to the frame's
airtime (a USBL reply is a few bytes).
"""

from __future__ import annotations

import math

import numpy as np

from auvform.config.schema import Mission
from auvform.messages import NAVIGATION_DTYPE, RANGE_DTYPE, AcousticFrame, BatchKind
from auvform.navigation.navigator import Navigator
from auvform.navigation.params import NavigationSpec
from auvform.navigation.ranging import measured_range
from auvform.state import Pose

# Ingested frames remembered for their delivery (true range, fix) are dropped once this much older.
_FORGET_AFTER_S = 120.0


class _Heard:
    """What was known when a frame was heard: the true range and, if it carries one, a USBL fix."""

    __slots__ = ("fix", "t_tx", "true_range")

    def __init__(self, t_tx: float, true_range: float, fix: tuple[float, float, float] | None) -> None:
        self.t_tx = t_tx
        self.true_range = true_range
        self.fix = fix  # (source's error north, east, slant range) or None


class OnboardNavigation:
    """One vehicle's navigation as its agent runs it (module docstring)."""

    def __init__(self, mission: Mission, vehicle_id: str) -> None:
        spec = mission.vehicle(vehicle_id).navigation
        self.spec: NavigationSpec = spec
        self.address = mission.address(vehicle_id)
        self.dt = mission.timing.control_dt_s
        self.navigator = Navigator(spec, mission.seed, self.address, self.dt)
        self._specs = [v.navigation for v in mission.vehicles]
        self._sound_speed = mission.channel.sound_speed
        usbl = spec.fixes.usbl
        self._usbl = usbl if usbl is not None and not usbl.from_station else None
        self.fix_source = mission.address(self._usbl.source) if self._usbl is not None else -1
        self._source_last_tx = 0.0
        self._heard: dict[tuple[int, int, int], _Heard] = {}
        self._prune_at = 4096
        self._ranges: list[tuple[float, ...]] = []
        # Ranges measured from the deliveries of the current tick, by frame: a range-fusing estimator
        # takes its leader's (the agent clears them every tick).
        self.recent_ranges: dict[tuple[int, int, int], float] = {}

    @staticmethod
    def key(frame: AcousticFrame) -> tuple[int, int, int]:
        """A frame's identity (seq alone wraps)."""
        return frame.sender, frame.seq, round(frame.t_tx * 1000.0)

    def pose(self, t: float, st: tuple[float, ...], current: tuple[float, float] | None = None) -> Pose:
        """The pose the vehicle believes at a control tick, from its true state (x y z phi theta psi ...)
        and the current (north, east; m/s) it moved in over the step now ending (None: still water)."""
        return self.navigator.step(t, st, current)

    def heard(self, frame: AcousticFrame, own_x: float, own_y: float, own_z: float) -> None:
        """A frame heard on the medium (every frame of every sender, in each sender's send order), the
        receiver being where the modem placed it."""
        origin = frame.origin or (frame.x, frame.y, frame.z)
        true_range = math.dist(origin, (own_x, own_y, own_z))
        fix = None
        if frame.sender == self.fix_source and self._usbl is not None:
            interval = self._usbl.interval_s
            epoch = math.floor(frame.t_tx / interval + 1e-9)
            if epoch > math.floor(self._source_last_tx / interval + 1e-9):
                fix = (frame.x - origin[0], frame.y - origin[1], true_range)
            self._source_last_tx = frame.t_tx
        self._heard[self.key(frame)] = _Heard(frame.t_tx, true_range, fix)
        if len(self._heard) > self._prune_at:  # frames never delivered (lost) stay until pruned
            cutoff = frame.t_tx - _FORGET_AFTER_S
            self._heard = {k: h for k, h in self._heard.items() if h.t_tx >= cutoff}
            self._prune_at = max(4096, 2 * len(self._heard))

    def delivered(self, frame: AcousticFrame, t_delivery: float) -> None:
        """A frame decoded at `t_delivery`: log its range (without a sound speed there is none to
        measure), apply the fix it carries (if any)."""
        heard = self._heard.pop(self.key(frame), None)
        if heard is None:
            return
        c = self._sound_speed
        if c is not None:
            # Timed at the first symbol's detection: the channel's jitter (decoding delay) does not enter.
            rng = measured_range(c, frame.t_tx, frame.t_tx + heard.true_range / c, self._specs[frame.sender],
                                 self.spec)
            self._ranges.append((t_delivery, frame.sender, frame.seq, frame.t_tx, rng, heard.true_range))
            self.recent_ranges[self.key(frame)] = rng
        if heard.fix is not None:
            ex, ey, slant = heard.fix
            usbl = self._usbl
            assert usbl is not None  # only a fix source's frames carry fixes
            self.navigator.apply_remote_fix(round(frame.t_tx / self.dt), ex, ey, slant,
                                            usbl.range_fraction, usbl.floor_m)

    def believed_at_arrival(self, frame: AcousticFrame) -> tuple[float, float, float]:
        """Where the vehicle believed it was when `frame` reached it (the tick after it was sent,
        the position the modem uses)."""
        return self.navigator.believed_at(round(frame.t_tx / self.dt) + 1)

    def take_telemetry(self) -> list[tuple[int, np.ndarray]]:
        """Rows since the last call as (BatchKind, rows): the believed pose per tick, the ranges."""
        out: list[tuple[int, np.ndarray]] = []
        rows = self.navigator.rows
        if rows:
            out.append((BatchKind.NAVIGATION, np.array(rows, dtype=NAVIGATION_DTYPE)))
            rows.clear()
        if self._ranges:
            out.append((BatchKind.RANGE, np.array(self._ranges, dtype=RANGE_DTYPE)))
            self._ranges.clear()
        return out


def make_onboard_navigation(mission: Mission, vehicle_id: str) -> OnboardNavigation | None:
    """The vehicle's onboard navigation, or None if it knows its pose exactly (perfect navigation)
    and measures no ranges (its estimator does not fuse them)."""
    spec = mission.vehicle(vehicle_id)
    if spec.navigation.perfect and not spec.estimator.fuse_range:
        return None
    return OnboardNavigation(mission, vehicle_id)
