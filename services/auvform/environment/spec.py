"""The mission schema of `environment:`: the water the fleet moves in (see docs/currents.md).

`environment.current` describes one ocean current field that every process of a run evaluates
identically (`auvform.environment.current.make_current`). A mission without it has no current, and
runs exactly as it did before currents existed.

Conventions: NED, like every pose of a mission. A direction is where the water flows *towards*,
clockwise from north (like `psi`), in radians or text such as "90deg". Depth is positive down.

Kinds (the fields each uses; the others must be left out):

- `uniform`: `speed` (m/s) towards `direction`, everywhere and always.
- `tidal`: a mean flow (`speed`, `direction`) plus a tide of `amplitude` (m/s), `period_s` (default the
  principal lunar semidiurnal M2 constituent, 12.4206 h) and `phase` (an angle). `tide: rectilinear`
  (default) flows back and forth along `axis` (the direction of the flood): amplitude * cos(w t +
  phase) along it. `tide: rotary` turns a vector of constant length `amplitude`, pointing towards
  `axis` at w t + phase = 0, `clockwise` (default, as tidal currents on the northern hemisphere's
  shelves do) or `counterclockwise`.
- `sheared`: a profile with depth, flowing towards `direction`. `profile: linear` (default):
  `speed` at the surface, changing by `shear` (m/s per m of depth, 1/s) downwards; `profile: power`:
  the power law of a tidal boundary layer, speed * ((bottom_depth_m - z) / bottom_depth_m) ^
  `exponent` (default 1/7, Soulsby 1997, "Dynamics of Marine Sands", section 3.3), 0 at the bottom
  and below.
- `gridded`: the NetCDF `file` (relative to the mission file) of an ocean model, read at load; see
  `auvform.environment.gridded` for the variables it looks for. `outside: hold` (default) takes the
  value at the nearest edge of the grid for a position or time outside it; `outside: error` stops the
  run there. `origin` (latitude, longitude in degrees; WGS84) places the mission origin on a
  longitude/latitude grid; `start_time` (ISO 8601, UTC) the mission start on a grid whose time axis
  has CF calendar units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

from auvform.validation import finite, non_negative, positive, require

CurrentKind = Literal["uniform", "tidal", "sheared", "gridded"]

M2_PERIOD_S = 44714.16
"""Period of the principal lunar semidiurnal tide M2, 12.4206 h (Pugh & Woodworth 2014, "Sea-Level
Science", table 4.2: 28.984 deg per hour)."""

# Fields each kind uses, beyond `kind` itself.
_KIND_FIELDS: dict[str, tuple[str, ...]] = {
    "uniform": ("speed", "direction"),
    "tidal": ("speed", "direction", "tide", "amplitude", "period_s", "phase", "axis", "rotation"),
    "sheared": ("speed", "direction", "profile", "shear", "bottom_depth_m", "exponent"),
    "gridded": ("file", "outside", "origin", "start_time"),
}


@dataclass(frozen=True)
class GeoOrigin:
    """Where the mission origin is on the Earth: WGS84 latitude and longitude in degrees."""

    latitude: float
    longitude: float

    def __post_init__(self) -> None:
        finite("latitude", self.latitude)
        finite("longitude", self.longitude)
        require(-90.0 < self.latitude < 90.0, "latitude",
                f"must lie in (-90, 90) degrees (got {self.latitude})")
        require(-360.0 <= self.longitude <= 360.0, "longitude",
                f"must lie in [-360, 360] degrees (got {self.longitude})")


@dataclass(frozen=True)
class CurrentSpec:
    """One ocean current field (see the module docstring for what each kind reads).

    Fields a kind does not use must keep their defaults; giving one is reported as a mistake.
    """

    kind: CurrentKind
    speed: float = 0.0
    direction: float = 0.0
    # tidal
    tide: Literal["rectilinear", "rotary"] = "rectilinear"
    amplitude: float = 0.0
    period_s: float = M2_PERIOD_S
    phase: float = 0.0
    axis: float = 0.0
    rotation: Literal["clockwise", "counterclockwise"] = "clockwise"
    # sheared
    profile: Literal["linear", "power"] = "linear"
    shear: float = 0.0
    bottom_depth_m: float = 0.0
    exponent: float = 1.0 / 7.0
    # gridded
    file: str | None = None
    outside: Literal["hold", "error"] = "hold"
    origin: GeoOrigin | None = None
    start_time: str | None = None

    def __post_init__(self) -> None:
        defaults = CurrentSpec.__dataclass_fields__
        used = _KIND_FIELDS[self.kind]
        for f in fields(self):
            if f.name == "kind" or f.name in used:
                continue
            require(getattr(self, f.name) == defaults[f.name].default, f.name,
                    f"not used by kind: {self.kind} (it reads {', '.join(used)})")
        for name in ("speed", "direction", "amplitude", "phase", "axis", "shear"):
            finite(name, getattr(self, name))
        if self.kind in ("uniform", "tidal"):
            non_negative("speed", self.speed)
        if self.kind == "tidal":
            non_negative("amplitude", self.amplitude)
            positive("period_s", self.period_s)
        if self.kind == "sheared":
            require(self.profile == "power" or self.bottom_depth_m == 0.0, "bottom_depth_m",
                    "only used with profile: power")
            require(self.profile == "power" or self.exponent == 1.0 / 7.0, "exponent",
                    "only used with profile: power")
            require(self.profile == "linear" or self.shear == 0.0, "shear", "only used with profile: linear")
            if self.profile == "power":
                non_negative("speed", self.speed)
                positive("bottom_depth_m", self.bottom_depth_m)
                positive("exponent", self.exponent)
        if self.kind == "gridded":
            require(self.file is not None and bool(self.file.strip()), "file",
                    "kind: gridded needs file: the NetCDF file of the current")

    @property
    def is_calm(self) -> bool:
        """Whether the field is identically zero (an analytic kind with every speed zero)."""
        if self.kind == "uniform":
            return self.speed == 0.0
        if self.kind == "tidal":
            return self.speed == 0.0 and self.amplitude == 0.0
        if self.kind == "sheared":
            return self.speed == 0.0 and self.shear == 0.0
        return False


@dataclass(frozen=True)
class EnvironmentSpec:
    """The water the fleet moves in: `current` (None: still water, the default)."""

    current: CurrentSpec | None = None


def direction_vector(speed: float, direction: float) -> tuple[float, float]:
    """(north, east) components of `speed` flowing towards `direction` (clockwise from north)."""
    return speed * math.cos(direction), speed * math.sin(direction)
