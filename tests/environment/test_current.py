"""The current field: the mission schema, the analytic kinds and a gridded NetCDF file checked at load."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr  # the optional extra `currents`
import yaml

from auvform.config.loader import load_mission, mission_from_data, validate
from auvform.environment.current import (
    ShearedCurrent,
    TidalCurrent,
    UniformCurrent,
    current_from_spec,
    make_current,
)
from auvform.environment.gridded import CurrentOutsideGrid, GriddedCurrent
from auvform.environment.spec import CurrentSpec, EnvironmentSpec
from auvform.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]


def _mission_raw(current: dict | None) -> dict:
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    if current is not None:
        raw["environment"] = {"current": current}
    return raw


def test_uniform_direction_is_where_the_water_flows_towards_clockwise_from_north() -> None:
    m = mission_from_data(_mission_raw({"kind": "uniform", "speed": 0.3, "direction": "90deg"}))
    north, east = make_current(m.environment).velocity(0.0, 0.0, 0.0, 0.0)
    assert north == pytest.approx(0.0, abs=1e-15) and east == 0.3


def test_still_water_and_a_calm_current_have_no_field() -> None:
    assert make_current(EnvironmentSpec()) is None
    assert make_current(EnvironmentSpec(CurrentSpec(kind="uniform", speed=0.0, direction=1.0))) is None


@pytest.mark.parametrize(("current", "field", "fragment"), [
    ({"kind": "uniform", "speed": 0.3, "amplitude": 0.1}, "environment.current.amplitude", "not used by"),
    ({"kind": "uniform", "speed": -1}, "environment.current.speed", ">= 0"),
    ({"kind": "tidal", "amplitude": 0.2, "period_s": 0}, "environment.current.period_s", "> 0"),
    ({"kind": "sheared", "profile": "power", "speed": 1}, "environment.current.bottom_depth_m", "> 0"),
    ({"kind": "gridded"}, "environment.current.file", "needs file"),
    ({"kind": "whirlpool"}, "environment.current.kind", "one of"),
    ({"kind": "uniform", "direction": "east"}, "environment.current.direction", "angle"),
])
def test_bad_current_names_the_field(current: dict, field: str, fragment: str) -> None:
    with pytest.raises(ConfigError) as exc:
        mission_from_data(_mission_raw(current))
    assert exc.value.field == field and fragment in exc.value.detail


def test_a_vehicle_may_not_set_its_own_current_beside_the_field(tmp_path: Path) -> None:
    raw = _mission_raw({"kind": "uniform", "speed": 0.2})
    raw["vehicles"][0]["parameters"] = {"current_speed": 0.2}
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(raw))
    problems = validate(path)
    assert [p.path for p in problems] == [f"vehicles[{raw['vehicles'][0]['id']}].parameters.current_speed"]


def test_tidal_rectilinear_and_rotary() -> None:
    period = 1000.0
    rect = TidalCurrent(0.1, 0.0, 0.5, period, 0.0, math.pi / 2, rotary=False, clockwise=True)
    assert rect.velocity(0.0, 0, 0, 0) == pytest.approx((0.1, 0.5))          # flood towards east
    assert rect.velocity(period / 2, 0, 0, 0) == pytest.approx((0.1, -0.5))  # ebb
    assert rect.velocity(period / 4, 0, 0, 0) == pytest.approx((0.1, 0.0), abs=1e-12)  # slack
    rot = TidalCurrent(0.0, 0.0, 0.5, period, 0.0, 0.0, rotary=True, clockwise=True)
    assert rot.velocity(0.0, 0, 0, 0) == pytest.approx((0.5, 0.0))
    assert rot.velocity(period / 4, 0, 0, 0) == pytest.approx((0.0, 0.5), abs=1e-12)  # north -> east
    for t in np.linspace(0, period, 17):
        assert math.hypot(*rot.velocity(float(t), 0, 0, 0)) == pytest.approx(0.5)


def test_sheared_linear_and_power_law() -> None:
    lin = ShearedCurrent(0.4, 0.0, power=False, shear=-0.01, bottom_depth_m=0.0, exponent=1 / 7)
    assert lin.velocity(0, 0, 0, 20.0) == pytest.approx((0.2, 0.0))
    power = ShearedCurrent(1.0, math.pi, power=True, shear=0.0, bottom_depth_m=50.0, exponent=1 / 7)
    assert power.velocity(0, 0, 0, 0.0) == pytest.approx((-1.0, 0.0))
    assert power.velocity(0, 0, 0, 25.0)[0] == pytest.approx(-(0.5 ** (1 / 7)))
    assert power.velocity(0, 0, 0, 60.0) == (-0.0, 0.0)


def _write_grid(path: Path, t: np.ndarray, depth: np.ndarray, north: np.ndarray, east: np.ndarray,
                fn, *, engine: str = "h5netcdf", velocity_units: str = "m s-1", x_units: str = "m") -> None:
    T, Z, N, E = np.meshgrid(t, depth, north, east, indexing="ij")
    vn, ve = np.vectorize(fn)(T, N, E, Z)
    dims = ("time", "depth", "y", "x")
    ds = xr.Dataset(
        {"uo": (dims, ve, {"standard_name": "eastward_sea_water_velocity", "units": velocity_units}),
         "vo": (dims, vn, {"standard_name": "northward_sea_water_velocity", "units": velocity_units})},
        coords={"time": ("time", t, {"units": "s", "standard_name": "time"}),
                "depth": ("depth", depth, {"units": "m", "positive": "down", "standard_name": "depth"}),
                "y": ("y", north, {"units": x_units, "standard_name": "projection_y_coordinate"}),
                "x": ("x", east, {"units": x_units, "standard_name": "projection_x_coordinate"})})
    ds.to_netcdf(path, engine=engine)


def _linear(t: float, x: float, y: float, z: float) -> tuple[float, float]:
    return 0.1 + 0.001 * x - 0.002 * y + 0.003 * z + 1e-4 * t, -0.2 + 0.0005 * x + 0.001 * z - 2e-4 * t


def test_gridded_equals_the_analytic_field_at_and_between_grid_points(tmp_path: Path) -> None:
    path = tmp_path / "linear.nc"
    t, depth = np.array([0.0, 100.0, 300.0]), np.array([0.0, 10.0, 50.0])
    north, east = np.linspace(-200, 200, 5), np.linspace(-100, 300, 9)
    _write_grid(path, t, depth, north, east, _linear)
    field = GriddedCurrent.from_file(path)
    assert field.axes == ("time", "depth", "north", "east")
    rng = np.random.default_rng(3)
    grid_points = [(float(a), float(b), float(c), float(d)) for a in t for b in north[::2] for c in east[::3]
                   for d in depth]
    between = [tuple(float(v) for v in (rng.uniform(0, 300), rng.uniform(-200, 200), rng.uniform(-100, 300),
                                        rng.uniform(0, 50))) for _ in range(50)]
    for ti, x, y, z in grid_points + between:
        assert field.velocity(ti, x, y, z) == pytest.approx(_linear(ti, x, y, z), abs=1e-12)


def test_gridded_samples_of_a_tide_match_at_grid_points(tmp_path: Path) -> None:
    tide = TidalCurrent(0.05, 0.3, 0.4, 600.0, 0.2, 1.0, rotary=True, clockwise=False)
    t = np.linspace(0.0, 600.0, 13)
    path = tmp_path / "tide.nc"
    _write_grid(path, t, np.array([0.0]), np.array([0.0]), np.array([0.0]),
                lambda ti, x, y, z: tide.velocity(ti, x, y, z), engine="scipy")  # NetCDF3 also reads
    field = GriddedCurrent.from_file(path)
    assert field.axes == ("time",)  # length-1 dimensions: no variation along them
    for ti in t:
        expected = tide.velocity(float(ti), 0, 0, 0)
        assert field.velocity(float(ti), 123.0, -40.0, 7.0) == pytest.approx(expected, abs=1e-12)


def test_outside_the_grid_holds_or_stops(tmp_path: Path) -> None:
    path = tmp_path / "g.nc"
    _write_grid(path, np.array([0.0, 10.0]), np.array([0.0, 10.0]), np.array([0.0, 10.0]),
                np.array([0.0, 10.0]), _linear)
    hold = GriddedCurrent.from_file(path)
    assert hold.velocity(99.0, 50.0, -5.0, 3.0) == pytest.approx(_linear(10.0, 10.0, 0.0, 3.0))
    stop = GriddedCurrent.from_file(path, outside="error")
    with pytest.raises(CurrentOutsideGrid, match="north = 50 is outside"):
        stop.velocity(5.0, 50.0, 5.0, 3.0)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"velocity_units": "cm/s"}, "uo: units must be m s-1 (got 'cm/s')"),
    ({"x_units": "km"}, "y: units must be"),
])
def test_bad_file_names_file_and_variable(tmp_path: Path, kwargs: dict, fragment: str) -> None:
    path = tmp_path / "bad.nc"
    _write_grid(path, np.array([0.0, 1.0]), np.array([0.0]), np.array([0.0, 1.0]), np.array([0.0, 1.0]),
                _linear, **kwargs)
    with pytest.raises(ConfigError) as exc:
        GriddedCurrent.from_file(path)
    assert str(path) in exc.value.detail and fragment in exc.value.detail


def test_missing_values_and_missing_variables_are_refused_at_load(tmp_path: Path) -> None:
    dims = ("y", "x")
    coords = {"y": ("y", [0.0, 1.0], {"units": "m"}), "x": ("x", [0.0, 1.0], {"units": "m"})}
    u = np.array([[0.1, np.nan], [0.1, 0.1]])
    ds = xr.Dataset({"uo": (dims, u, {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
                     "vo": (dims, np.zeros((2, 2)), {"standard_name": "northward_sea_water_velocity",
                                                     "units": "m s-1"})}, coords=coords)
    path = tmp_path / "land.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    with pytest.raises(ConfigError, match="1 missing or non-finite values"):
        GriddedCurrent.from_file(path)
    path2 = tmp_path / "novo.nc"
    ds.drop_vars("vo").to_netcdf(path2, engine="h5netcdf")
    with pytest.raises(ConfigError, match="no variable has standard_name northward_sea_water_velocity"):
        GriddedCurrent.from_file(path2)


def test_calendar_time_needs_a_start_time_and_lon_lat_an_origin(tmp_path: Path) -> None:
    times = np.array(["2024-03-01T12:00:00", "2024-03-01T13:00:00"], dtype="datetime64[ns]")
    dims = ("time", "latitude", "longitude")
    shape = (2, 2, 2)
    ve = np.zeros(shape)
    ve[1] = 0.36  # 0 m/s at 12:00, 0.36 at 13:00
    ds = xr.Dataset(
        {"uo": (dims, ve, {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}),
         "vo": (dims, np.zeros(shape), {"standard_name": "northward_sea_water_velocity", "units": "m s-1"})},
        coords={"time": ("time", times), "latitude": ("latitude", [59.0, 60.0], {"units": "degrees_north"}),
                "longitude": ("longitude", [10.0, 11.0], {"units": "degrees_east"})})
    path = tmp_path / "geo.nc"
    ds.to_netcdf(path, engine="h5netcdf")
    spec = CurrentSpec(kind="gridded", file=str(path))
    with pytest.raises(ConfigError) as exc:
        current_from_spec(spec)
    assert exc.value.field == "environment.current.start_time"
    from auvform.environment.spec import GeoOrigin

    spec = CurrentSpec(kind="gridded", file=str(path), start_time="2024-03-01T12:30:00Z",
                       origin=GeoOrigin(59.5, 10.5))
    field = current_from_spec(spec)
    assert field.velocity(0.0, 0.0, 0.0, 0.0) == pytest.approx((0.0, 0.18))
    assert field.velocity(1800.0, 1000.0, 1000.0, 0.0) == pytest.approx((0.0, 0.36))


def test_a_gridded_mission_file_is_relative_to_the_mission_and_checked_at_load(tmp_path: Path) -> None:
    grid = tmp_path / "data" / "c.nc"
    grid.parent.mkdir()
    _write_grid(grid, np.array([0.0, 1.0]), np.array([0.0]), np.array([0.0, 1.0]), np.array([0.0, 1.0]),
                _linear)
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(_mission_raw({"kind": "gridded", "file": "data/c.nc"})))
    m = load_mission(path)
    assert m.environment.current.file == str(grid.resolve())
    path.write_text(yaml.safe_dump(_mission_raw({"kind": "gridded", "file": "data/none.nc"})))
    (problem,) = validate(path)
    assert problem.path == "environment.current.file" and "none.nc" in problem.message


def test_uniform_is_the_same_object_whatever_the_position() -> None:
    field = UniformCurrent(0.3, 1.0)
    assert field.velocity(0, 0, 0, 0) == field.velocity(1e4, -3e3, 2e3, 100.0)


def test_gridded_interpolation_is_scipys_regular_grid_interpolator() -> None:
    from scipy.interpolate import RegularGridInterpolator

    rng = np.random.default_rng(7)
    grids = tuple(np.sort(rng.uniform(lo, hi, n)) for lo, hi, n in ((0, 100, 4), (0, 30, 3), (-50, 50, 5),
                                                                    (-50, 50, 6)))
    values = rng.normal(size=(4, 3, 5, 6, 2))
    field = GriddedCurrent(("time", "depth", "north", "east"), grids, values)
    reference = RegularGridInterpolator(grids, values, method="linear")
    for _ in range(200):
        point = [rng.uniform(g[0], g[-1]) for g in grids]
        t, z, x, y = point
        assert field.velocity(t, x, y, z) == pytest.approx(tuple(reference([point])[0]), abs=1e-12)
    corner = [g[-1] for g in grids]  # the upper edge of every axis
    at_corner = field.velocity(corner[0], corner[2], corner[3], corner[1])
    assert at_corner == pytest.approx(tuple(values[-1, -1, -1, -1]))


def test_a_grid_on_longitude_latitude_without_an_origin_is_refused_when_built() -> None:
    grids = (np.array([50.0, 51.0]), np.array([-1.0, 0.0]))
    with pytest.raises(ValueError, match="a current on longitude/latitude needs the mission origin"):
        GriddedCurrent(("lat", "lon"), grids, np.zeros((2, 2, 2)), source="tide.nc")
