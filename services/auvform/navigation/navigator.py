"""One vehicle's navigation: dead reckoning from its DVL and heading sensor, corrected by fixes.

Called once per control tick with the vehicle's true state (from its FMU), it returns the pose the
vehicle believes it has. The true motion over the last control step, d (north, east), is what the
DVL and the compass see; they report it as

    d_measured = R(delta) (1 + s) d + sigma_v dt n

with s the DVL's scale-factor error, delta = heading bias + heading noise (the compass error during
the step, a rotation clockwise seen from above), n white noise per axis (a white body-frame velocity
error is white in NED too). The estimate integrates d_measured, so its error grows by
d_measured - d per step; with every error zero that increment is exactly 0.0 and the estimate is
exactly the truth. A water-track DVL (`dvl: water_track`) sees d less the current's displacement
c dt over the step instead, so in a current the estimate drifts by -c per second on top of the errors
above (as at sea, where the vehicle does not know the current); bottom track sees d. Depth comes from
the pressure sensor (truth plus white noise) and heading from
the compass (truth plus bias plus noise): neither drifts.

Over a straight run of length D in time T at speed u, the expected squared horizontal error is

    E|e|^2 = (sigma_s^2 + sigma_b^2) D^2 + 2 sigma_v^2 dt T + sigma_h^2 u^2 dt T + (sigma_h^2 D / 2)^2

(scale error along track, bias across it, both growing with distance; velocity and heading noise
random walks growing with the square root of time; and heading noise shortens every measured step
along track by about delta^2 / 2 of its length, a bias that grows with distance), to leading order
in the errors: the figure the tests check over seeds.

Fixes correct the estimate through `PositionFilter`, whose process noise follows the same budget: per
step and axis, sigma_v^2 dt^2 + sigma_h^2 |d|^2 / 2, plus the growth of (sigma_s^2 + sigma_b^2) s^2 / 2
with s the distance travelled since the last fix (the constant errors make the error grow linearly
with distance, not as a random walk).
"""

from __future__ import annotations

import math
from collections import deque

from auvform.messages import FixKind
from auvform.navigation.filter import PositionFilter
from auvform.navigation.params import NavigationSpec
from auvform.navigation.streams import (
    PURPOSE_CONSTANTS,
    PURPOSE_DEPTH,
    PURPOSE_DVL,
    PURPOSE_GPS,
    PURPOSE_HEADING,
    PURPOSE_USBL,
    Normals,
    nav_rng,
)
from auvform.state import Pose

# How many control ticks of its own estimate error a vehicle keeps for fixes that arrive late.
HISTORY_TICKS = 600
_EPS = 1e-9


def usbl_sigma_m(range_fraction: float, floor_m: float, slant_range_m: float) -> float:
    """The error (1 sigma per horizontal axis) of a USBL fix at this slant range."""
    return range_fraction * slant_range_m + floor_m


class Navigator:
    """The believed pose of one vehicle, advanced tick by tick (see the module docstring).

    `seed` is the mission seed and `address` the vehicle's modem address: they seed its streams.
    `step` is called at every control tick from tick 0 on.
    `rows` collects one (t, x, y, z, psi, sigma, fix) tuple per tick: the believed pose, the filter's
    1-sigma error per axis, and the FixKind applied at that tick.
    """

    def __init__(self, spec: NavigationSpec, seed: int, address: int, dt: float) -> None:
        self.spec = spec
        self.dt = dt
        constants = nav_rng(seed, address, PURPOSE_CONSTANTS)
        self.scale_error = spec.dvl_scale_sigma * float(constants.standard_normal())
        self.heading_bias = spec.heading_bias_sigma * float(constants.standard_normal())
        self._dvl = Normals(nav_rng(seed, address, PURPOSE_DVL))
        self._heading = Normals(nav_rng(seed, address, PURPOSE_HEADING))
        self._depth = Normals(nav_rng(seed, address, PURPOSE_DEPTH))
        self._gps_rng = Normals(nav_rng(seed, address, PURPOSE_GPS))
        self._usbl_rng = Normals(nav_rng(seed, address, PURPOSE_USBL))
        self.filter = PositionFilter()
        self._water_track = spec.dvl == "water_track"
        self._prev: tuple[float, float] | None = None
        self._delta = self.heading_bias  # compass error during the step now ending
        self._since_fix_m = 0.0
        self._var_sys = spec.dvl_scale_sigma ** 2 + spec.heading_bias_sigma ** 2
        fixes = spec.fixes
        self._gps = fixes.gps
        self._next_gps = fixes.gps.interval_s if fixes.gps else math.inf
        usbl = fixes.usbl
        self._station = usbl if usbl is not None and usbl.from_station else None
        self._next_station = self._station.interval_s if self._station else math.inf
        # (error north, error east, believed x, y, z) of the last HISTORY_TICKS ticks
        self._history: deque[tuple[float, float, float, float, float]] = deque(maxlen=HISTORY_TICKS)
        self._steps = 0
        self._pending_fix = FixKind.NONE
        self.rows: list[tuple[float, ...]] = []

    def step(self, t: float, st: tuple[float, ...], current: tuple[float, float] | None = None) -> Pose:
        """The believed pose at a control tick, from the true state there (x y z phi theta psi ...).

        `current` is the ocean current (north, east; m/s) the vehicle moved in over the step now ending
        (None: still water). A water-track DVL measures the motion through the water, the true motion
        less the current's; bottom track the true motion.
        """
        spec = self.spec
        x, y = st[0], st[1]
        f = self.filter
        if self._prev is not None:
            dx, dy = x - self._prev[0], y - self._prev[1]
            wx, wy = dx, dy  # what the DVL sees move
            if current is not None and self._water_track:
                wx, wy = dx - current[0] * self.dt, dy - current[1] * self.dt
            delta = self._delta
            c, s = math.cos(delta), math.sin(delta)
            g = 1.0 + self.scale_error
            mx, my = g * (c * wx - s * wy), g * (s * wx + c * wy)
            sv = spec.dvl_noise_mps * self.dt
            if sv > 0.0:
                mx += sv * self._dvl.next()
                my += sv * self._dvl.next()
            step_m = math.hypot(mx, my)
            before = self._since_fix_m
            self._since_fix_m = before + step_m
            q = (sv * sv + 0.5 * spec.heading_noise ** 2 * step_m * step_m
                 + 0.5 * self._var_sys * (self._since_fix_m ** 2 - before * before))
            f.predict(mx - dx, my - dy, q)
        self._prev = (x, y)
        fix = self._pending_fix
        self._pending_fix = FixKind.NONE
        if t + _EPS >= self._next_gps:
            gps = self._gps
            assert gps is not None  # _next_gps is finite only with GPS fixes
            if st[2] <= gps.max_depth_m:
                n = self._gps_rng
                self._apply(gps.sigma_m * n.next() - f.ex, gps.sigma_m * n.next() - f.ey, gps.sigma_m)
                fix = FixKind.GPS
            self._next_gps = (math.floor(t / gps.interval_s + _EPS) + 1) * gps.interval_s
        if t + _EPS >= self._next_station:
            usbl = self._station
            assert usbl is not None  # _next_station is finite only with a station
            sx, sy, sz = usbl.station
            sigma = usbl_sigma_m(usbl.range_fraction, usbl.floor_m, math.dist((x, y, st[2]), (sx, sy, sz)))
            n = self._usbl_rng
            self._apply(sigma * n.next() - f.ex, sigma * n.next() - f.ey, sigma)
            fix = FixKind.USBL_STATION
            self._next_station = (math.floor(t / usbl.interval_s + _EPS) + 1) * usbl.interval_s
        heading_error = self.heading_bias
        if spec.heading_noise > 0.0:
            heading_error += spec.heading_noise * self._heading.next()
        self._delta = heading_error
        z = st[2]
        if spec.depth_noise_m > 0.0:
            z += spec.depth_noise_m * self._depth.next()
        pose = Pose(t, x + f.ex, y + f.ey, z, st[5] + heading_error, st[3], st[4])
        self._history.append((f.ex, f.ey, pose.x, pose.y, z))
        self._steps += 1
        self.rows.append((t, pose.x, pose.y, z, pose.psi, f.sigma_m, fix))
        return pose

    def _apply(self, innovation_x: float, innovation_y: float, sigma: float) -> None:
        self.filter.update(innovation_x, innovation_y, sigma)
        self._since_fix_m = 0.0

    def error_at(self, tick: int) -> tuple[float, float]:
        """The estimate's error (north, east) at an earlier control tick (clamped to those kept)."""
        return self._held(tick)[:2]

    def believed_at(self, tick: int) -> tuple[float, float, float]:
        """The believed position (x, y, z) at an earlier control tick (clamped to those kept)."""
        return self._held(tick)[2:]

    def _held(self, tick: int) -> tuple[float, float, float, float, float]:
        held = len(self._history)
        return self._history[min(max(tick - (self._steps - held), 0), held - 1)]

    def apply_remote_fix(self, tick_fix: int, source_error_x: float, source_error_y: float,
                         slant_range_m: float, range_fraction: float, floor_m: float) -> None:
        """A USBL fix that another vehicle made of this one at `tick_fix` and sent over the link.

        The source measured this vehicle's position relative to its own and added its own estimate,
        so the fix is the truth at `tick_fix` plus the source's navigation error (given) plus the
        USBL's error at that slant range (drawn here). Compared with this vehicle's estimate at
        `tick_fix`; the correction applies from the next tick's row on.
        """
        sigma = usbl_sigma_m(range_fraction, floor_m, slant_range_m)
        ex, ey = self.error_at(tick_fix)
        n = self._usbl_rng
        self._apply(source_error_x + sigma * n.next() - ex, source_error_y + sigma * n.next() - ey, sigma)
        self._pending_fix = FixKind.USBL_VEHICLE
