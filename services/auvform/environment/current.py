"""Ocean current fields: the water velocity (north, east; m/s) at a time, position and depth.

Every kind is a small immutable object with one method, `velocity(t, x, y, z)`: t in seconds from the
mission start, x north and y east of the mission origin and z depth (positive down), all in metres.
The analytic kinds are plain arithmetic over constants derived once, so they cost a microsecond or so
per call (`tests/bench/bench_currents.py` prints the figures) and give the same bits on every host
that has IEEE 754 doubles and a correctly rounded libm for cos and sin at the values used.

`make_current` builds the field of a mission's `environment.current` (None for still water: the
agents then run exactly the code they ran before currents existed). The currents are horizontal: a
vertical component is not modelled.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol

from auvform.environment.spec import CurrentSpec, EnvironmentSpec, direction_vector


class CurrentField(Protocol):
    """What every current kind provides."""

    def velocity(self, t: float, x: float, y: float, z: float) -> tuple[float, float]:
        """The water velocity (north, east; m/s) at time t (s) and NED position x, y, z (m)."""
        ...


class UniformCurrent:
    """The same current everywhere and always."""

    __slots__ = ("east", "north")

    def __init__(self, speed: float, direction: float) -> None:
        self.north, self.east = direction_vector(speed, direction)

    def velocity(self, t: float, x: float, y: float, z: float) -> tuple[float, float]:
        """(north, east) in m/s; the same at every t, x, y, z."""
        return self.north, self.east


class TidalCurrent:
    """A mean flow plus a rectilinear or rotary tide (see `auvform.environment.spec`).

    rectilinear: c(t) = mean + A cos(w t + phase) (cos axis, sin axis)
    rotary:      c(t) = mean + A (cos theta, sin theta), theta = axis +- (w t + phase),
                 + (direction growing, clockwise seen from above in NED) for `clockwise`.
    """

    __slots__ = ("_axis_e", "_axis_n", "_mean_e", "_mean_n", "amplitude", "axis", "omega", "phase",
                 "rotary", "sense")

    def __init__(self, speed: float, direction: float, amplitude: float, period_s: float, phase: float,
                 axis: float, rotary: bool, clockwise: bool) -> None:
        self._mean_n, self._mean_e = direction_vector(speed, direction)
        self.amplitude = amplitude
        self.omega = 2.0 * math.pi / period_s
        self.phase = phase
        self.axis = axis
        self.rotary = rotary
        self.sense = 1.0 if clockwise else -1.0
        self._axis_n, self._axis_e = math.cos(axis), math.sin(axis)

    def velocity(self, t: float, x: float, y: float, z: float) -> tuple[float, float]:
        """(north, east) in m/s at time t; the same at every position."""
        angle = self.omega * t + self.phase
        if self.rotary:
            theta = self.axis + self.sense * angle
            return (self._mean_n + self.amplitude * math.cos(theta),
                    self._mean_e + self.amplitude * math.sin(theta))
        a = self.amplitude * math.cos(angle)
        return self._mean_n + a * self._axis_n, self._mean_e + a * self._axis_e


class ShearedCurrent:
    """A current towards a fixed direction whose speed varies with depth only.

    linear: s(z) = speed + shear z; power: s(z) = speed ((H - z) / H) ^ exponent for z < H, else 0.
    A negative linear speed flows the other way.
    """

    __slots__ = ("_cos", "_sin", "bottom", "exponent", "power", "shear", "speed")

    def __init__(self, speed: float, direction: float, power: bool, shear: float, bottom_depth_m: float,
                 exponent: float) -> None:
        self.speed = speed
        self.shear = shear
        self.power = power
        self.bottom = bottom_depth_m
        self.exponent = exponent
        self._cos, self._sin = math.cos(direction), math.sin(direction)

    def speed_at(self, z: float) -> float:
        """The speed (m/s, signed along the direction) at depth z (m)."""
        if not self.power:
            return self.speed + self.shear * z
        height = self.bottom - max(z, 0.0)
        return self.speed * (height / self.bottom) ** self.exponent if height > 0.0 else 0.0

    def velocity(self, t: float, x: float, y: float, z: float) -> tuple[float, float]:
        """(north, east) in m/s at depth z; the same at every time and horizontal position."""
        s = self.speed_at(z)
        return s * self._cos, s * self._sin


def make_current(environment: EnvironmentSpec, base_dir: Path | None = None) -> CurrentField | None:
    """The current field of a mission's environment; None for still water (no current, or a calm one).

    A gridded file is read here (relative paths from `base_dir`); its problems are ConfigErrors naming
    the file and the variable.
    """
    spec = environment.current
    if spec is None or spec.is_calm:
        return None
    return current_from_spec(spec, base_dir)


def current_from_spec(spec: CurrentSpec, base_dir: Path | None = None) -> CurrentField:
    """The field of one current spec (a calm analytic one included)."""
    if spec.kind == "uniform":
        return UniformCurrent(spec.speed, spec.direction)
    if spec.kind == "tidal":
        return TidalCurrent(spec.speed, spec.direction, spec.amplitude, spec.period_s, spec.phase, spec.axis,
                            spec.tide == "rotary", spec.rotation == "clockwise")
    if spec.kind == "sheared":
        return ShearedCurrent(spec.speed, spec.direction, spec.profile == "power", spec.shear,
                              spec.bottom_depth_m, spec.exponent)
    from auvform.environment.gridded import GriddedCurrent  # deferred: imports xarray

    assert spec.file is not None
    path = Path(spec.file).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    return GriddedCurrent.from_file(path, outside=spec.outside, origin=spec.origin,
                                    start_time=spec.start_time)
