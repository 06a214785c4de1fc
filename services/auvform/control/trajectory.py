"""Leader trajectories built from quintic polynomials (paper section 4.1, eqs. 15-16).

Each position axis is a polynomial `a1 + a2 t + ... + a6 t^5` fixed by position and velocity at three
points (six equations, solved once with numpy at construction). Sampling is pure Python (Horner), so a
trajectory can be sampled every control tick.

Departure from eq. 15: the coefficients are in local time `tau = t - t0` of the piece (the solve itself is
done in `tau / duration`), because powers of an absolute time such as 1000 s ill-condition the system.

Outside [t_start, t_end] every trajectory here is extended the same way: before t_start it holds the
start sample (position and velocity of t_start, stamped with the requested time); after t_end it goes on
in a straight line at the final velocity with zero acceleration and zero yaw rate.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from auvform.errors import ConfigError
from auvform.geometry import wrap_angle

_MIN_SPEED = 1e-9  # below this the heading of the velocity is undefined; psi is reported as 0


class TrajectorySample(NamedTuple):
    """The state of a trajectory at time t (NED; psi = atan2(vy, vx), yaw_rate = d psi / dt).

    A NamedTuple: guidance samples the trajectory a few times every control tick."""

    t: float
    x: float
    y: float
    z: float
    vx: float
    vy: float
    vz: float
    psi: float
    speed: float
    yaw_rate: float
    ax: float
    ay: float


class Trajectory(Protocol):
    """A time-parametrised path: `sample(t)` is defined for every t (see the module docstring)."""

    @property
    def t_start(self) -> float: ...

    @property
    def t_end(self) -> float: ...

    def sample(self, t: float) -> TrajectorySample: ...


def _check_finite(field: str, values: Sequence[float]) -> None:
    for i, v in enumerate(values):
        if not math.isfinite(v):
            raise ConfigError(f"{field}[{i}]", f"must be a finite number (got {v})")


def quintic_through(
    times: Sequence[float], positions: Sequence[float], velocities: Sequence[float]
) -> tuple[float, ...]:
    """Coefficients (a1..a6) of the quintic through three (time, position, velocity) points.

    The polynomial is in local time `tau = t - times[0]`: p(t) = a1 + a2 tau + ... + a6 tau^5.
    """
    for name, seq in (("times", times), ("positions", positions), ("velocities", velocities)):
        if len(seq) != 3:
            raise ConfigError(name, f"needs exactly 3 values (got {len(seq)})")
        _check_finite(name, seq)
    if not times[0] < times[1] < times[2]:
        raise ConfigError("times", f"must increase strictly (got {list(times)})")
    duration = times[2] - times[0]
    rows, rhs = [], []
    for t, p, v in zip(times, positions, velocities, strict=True):
        s = (t - times[0]) / duration
        rows.append([s**k for k in range(6)])
        rhs.append(p)
        rows.append([0.0] + [k * s ** (k - 1) for k in range(1, 6)])
        rhs.append(v * duration)  # d/ds = duration * d/dt
    # Times far apart relative to their size (1e30 s and 1e30 + 30 s), or a piece so short or so long
    # that duration**5 leaves the float range, have no quintic that floating point can hold.
    try:
        b = np.linalg.solve(np.array(rows), np.array(rhs))
        coefficients = tuple(float(b[k]) / duration**k for k in range(6))
    except (np.linalg.LinAlgError, ArithmeticError):
        coefficients = ()
    if not coefficients or not all(math.isfinite(a) for a in coefficients):
        raise ConfigError("times", f"no quintic through times {list(times)} s fits floating point: "
                          "a path's times, lengths or speed out of range")
    return coefficients


class QuinticAxis:
    """One axis of one piece: a quintic in local time, evaluated with Horner's rule."""

    __slots__ = ("_a", "_da", "_dda", "t0")

    def __init__(self, times: Sequence[float], positions: Sequence[float], velocities: Sequence[float]):
        a = quintic_through(times, positions, velocities)
        self.t0 = float(times[0])
        self._a = a
        self._da = tuple(k * a[k] for k in range(1, 6))
        self._dda = tuple(k * (k - 1) * a[k] for k in range(2, 6))

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Position, velocity and acceleration at time t."""
        s = t - self.t0
        a0, a1, a2, a3, a4, a5 = self._a
        d1, d2, d3, d4, d5 = self._da
        e2, e3, e4, e5 = self._dda
        p = ((((a5 * s + a4) * s + a3) * s + a2) * s + a1) * s + a0
        v = (((d5 * s + d4) * s + d3) * s + d2) * s + d1
        acc = ((e5 * s + e4) * s + e3) * s + e2
        return p, v, acc


def _make_sample(t: float, x: float, y: float, z: float, vx: float, vy: float, vz: float,
                 ax: float, ay: float) -> TrajectorySample:
    speed2 = vx * vx + vy * vy
    if speed2 > _MIN_SPEED * _MIN_SPEED:
        psi = math.atan2(vy, vx)
        yaw_rate = (vx * ay - vy * ax) / speed2
    else:
        psi = 0.0
        yaw_rate = 0.0
    return TrajectorySample(t, x, y, z, vx, vy, vz, psi, math.sqrt(speed2), yaw_rate, ax, ay)


class _Piece:
    __slots__ = ("t0", "t1", "x", "y", "z")

    def __init__(self, x: QuinticAxis, y: QuinticAxis, z: QuinticAxis | float, t1: float):
        self.t0 = x.t0
        self.t1 = t1
        self.x = x
        self.y = y
        self.z = z


class _PiecewiseQuintic:
    """A chain of quintic pieces, continuous in position and velocity at the joins."""

    def __init__(self, pieces: list[_Piece]):
        self._pieces = pieces
        self._starts = [p.t0 for p in pieces]
        self._first = self._evaluate(pieces[0], pieces[0].t0)
        self._last = self._evaluate(pieces[-1], pieces[-1].t1)
        # The piece of the last sample and where the next one starts: guidance samples nearby times.
        self._piece, self._piece_until = pieces[0], self._piece_end(0)

    def _piece_end(self, i: int) -> float:
        return self._starts[i + 1] if i + 1 < len(self._starts) else math.inf

    @property
    def t_start(self) -> float:
        """Time of the first point."""
        return self._pieces[0].t0

    @property
    def t_end(self) -> float:
        """Time of the last point."""
        return self._pieces[-1].t1

    @staticmethod
    def _evaluate(piece: _Piece, t: float) -> TrajectorySample:
        x, vx, ax = piece.x.evaluate(t)
        y, vy, ay = piece.y.evaluate(t)
        if isinstance(piece.z, QuinticAxis):
            z, vz, _ = piece.z.evaluate(t)
        else:
            z, vz = piece.z, 0.0
        return _make_sample(t, x, y, z, vx, vy, vz, ax, ay)

    def sample(self, t: float) -> TrajectorySample:
        """The trajectory at time t (held before the start, straight-line extension after the end)."""
        if t <= self._first.t:
            f = self._first
            return TrajectorySample(t, f.x, f.y, f.z, f.vx, f.vy, f.vz, f.psi, f.speed, f.yaw_rate,
                                    f.ax, f.ay)
        if t > self._last.t:
            e = self._last
            h = t - e.t
            return TrajectorySample(t, e.x + e.vx * h, e.y + e.vy * h, e.z + e.vz * h, e.vx, e.vy, e.vz,
                                    e.psi, e.speed, 0.0, 0.0, 0.0)
        piece = self._piece
        if not piece.t0 <= t < self._piece_until:
            i = bisect.bisect_right(self._starts, t) - 1
            piece, self._piece_until = self._pieces[i], self._piece_end(i)
            self._piece = piece
        return self._evaluate(piece, t)


@dataclass(frozen=True, slots=True)
class QuinticPoint:
    """A point a QuinticTrajectory passes through: time, NED position and velocity (depth optional)."""

    t: float
    x: float
    y: float
    vx: float
    vy: float
    z: float = 0.0
    vz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("t", "x", "y", "vx", "vy", "z", "vz"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ConfigError(name, f"must be a finite number (got {value})")


class QuinticTrajectory(_PiecewiseQuintic):
    """x, y and z each a quintic through three points (the paper's construction).

    Points are QuinticPoint or plain (t, x, y, vx, vy[, z, vz]) tuples. With `depth` given the
    trajectory stays at that depth and the points' z and vz are not used. More points are allowed
    in odd numbers (5, 7, ...): pieces then go through points 0-1-2, 2-3-4, ... and share position
    and velocity at the shared points.
    """

    def __init__(self, points: Sequence[QuinticPoint | Sequence[float]], depth: float | None = None):
        pts = [_as_point(i, p) for i, p in enumerate(points)]
        n = len(pts)
        if n < 3 or n % 2 == 0:
            raise ConfigError("points", f"needs 3 points, or an odd number above 3 (got {n})")
        for i in range(1, n):
            if not pts[i].t > pts[i - 1].t:
                raise ConfigError(f"points[{i}].t",
                                  f"times must increase (got {pts[i].t} after {pts[i - 1].t})")
        if depth is not None and not math.isfinite(depth):
            raise ConfigError("depth", f"must be a finite number (got {depth})")
        pieces = []
        for i in range(0, n - 1, 2):
            p = pts[i : i + 3]
            ts = [q.t for q in p]
            z: QuinticAxis | float = (depth if depth is not None
                                      else QuinticAxis(ts, [q.z for q in p], [q.vz for q in p]))
            pieces.append(_Piece(
                QuinticAxis(ts, [q.x for q in p], [q.vx for q in p]),
                QuinticAxis(ts, [q.y for q in p], [q.vy for q in p]),
                z,
                ts[2],
            ))
        super().__init__(pieces)


def _as_point(index: int, p: QuinticPoint | Sequence[float]) -> QuinticPoint:
    if isinstance(p, QuinticPoint):
        return p
    if not 5 <= len(p) <= 7:
        raise ConfigError(f"points[{index}]", f"needs (t, x, y, vx, vy[, z, vz]) (got {tuple(p)})")
    try:
        return QuinticPoint(*(float(v) for v in p))
    except ConfigError as exc:
        raise ConfigError(f"points[{index}].{exc.field}", exc.detail) from None


# --------------------------------------------------------------------------------------------------
# Blended paths (figure 7): straight lines, curves and 180 degree turns
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Line:
    """A straight segment of a blended path."""

    length: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and self.length > 0.0):
            raise ConfigError("length", f"must be a positive finite length in metres (got {self.length})")


@dataclass(frozen=True, slots=True)
class Curve:
    """A circular arc of a blended path; `angle` is signed, positive to starboard (clockwise in NED)."""

    radius: float
    angle: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.radius) and self.radius > 0.0):
            raise ConfigError("radius", f"must be a positive finite radius in metres (got {self.radius})")
        if not (math.isfinite(self.angle) and self.angle != 0.0):
            raise ConfigError("angle", f"must be a non-zero finite angle in radians (got {self.angle})")


Segment = Line | Curve


def line(length: float) -> Line:
    """A straight segment of `length` metres."""
    return Line(length)


def curve(radius: float, angle: float) -> Curve:
    """An arc of `radius` metres turning by `angle` radians (positive to starboard)."""
    return Curve(radius, angle)


def turn(radius: float, direction: str) -> Curve:
    """A 180 degree turn of `radius` metres to "starboard" or "port"."""
    signs = {"starboard": 1.0, "port": -1.0}
    if direction not in signs:
        raise ConfigError("direction", f"must be 'starboard' or 'port' (got {direction!r})")
    return Curve(radius, signs[direction] * math.pi)


def _normal(psi: float) -> tuple[float, float]:
    # Unit vector to starboard of heading psi (NED): the bow rotated by +90 degrees.
    return -math.sin(psi), math.cos(psi)


def _arc_point(x: float, y: float, psi: float, radius: float, turned: float) -> tuple[float, float, float]:
    """Position and heading after turning by `turned` (signed) on an arc that starts at (x, y, psi)."""
    sign = 1.0 if turned > 0.0 else -1.0
    n0x, n0y = _normal(psi)
    n1x, n1y = _normal(psi + turned)
    return x + sign * radius * (n0x - n1x), y + sign * radius * (n0y - n1y), psi + turned


def _piece_through(t: Sequence[float], px: Sequence[float], py: Sequence[float], psis: Sequence[float],
                   speed: float, depth: float) -> _Piece:
    vx = [speed * math.cos(p) for p in psis]
    vy = [speed * math.sin(p) for p in psis]
    return _Piece(QuinticAxis(t, px, vx), QuinticAxis(t, py, vy), depth, t[2])


class BlendedPath(_PiecewiseQuintic):
    """A chain of lines and arcs flown at a constant nominal speed, at constant depth.

    Every segment is realised as quintic pieces in x and y through its start, middle and end points with
    velocities tangent at the nominal speed (an arc of more than 180 degrees is split into pieces of at
    most 180 degrees, each through its own three points). Consecutive segments share their end point
    and end velocity, so the path is continuous in position and velocity; the curvature jumps at the
    changeovers, which is where a follower shows its transients.
    """

    def __init__(self, x: float, y: float, heading: float, speed: float, segments: Sequence[Segment],
                 depth: float = 0.0, t_start: float = 0.0):
        for name, value in (("x", x), ("y", y), ("heading", heading), ("depth", depth), ("t_start", t_start)):
            if not math.isfinite(value):
                raise ConfigError(name, f"must be a finite number (got {value})")
        if not (math.isfinite(speed) and speed > 0.0):
            raise ConfigError("speed", f"must be a positive finite speed in m/s (got {speed})")
        if not segments:
            raise ConfigError("segments", "needs at least one segment")
        pieces: list[_Piece] = []
        changeovers = [t_start]
        t, psi = t_start, heading
        for i, seg in enumerate(segments):
            if isinstance(seg, Line):
                d = seg.length / speed
                ex, ey = x + seg.length * math.cos(psi), y + seg.length * math.sin(psi)
                mx, my = 0.5 * (x + ex), 0.5 * (y + ey)
                pieces.append(_piece_through([t, t + d / 2, t + d], [x, mx, ex], [y, my, ey],
                                             [psi, psi, psi], speed, depth))
                x, y, t = ex, ey, t + d
            elif isinstance(seg, Curve):
                n = max(1, math.ceil(abs(seg.angle) / math.pi - 1e-9))
                step = seg.angle / n
                d = seg.radius * abs(step) / speed
                for _ in range(n):
                    mx, my, mpsi = _arc_point(x, y, psi, seg.radius, step / 2)
                    ex, ey, epsi = _arc_point(x, y, psi, seg.radius, step)
                    pieces.append(_piece_through([t, t + d / 2, t + d], [x, mx, ex], [y, my, ey],
                                                 [psi, mpsi, epsi], speed, depth))
                    x, y, psi, t = ex, ey, epsi, t + d
            else:
                raise ConfigError(f"segments[{i}]", f"must be a line, curve or turn (got {seg!r})")
            changeovers.append(t)
        # Segment boundary times, from the start time to the end time (the paper's "changeover points").
        self.changeover_times: tuple[float, ...] = tuple(changeovers)
        self.final_heading = wrap_angle(psi)
        super().__init__(pieces)


class WaypointPath(_PiecewiseQuintic):
    """A smooth path through (x, y) waypoints at a nominal speed and constant depth.

    Each leg takes chord length / speed and is one quintic piece through the leg's start, the midpoint
    of its chord (velocity along the chord at the nominal speed) and its end. The velocity at an inner
    waypoint comes from its neighbours, (p[i+1] - p[i-1]) / (t[i+1] - t[i-1]) (Catmull-Rom), so the
    path slows down in sharp corners and stops at a full reversal; the first and last waypoints move
    along their leg at the nominal speed.
    """

    def __init__(self, waypoints: Sequence[tuple[float, float]], speed: float, depth: float = 0.0,
                 t_start: float = 0.0):
        if len(waypoints) < 2:
            raise ConfigError("waypoints", f"needs at least 2 waypoints (got {len(waypoints)})")
        for i, (wx, wy) in enumerate(waypoints):
            if not (math.isfinite(wx) and math.isfinite(wy)):
                raise ConfigError(f"waypoints[{i}]", f"must be finite (got {(wx, wy)})")
        if not (math.isfinite(speed) and speed > 0.0):
            raise ConfigError("speed", f"must be a positive finite speed in m/s (got {speed})")
        for name, value in (("depth", depth), ("t_start", t_start)):
            if not math.isfinite(value):
                raise ConfigError(name, f"must be a finite number (got {value})")
        times = [t_start]
        for i in range(1, len(waypoints)):
            length = math.dist(waypoints[i - 1], waypoints[i])
            if length <= 1e-9:
                raise ConfigError(f"waypoints[{i}]", f"repeats the previous waypoint (got {waypoints[i]})")
            times.append(times[-1] + length / speed)
        n = len(waypoints)
        vel = []
        for i in range(n):
            a, b = max(i - 1, 0), min(i + 1, n - 1)
            h = times[b] - times[a]
            vel.append(((waypoints[b][0] - waypoints[a][0]) / h, (waypoints[b][1] - waypoints[a][1]) / h))
        pieces = []
        for i in range(n - 1):
            (x0, y0), (x1, y1) = waypoints[i], waypoints[i + 1]
            t0, t1 = times[i], times[i + 1]
            ts = [t0, 0.5 * (t0 + t1), t1]
            chord_vx, chord_vy = (x1 - x0) / (t1 - t0), (y1 - y0) / (t1 - t0)
            pieces.append(_Piece(
                QuinticAxis(ts, [x0, 0.5 * (x0 + x1), x1], [vel[i][0], chord_vx, vel[i + 1][0]]),
                QuinticAxis(ts, [y0, 0.5 * (y0 + y1), y1], [vel[i][1], chord_vy, vel[i + 1][1]]),
                depth, t1))
        super().__init__(pieces)
