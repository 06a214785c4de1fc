"""What a vehicle's navigation is made of: the mission schema of `vehicles[].navigation`.

`kind: perfect` (the default) means the vehicle knows its pose exactly, as every mission did before
navigation was modelled. `kind: dead_reckoning` integrates a DVL and a heading sensor at the control
rate (`auvform.navigation.dead_reckoning`), with the errors below, and corrects the estimate with the
position fixes of `fixes` (`auvform.navigation.filter`).

Constant errors (the DVL scale factor, the heading bias) are drawn once per vehicle from its own
random stream with the given standard deviations, as a batch of vehicles off the same calibration
would have; white errors are drawn every control tick. Angles accept radians or "0.5deg".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from auvform.validation import finite, require

STATION = "station"
"""`usbl.source` value for a surface station (a ship or a buoy): its fixes are out of band."""


def _non_negative(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        require(math.isfinite(value) and value >= 0.0, name, f"must be a finite number >= 0 (got {value})")


def _positive(obj: object, *names: str) -> None:
    for name in names:
        value = getattr(obj, name)
        require(math.isfinite(value) and value > 0.0, name, f"must be a finite number > 0 (got {value})")


@dataclass(frozen=True)
class GpsFixSpec:
    """GPS fixes while the vehicle is at the surface: one every `interval_s` while its true depth is at
    most `max_depth_m`, with a horizontal error of `sigma_m` (1 sigma per axis)."""

    interval_s: float = 1.0
    sigma_m: float = 3.0
    max_depth_m: float = 0.5

    def __post_init__(self) -> None:
        _positive(self, "interval_s", "sigma_m")
        _non_negative(self, "max_depth_m")


@dataclass(frozen=True)
class UsblFixSpec:
    """USBL fixes every `interval_s` from `source`: "station" (a surface station at `station`, NED m,
    out of band: the fix is applied when it is made) or a vehicle id (the source measures this
    vehicle and tells it over the acoustic link: the fix rides on the source's next frame and is
    late, lost or collides with it). The horizontal error is `range_fraction` of the slant range plus
    `floor_m` (1 sigma per axis); a vehicle source adds its own navigation error."""

    source: str = STATION
    interval_s: float = 10.0
    range_fraction: float = 0.01
    floor_m: float = 0.5
    station: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        require(bool(self.source), "source", "must name a vehicle or be 'station'")
        _positive(self, "interval_s")
        _non_negative(self, "range_fraction", "floor_m")
        require(self.range_fraction > 0.0 or self.floor_m > 0.0, "floor_m",
                "a fix needs an error: give range_fraction or floor_m > 0")
        require(all(math.isfinite(v) for v in self.station), "station",
                f"must be finite (got {self.station})")

    @property
    def from_station(self) -> bool:
        """Whether the fixes come from a surface station (out of band) rather than a vehicle."""
        return self.source == STATION


@dataclass(frozen=True)
class FixesSpec:
    """The position fixes a vehicle gets (none by default)."""

    gps: GpsFixSpec | None = None
    usbl: UsblFixSpec | None = None


@dataclass(frozen=True)
class NavigationSpec:
    """One vehicle's navigation sensors and fixes (see the module docstring).

    DVL: `dvl` says what it measures the velocity against: `bottom_track` (the seabed: velocity over ground,
    the default) or `water_track` (the water: velocity through it, so that dead reckoning drifts with the
    current, which the vehicle does not know). `dvl_noise_mps` white velocity noise (m/s, 1 sigma per
    horizontal body axis), `dvl_scale_sigma` the spread of the vehicle's constant scale-factor error (a
    fraction: 0.002 is 0.2 %). Heading: `heading_bias_sigma` the spread of its constant bias,
    `heading_noise` white noise (angles, 1 sigma). `depth_noise_m` white noise of the pressure sensor (1
    sigma). Clock: `clock_offset_s` and `clock_drift_ppm` set the vehicle's clock (its time reads
    t + offset + drift * t): they bias the one-way-travel-time ranges it measures and those measured
    to it.
    """

    kind: Literal["perfect", "dead_reckoning"] = "perfect"
    dvl: Literal["bottom_track", "water_track"] = "bottom_track"
    dvl_noise_mps: float = 0.0
    dvl_scale_sigma: float = 0.0
    heading_bias_sigma: float = 0.0
    heading_noise: float = 0.0
    depth_noise_m: float = 0.0
    clock_offset_s: float = 0.0
    clock_drift_ppm: float = 0.0
    fixes: FixesSpec = field(default_factory=FixesSpec)

    def __post_init__(self) -> None:
        _non_negative(self, "dvl_noise_mps", "dvl_scale_sigma", "heading_bias_sigma", "heading_noise",
                      "depth_noise_m")
        for name in ("clock_offset_s", "clock_drift_ppm"):
            finite(name, getattr(self, name))
        require(self.dvl_scale_sigma < 0.5, "dvl_scale_sigma", f"must be < 0.5 (got {self.dvl_scale_sigma})")
        if self.kind == "perfect":
            # A perfect navigator ignores sensors: parameters given with it are a mistake to flag.
            errors = ("dvl_noise_mps", "dvl_scale_sigma", "heading_bias_sigma", "heading_noise",
                      "depth_noise_m")
            given = [n for n in errors if getattr(self, n) != 0.0]
            require(not given, given[0] if given else "kind",
                    "only used with kind: dead_reckoning (kind is perfect)")
            require(self.dvl == "bottom_track", "dvl",
                    "only used with kind: dead_reckoning (kind is perfect)")
            require(self.fixes == FixesSpec(), "fixes",
                    "only used with kind: dead_reckoning (kind is perfect)")

    @property
    def perfect(self) -> bool:
        """Whether the vehicle knows its pose exactly (no navigation model runs)."""
        return self.kind == "perfect"

    def clock_error_s(self, t: float) -> float:
        """How far the vehicle's clock is ahead of simulation time `t` (s)."""
        return self.clock_offset_s + self.clock_drift_ppm * 1e-6 * t
