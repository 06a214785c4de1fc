"""In a current, separate processes over Zenoh record what the in-process run records."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from auvform.analysis.load import load_run

CURRENT = ("{kind: tidal, speed: 0.1, direction: 45deg, tide: rotary, amplitude: 0.25, period_s: 60, "
           "axis: 90deg}")


def test_zenoh_and_inproc_agree_in_a_tidal_current(tmp_path: Path, zenoh_matches_inproc) -> None:
    pa = zenoh_matches_inproc("--set", f"environment.current={CURRENT}")
    assert "/f1/current" in pa and "/leader/current" in pa and "/scene/current" in pa
    run = load_run(tmp_path / "a" / "run.mcap")
    rows = run.current["f2"]
    assert len(rows) == len(run.truth["f2"]) == 300
    mean_n = mean_e = 0.1 * np.cos(np.pi / 4)
    assert np.allclose(np.hypot(rows["north"] - mean_n, rows["east"] - mean_e), 0.25)


def test_a_rerun_of_a_gridded_current_run_finds_its_file_and_repeats_it(missions_dir: Path, tmp_path: Path,
                                                                         auvsim, payloads) -> None:
    import xarray as xr

    data = tmp_path / "data"
    data.mkdir()
    dims = ("time", "x")
    ds = xr.Dataset(
        {"uo": (dims, [[0.1, 0.3], [0.2, 0.0]], {"standard_name": "eastward_sea_water_velocity",
                                                 "units": "m s-1"}),
         "vo": (dims, [[0.0, 0.1], [-0.1, 0.0]], {"standard_name": "northward_sea_water_velocity",
                                                  "units": "m s-1"})},
        coords={"time": ("time", [0.0, 30.0], {"units": "s"}),
                "x": ("x", [-50.0, 50.0], {"units": "m", "standard_name": "projection_x_coordinate"})})
    ds.to_netcdf(data / "current.nc", engine="h5netcdf")
    mission = tmp_path / "mission.yaml"
    shutil.copy(missions_dir / "formation_change.yaml", mission)
    args = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
            "--set", "inflection_points.1.at.t=20",
            "--set", "environment.current={kind: gridded, file: data/current.nc}", "--transport", "inproc"]
    a = auvsim("run", str(mission), "--out", str(tmp_path / "a"), *args)
    assert a.returncode == 0, a.stderr
    b = auvsim("run", "--from", str(tmp_path / "a" / "run.mcap"), "--out", str(tmp_path / "b"), "--transport",
               "inproc")
    assert b.returncode == 0, b.stderr
    pa, pb = payloads(tmp_path / "a" / "run.mcap"), payloads(tmp_path / "b" / "run.mcap")
    assert "/f1/current" in pa and pa == pb
