"""Whole fleets in a current, stepped in-process as `run_inproc` steps them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from auvform.config.loader import load_mission, mission_from_data
from auvform.errors import ConfigError
from auvform.messages import BatchKind

ROOT = Path(__file__).resolve().parents[2]
CURRENT = {"kind": "uniform", "speed": 0.3, "direction": "90deg"}  # a cross-current towards east


def _mission(current: dict | None, knows: bool = False, duration: float = 150.0):
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    raw["timing"]["duration_s"] = duration
    raw["inflection_points"][0]["at"] = {"t": duration / 3}
    raw["inflection_points"][1]["at"] = {"t": 2 * duration / 3}
    if current is not None:
        raw["environment"] = {"current": current}
    for v in raw["vehicles"]:
        v["current_compensation"] = "known" if knows else "none"
    return mission_from_data(raw)


def test_a_fleet_that_knows_a_uniform_current_flies_its_formation_translated_by_the_drift(fly) -> None:
    still = fly(_mission(None))
    carried = fly(_mission(CURRENT, knows=True))
    for vid, kinds in still.items():
        a, b = kinds[BatchKind.TRUTH], carried[vid][BatchKind.TRUTH]
        assert np.array_equal(a["t"], b["t"])
        drift_east = 0.3 * b["t"]
        # Frames carry positions at the link's resolution: the water-frame poses differ by that.
        assert np.abs(b["x"] - a["x"]).max() < 0.02, vid
        assert np.abs(b["y"] - drift_east - a["y"]).max() < 0.02, vid
        assert b["y"][-1] - a["y"][-1] == pytest.approx(0.3 * b["t"][-1], abs=0.02)
    # The formation itself (followers relative to the leader) is the still-water one.
    for vid in ("f1", "f2", "f3"):
        rel_still = still[vid][BatchKind.TRUTH]["y"] - still["leader"][BatchKind.TRUTH]["y"]
        rel_carried = carried[vid][BatchKind.TRUTH]["y"] - carried["leader"][BatchKind.TRUTH]["y"]
        assert np.abs(rel_carried - rel_still).max() < 0.03


def test_the_current_at_each_vehicle_is_recorded_only_when_there_is_one(fly) -> None:
    carried = fly(_mission(CURRENT, duration=20.0))
    still = fly(_mission(None, duration=20.0))
    for vid in carried:
        rows = carried[vid][BatchKind.CURRENT]
        assert np.array_equal(rows["t"], carried[vid][BatchKind.TRUTH]["t"])
        assert np.allclose(rows["north"], 0.0, atol=1e-15) and np.all(rows["east"] == 0.3)
        assert BatchKind.CURRENT not in still[vid]


def test_a_fleet_that_ignores_the_current_is_pushed_off_its_line(fly) -> None:
    carried = fly(_mission(CURRENT, knows=False))
    leader = carried["leader"][BatchKind.TRUTH]
    # The ideal leader's weak pull onto its schedule leaves a steady offset downstream, not 45 m.
    assert 0.2 < leader["y"][-1] < 10.0


def test_knowing_the_current_needs_a_uniform_one(tmp_path: Path) -> None:
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    raw["vehicles"][1]["current_compensation"] = "known"
    raw["environment"] = {"current": {"kind": "tidal", "amplitude": 0.3}}
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as exc:
        load_mission(path)
    assert exc.value.field == "vehicles[f1].current_compensation"


def test_a_gridded_file_of_a_constant_current_gives_the_run_of_the_uniform_kind(fly, tmp_path: Path) -> None:
    import xarray as xr

    dims = ("time", "y", "x")
    shape = (2, 3, 3)
    east = {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}
    north = {"standard_name": "northward_sea_water_velocity", "units": "m s-1"}
    ds = xr.Dataset(
        {"uo": (dims, np.full(shape, 0.3), east), "vo": (dims, np.zeros(shape), north)},
        coords={"time": ("time", [0.0, 1000.0], {"units": "s"}),
                "y": ("y", [-500.0, 0.0, 500.0], {"units": "m", "standard_name": "projection_y_coordinate"}),
                "x": ("x", [-500.0, 0.0, 500.0], {"units": "m", "standard_name": "projection_x_coordinate"})})
    grid = tmp_path / "constant.nc"
    ds.to_netcdf(grid, engine="h5netcdf")
    uniform = fly(_mission(CURRENT, duration=60.0))
    gridded = fly(_mission({"kind": "gridded", "file": str(grid)}, duration=60.0))
    for vid, kinds in uniform.items():
        a, b = kinds[BatchKind.TRUTH], gridded[vid][BatchKind.TRUTH]
        assert np.abs(b["x"] - a["x"]).max() < 1e-9 and np.abs(b["y"] - a["y"]).max() < 1e-9, vid
        assert np.allclose(gridded[vid][BatchKind.CURRENT]["east"], 0.3, rtol=0, atol=1e-15)


def _metrics(mission, tmp_path: Path, name: str) -> dict:
    from auvform.analysis.load import load_run
    from auvform.analysis.metrics import run_metrics
    from auvform.in_process import run_inproc

    out = tmp_path / f"{name}.mcap"
    run_inproc(mission, out)
    return run_metrics(load_run(out))


def test_followers_estimating_the_current_keep_the_formation_where_ignoring_it_loses_them(tmp_path) -> None:
    """The l-alpha follower steers by its course over ground (departure 7 of auvform.control.lalpha):
    a Unicycle that slows to u = 0 at the column change, in a cross-current, has the current's
    direction as its course, which turning does not change, and spins at r_max while the water carries
    it off. Planning in the water frame of its estimated current, it flies the still-water formation."""
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    still = _metrics(mission_from_data(raw), tmp_path, "still")
    raw["environment"] = {"current": {"kind": "uniform", "speed": 0.1, "direction": "90deg"}}
    ignoring = _metrics(mission_from_data(raw), tmp_path, "ignoring")
    for v in raw["vehicles"]:
        if v["role"] == "follower":
            v["current_compensation"] = "estimated"
    estimating = _metrics(mission_from_data(raw), tmp_path, "estimating")
    for fid in ("f1", "f2", "f3"):
        rms = estimating["followers"][fid]["rms_position_error_m"]
        assert rms == pytest.approx(still["followers"][fid]["rms_position_error_m"], abs=0.05), fid
    assert ignoring["followers"]["f1"]["rms_position_error_m"] > 20.0


def test_a_calm_current_runs_the_still_water_code_bit_for_bit(fly) -> None:
    still = fly(_mission(None, duration=30.0))
    calm = fly(_mission({"kind": "tidal", "speed": 0.0, "amplitude": 0.0}, duration=30.0))
    for vid, kinds in still.items():
        assert kinds.keys() == calm[vid].keys()
        for kind, rows in kinds.items():
            assert rows.tobytes() == calm[vid][kind].tobytes(), (vid, kind)  # bit for bit, NaNs too
