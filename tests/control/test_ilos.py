"""Integral line of sight holds a REMUS 100 leader on its path in a steady cross-current, where plain
line of sight keeps a standing offset; `analyze --json` reports both as the leader's cross-track error."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from auvform.analysis.path import cross_track_errors

MISSION = {
    "name": "ilos-cross-current",
    "timing": {"duration_s": 400},
    "vehicles": [{"id": "leader", "role": "leader", "model": "Remus100", "guidance": "los",
                  "initial": {"x": 0, "y": 0, "z": 10, "psi": 0, "u": 1.5}}],
    "leader_trajectory": {"type": "line", "heading": 0, "speed": 1.5, "depth": 10},
    "environment": {"current": {"kind": "uniform", "speed": 0.3, "direction": "90deg"}},
}


def _analyze(tmp_path: Path, auvsim, guidance: str) -> tuple[dict, str]:
    path = tmp_path / f"{guidance}.yaml"
    path.write_text(yaml.safe_dump({**MISSION, "name": f"ilos-{guidance}"}))
    out = tmp_path / guidance
    res = auvsim("run", str(path), "--out", str(out), "--transport", "inproc",
                 "--set", f"vehicles.leader.guidance={guidance}")
    assert res.returncode == 0, res.stderr
    res = auvsim("analyze", str(out / "run.mcap"), "--json")
    assert res.returncode == 0, res.stderr
    table = auvsim("analyze", str(out / "run.mcap"))
    assert table.returncode == 0, table.stderr
    return json.loads(res.stdout), table.stdout


def test_ilos_holds_the_path_in_a_steady_cross_current_where_los_does_not(tmp_path: Path, auvsim) -> None:
    los_metrics, los_table = _analyze(tmp_path, auvsim, "los")
    los, ilos = los_metrics["leader"], _analyze(tmp_path, auvsim, "ilos")[0]["leader"]
    # LOS settles where atan(y_e / lookahead) is the crab angle asin(v_c / U): y_e = 10 m * tan(asin(0.2)).
    standing = 10.0 * math.tan(math.asin(0.3 / 1.5))
    assert los["id"] == "leader" and los["rms_cross_track_error_m"] == pytest.approx(standing, rel=0.05)
    assert ilos["rms_cross_track_error_m"] < 0.3 * los["rms_cross_track_error_m"]
    assert ilos["max_cross_track_error_m"] < los["max_cross_track_error_m"]
    # The text report carries the same figure as --json.
    rms = los["rms_cross_track_error_m"]
    assert f"leader leader: cross-track error from its planned path rms {rms:.3f} m" in los_table


def test_cross_track_error_is_the_distance_to_the_polyline() -> None:
    path_x, path_y = np.array([0.0, 10.0, 10.0]), np.array([0.0, 0.0, 10.0])  # north, then east
    x, y = np.array([5.0, 12.0, 10.0, -3.0]), np.array([-2.0, 5.0, 20.0, 0.0])
    assert cross_track_errors(x, y, path_x, path_y) == pytest.approx([2.0, 2.0, 10.0, 3.0])
