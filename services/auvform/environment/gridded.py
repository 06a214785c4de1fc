"""A current read from a NetCDF file of an ocean model, interpolated linearly in space and time.

The file is read once, at load, with xarray (NetCDF4/HDF5 files through h5netcdf, NetCDF3 through
SciPy; the optional extra `currents` installs xarray, h5netcdf and pymap3d). What it must hold, in
the way ROMS, HYCOM and Copernicus Marine publish currents:

- two variables with the CF standard names `eastward_sea_water_velocity` and
  `northward_sea_water_velocity` (Copernicus calls them `uo` and `vo`), in m/s (`m s-1`), over the
  same dimensions, without missing values (a land cell cannot be interpolated into);
- each dimension of length > 1 a coordinate found by its standard name (or, failing that, its name):
  `projection_x_coordinate` and `projection_y_coordinate` (m east and north of the mission origin), or
  `longitude` and `latitude` (degrees east and north; the mission's `origin` places the mission
  origin on them, and positions go from NED metres to WGS84 with pymap3d), `depth` (m, positive down)
  and `time` (seconds from the mission start, or CF calendar units with the mission's `start_time`).
  A dimension that is missing, or of length 1, is one along which the field does not vary.

Between grid points the velocity is multilinear in the coordinates of the grid cell around the point:
what SciPy's `RegularGridInterpolator(method="linear")` computes (the tests compare the two), evaluated
here on the cell's 2^d corners alone, because SciPy 1.17's evaluation of one point on a 24 x 10 x 50 x
50 grid takes about 3 ms (`tests/bench/bench_currents.py`), too slow for every agent at 10 Hz.
Outside the grid, `outside: hold` clamps every coordinate to the grid's range (the value at the
nearest edge, held: a grid that ends in time holds its last current), `outside: error` stops the run
with a message naming the coordinate. Everything wrong with the file is a ConfigError naming the file
and the variable, raised at load.
"""

from __future__ import annotations

from bisect import bisect_right
from pathlib import Path
from typing import Any

import numpy as np

from auvform.environment.spec import GeoOrigin
from auvform.errors import AuvsimError, ConfigError

EAST = "eastward_sea_water_velocity"
NORTH = "northward_sea_water_velocity"
_VELOCITY_UNITS = {"m s-1", "m/s", "m s^-1", "m s**-1", "m.s-1", "meter second-1", "meters second-1",
                   "meter/second", "meters/second", "m sec-1"}
# Axis of each coordinate by standard name, then by name.
_AXIS_BY_STANDARD_NAME = {"projection_x_coordinate": "east", "projection_y_coordinate": "north",
                          "longitude": "lon", "latitude": "lat", "depth": "depth", "time": "time"}
_AXIS_BY_NAME = {"x": "east", "y": "north", "lon": "lon", "longitude": "lon", "lat": "lat", "latitude": "lat",
                 "depth": "depth", "z": "depth", "time": "time", "t": "time"}
_AXIS_UNITS = {"east": {"m", "meter", "meters", "metre", "metres"},
               "north": {"m", "meter", "meters", "metre", "metres"},
               "depth": {"m", "meter", "meters", "metre", "metres"},
               "lon": {"degrees_east", "degree_east", "degree_E", "degrees_E", "degreeE", "degreesE"},
               "lat": {"degrees_north", "degree_north", "degree_N", "degrees_N", "degreeN", "degreesN"},
               "time": {"s", "second", "seconds", "sec"}}
# The order of the interpolator's axes (of those the file has).
_ORDER = ("time", "depth", "north", "east", "lat", "lon")


class CurrentOutsideGrid(AuvsimError):
    """A vehicle left a gridded current's grid with `outside: error`."""

    exit_code = 2


def _fail(path: Path, what: str, message: str) -> ConfigError:
    return ConfigError("environment.current.file", f"{path}: {what}: {message}")


class GriddedCurrent:
    """A current interpolated from a regular grid (see the module docstring).

    `axes` names the interpolator's coordinates in order (of "time", "depth", "north", "east", "lat",
    "lon"); `grids` holds each axis's ascending points (time in s from the mission start) and `values`
    the velocity (north, east) at every grid point, shape (*len(grids), 2).
    """

    def __init__(self, axes: tuple[str, ...], grids: tuple[np.ndarray, ...], values: np.ndarray, *,
                 outside: str = "hold", origin: GeoOrigin | None = None, source: str = "<grid>") -> None:
        self.axes = axes
        self.grids = tuple(np.asarray(g, dtype=float) for g in grids)
        self.values = np.asarray(values, dtype=float)
        self.outside = outside
        self.origin = origin
        self.source = source
        self._lo = [float(g[0]) for g in self.grids]
        self._hi = [float(g[-1]) for g in self.grids]
        self._constant: tuple[float, float] | None = None
        if not axes:
            self._constant = (float(self.values[0]), float(self.values[1]))
        # Python lists and flat corner offsets: one point's cell is found with bisect and summed over its
        # 2^d corners without building an array.
        self._points = [g.tolist() for g in self.grids]
        flat = self.values.reshape(-1, 2)
        self._north = flat[:, 0].tolist()
        self._east = flat[:, 1].tolist()
        sizes = [len(g) for g in self.grids]
        strides = [int(np.prod(sizes[i + 1:], dtype=np.int64)) for i in range(len(sizes))]
        self._strides = strides
        self._corners = [[(bits >> (len(sizes) - 1 - i)) & 1 for i in range(len(sizes))]
                         for bits in range(2 ** len(sizes))]
        self._corner_offsets = [sum(b * st for b, st in zip(bits, strides, strict=True))
                                for bits in self._corners]
        # The origin that places NED positions on a longitude/latitude grid (None: a grid in metres).
        self._geo_origin: GeoOrigin | None = None
        if "lat" in axes or "lon" in axes:
            if origin is None:
                raise ValueError(f"{source}: a current on longitude/latitude needs the mission origin")
            self._geo_origin = origin
        self._lon_shift = 0.0
        if "lon" in axes:
            lon = self.grids[axes.index("lon")]
            # A grid on 0..360 east: positions west of Greenwich (negative longitudes) go onto it.
            self._lon_shift = 360.0 if lon[0] >= 0.0 and lon[-1] > 180.0 else 0.0

    @classmethod
    def from_file(cls, path: Path, *, outside: str = "hold", origin: GeoOrigin | None = None,
                  start_time: str | None = None) -> GriddedCurrent:
        """Read and check a NetCDF file (ConfigError naming the file and variable if it does not fit)."""
        try:
            import xarray as xr
        except ImportError:
            raise ConfigError("environment.current.kind",
                              "kind: gridded needs xarray: pip install 'auvform[currents]'") from None
        path = Path(path)
        if not path.is_file():
            raise ConfigError("environment.current.file", f"no such file: {path}")
        try:
            ds = xr.open_dataset(path, decode_times=True)
        except Exception as exc:  # xarray raises plain exceptions for every kind of bad file
            raise ConfigError("environment.current.file",
                              f"{path}: cannot read it as NetCDF: {' '.join(str(exc).split())}") from None
        with ds:
            return cls._from_dataset(ds, path, outside=outside, origin=origin, start_time=start_time)

    @classmethod
    def _from_dataset(cls, ds: Any, path: Path, *, outside: str, origin: GeoOrigin | None,
                      start_time: str | None) -> GriddedCurrent:
        found: dict[str, str] = {}
        for name, var in ds.variables.items():
            sn = var.attrs.get("standard_name")
            if sn in (EAST, NORTH):
                if sn in found:
                    raise _fail(path, str(name), f"a second variable with standard_name {sn} "
                                f"(the first is {found[sn]})")
                found[sn] = str(name)
        for sn in (EAST, NORTH):
            if sn not in found:
                raise _fail(path, "variables", f"no variable has standard_name {sn} "
                            f"(variables: {', '.join(map(str, ds.variables)) or 'none'})")
        east, north = ds[found[EAST]], ds[found[NORTH]]
        for var in (east, north):
            units = str(var.attrs.get("units", "")).strip()
            if units not in _VELOCITY_UNITS:
                raise _fail(path, str(var.name), f"units must be m s-1 (got {units!r})")
        if east.dims != north.dims:
            raise _fail(path, str(north.name), f"has dimensions {north.dims}, {east.name} has {east.dims}")

        axes: list[str] = []
        grids: list[np.ndarray] = []
        data_e, data_n = east, north
        for dim in east.dims:
            size = ds.sizes[dim]
            if dim not in ds.coords and dim not in ds.variables:
                if size == 1:
                    data_e, data_n = data_e.isel({dim: 0}), data_n.isel({dim: 0})
                    continue
                raise _fail(path, str(dim), "dimension without a coordinate variable")
            coord = ds[dim]
            axis = _AXIS_BY_STANDARD_NAME.get(coord.attrs.get("standard_name", ""),
                                              _AXIS_BY_NAME.get(str(dim).lower()))
            if axis is None:
                raise _fail(path, str(dim), "not a coordinate the current can vary along (standard_name "
                            "projection_x_coordinate, projection_y_coordinate, longitude, latitude, depth "
                            "or time)")
            if axis in axes:
                raise _fail(path, str(dim), f"a second {axis} coordinate")
            points = cls._coordinate(coord, axis, path, start_time)
            if size == 1:
                data_e, data_n = data_e.isel({dim: 0}), data_n.isel({dim: 0})
                continue
            if not np.all(np.isfinite(points)):
                raise _fail(path, str(dim), "has missing or non-finite values")
            order = np.argsort(points, kind="stable")
            points = points[order]
            if np.any(np.diff(points) <= 0.0):
                raise _fail(path, str(dim), "values must be distinct (a regular grid)")
            data_e, data_n = data_e.isel({dim: order}), data_n.isel({dim: order})
            axes.append(axis)
            grids.append(points)
        horizontal = set(axes) & {"east", "north", "lat", "lon"}
        if horizontal & {"east", "north"} and horizontal & {"lat", "lon"}:
            raise _fail(path, "coordinates", "mixes projection x/y with longitude/latitude")
        if horizontal & {"lat", "lon"} and origin is None:
            raise ConfigError("environment.current.origin",
                              f"{path} is on longitude/latitude: give the mission origin's latitude and "
                              "longitude (origin: {latitude: ..., longitude: ...})")
        rank = sorted(range(len(axes)), key=lambda i: _ORDER.index(axes[i]))
        order_dims = [data_e.dims[i] for i in rank]
        values = np.stack([data_n.transpose(*order_dims).values, data_e.transpose(*order_dims).values],
                          axis=-1).astype(float)
        bad = int(np.count_nonzero(~np.isfinite(values)))
        if bad:
            raise _fail(path, f"{north.name}/{east.name}",
                        f"{bad} missing or non-finite values (land or fill): the grid must be wet everywhere")
        return cls(tuple(axes[i] for i in rank), tuple(grids[i] for i in rank), values, outside=outside,
                   origin=origin, source=str(path))

    @staticmethod
    def _coordinate(coord: Any, axis: str, path: Path, start_time: str | None) -> np.ndarray:
        values = np.asarray(coord.values)
        if axis == "time" and np.issubdtype(values.dtype, np.datetime64):
            if start_time is None:
                raise ConfigError("environment.current.start_time",
                                  f"{path}: {coord.name} is in calendar time: give the mission's start_time "
                                  "(ISO 8601, UTC)")
            try:
                start = np.datetime64(start_time.rstrip("Z"), "ns")
            except ValueError:
                raise ConfigError("environment.current.start_time",
                                  "expected an ISO 8601 time such as 2024-03-01T12:00:00Z "
                                  f"(got {start_time!r})") from None
            return (values.astype("datetime64[ns]") - start).astype("timedelta64[ns]").astype(float) * 1e-9
        if not np.issubdtype(values.dtype, np.number):
            raise _fail(path, str(coord.name), f"values must be numbers (got {values.dtype})")
        units = str(coord.attrs.get("units", "")).strip()
        if units not in _AXIS_UNITS[axis]:
            expected = sorted(_AXIS_UNITS[axis])[0] if axis != "time" else "s (or CF 'seconds since ...')"
            raise _fail(path, str(coord.name), f"units must be {expected} (got {units!r})")
        if axis == "depth" and str(coord.attrs.get("positive", "down")).lower() != "down":
            raise _fail(path, str(coord.name), "depth must be positive down (positive: down)")
        return values.astype(float)

    def velocity(self, t: float, x: float, y: float, z: float) -> tuple[float, float]:
        """(north, east) in m/s, interpolated at time t (s) and NED position x, y, z (m)."""
        if self._constant is not None:
            return self._constant
        coords = {"time": t, "depth": z, "north": x, "east": y}
        if self._geo_origin is not None:
            import pymap3d

            o = self._geo_origin
            lat, lon, _ = pymap3d.ned2geodetic(x, y, 0.0, o.latitude, o.longitude, 0.0)
            if lon < 0.0:
                lon += self._lon_shift
            coords["lat"], coords["lon"] = lat, lon
        base = 0
        weights = []
        for i, axis in enumerate(self.axes):
            v = coords[axis]
            lo, hi = self._lo[i], self._hi[i]
            if not lo <= v <= hi:
                if self.outside == "error":
                    raise CurrentOutsideGrid(f"{self.source}: {axis} = {v:g} is outside the current's grid "
                                             f"[{lo:g}, {hi:g}] (at t = {t:g} s; outside: error)")
                v = lo if v < lo else hi
            g = self._points[i]
            j = min(bisect_right(g, v) - 1, len(g) - 2)  # the cell [g[j], g[j+1]], the last one at hi
            w = (v - g[j]) / (g[j + 1] - g[j])
            base += j * self._strides[i]
            weights.append(w)
        north = east = 0.0
        vn, ve = self._north, self._east
        for bits, offset in zip(self._corners, self._corner_offsets, strict=True):
            weight = 1.0
            for b, w in zip(bits, weights, strict=True):
                weight *= w if b else 1.0 - w
            if weight != 0.0:
                north += weight * vn[base + offset]
                east += weight * ve[base + offset]
        return north, east

