"""In a current, separate processes over Zenoh record what the in-process run records."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from auvform.analysis.load import load_run

CURRENT = ("{kind: tidal, speed: 0.1, direction: 45deg, tide: rotary, amplitude: 0.25, period_s: 60, "
           "axis: 90deg}")


def test_zenoh_and_inproc_agree_in_a_tidal_current(missions_dir: Path, tmp_path: Path, auvsim,
                                                   processes_with, payloads) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    args = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
            "--set", "inflection_points.1.at.t=20", "--set", f"environment.current={CURRENT}"]
    a = auvsim("run", str(mission), "--out", str(tmp_path / "a"), *args)
    c = auvsim("run", str(mission), "--out", str(tmp_path / "c"), "--transport", "inproc", *args)
    for res in (a, c):
        assert res.returncode == 0, res.stderr
    pa, pc = (payloads(tmp_path / d / "run.mcap") for d in "ac")
    assert "/f1/current" in pa and "/leader/current" in pa and "/scene/current" in pa
    assert pa == pc
    run = load_run(tmp_path / "a" / "run.mcap")
    rows = run.current["f2"]
    assert len(rows) == len(run.truth["f2"]) == 300
    mean_n = mean_e = 0.1 * np.cos(np.pi / 4)
    assert np.allclose(np.hypot(rows["north"] - mean_n, rows["east"] - mean_e), 0.25)
    assert processes_with(str(mission)) == []
