"""Benchmark: what one evaluation of each current kind costs (every agent calls it once per tick).

Not a test: run `python tests/bench/bench_currents.py [--calls 200000]`. Prints microseconds per call
of `velocity(t, x, y, z)` at changing positions and times, for the analytic kinds and a gridded field
(time x depth x north x east, 24 x 10 x 50 x 50, written to a temporary NetCDF file and read back).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from auvform.environment.current import current_from_spec
from auvform.environment.spec import CurrentSpec


def _grid(path: Path) -> None:
    import xarray as xr

    t, z = np.linspace(0, 86400, 24), np.linspace(0, 200, 10)
    n, e = np.linspace(-5000, 5000, 50), np.linspace(-5000, 5000, 50)
    T, Z, N, E = np.meshgrid(t, z, n, e, indexing="ij")
    dims = ("time", "depth", "y", "x")
    ds = xr.Dataset(
        {"uo": (dims, 0.3 * np.cos(T / 7000 + N / 900) * np.exp(-Z / 80),
                {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
         "vo": (dims, 0.2 * np.sin(T / 9000 + E / 700), {"standard_name": "northward_sea_water_velocity",
                                                          "units": "m s-1"})},
        coords={"time": ("time", t, {"units": "s"}),
                "depth": ("depth", z, {"units": "m", "positive": "down"}),
                "y": ("y", n, {"units": "m"}), "x": ("x", e, {"units": "m"})})
    ds.to_netcdf(path, engine="h5netcdf")


def time_calls(field, calls: int) -> float:
    """Microseconds per velocity() call, at positions moving like a vehicle's."""
    velocity = field.velocity
    start = time.perf_counter()
    for k in range(calls):
        t = 0.1 * k
        velocity(t, 1.5 * t * 0.01, 100.0 + math.sin(t), 10.0)
    return (time.perf_counter() - start) / calls * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200_000)
    args = parser.parse_args()
    kinds = {
        "uniform": CurrentSpec(kind="uniform", speed=0.3, direction=1.0),
        "tidal rectilinear": CurrentSpec(kind="tidal", speed=0.1, amplitude=0.5, period_s=44714.16),
        "tidal rotary": CurrentSpec(kind="tidal", speed=0.1, amplitude=0.5, tide="rotary"),
        "sheared linear": CurrentSpec(kind="sheared", speed=0.4, shear=-0.01),
        "sheared power": CurrentSpec(kind="sheared", speed=0.4, profile="power", bottom_depth_m=50.0),
    }
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "grid.nc"
        _grid(path)
        fields = {name: current_from_spec(spec) for name, spec in kinds.items()}
        fields["gridded (4-D, hold)"] = current_from_spec(CurrentSpec(kind="gridded", file=str(path)))
        for name, field in fields.items():
            calls = args.calls if not name.startswith("gridded") else max(args.calls // 20, 1000)
            print(f"{name:22s} {time_calls(field, calls):8.2f} us per call")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
