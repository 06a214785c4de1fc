"""The navigation topics of a run log: valid schemas, messages that match them, a believed pose for
Foxglove, and nothing of it in logs of runs that model no navigation."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

from auvform.analysis.load import load_run
from auvform.messages import NAVIGATION_DTYPE, RANGE_DTYPE, TRUTH_DTYPE, BatchKind, FixKind
from auvform.recording import topics
from auvform.recording.run_log import RunLogWriter, VehicleInfo
from auvform.recording.schemas import WHEN_WRITTEN_SCHEMAS

_spec = importlib.util.spec_from_file_location(
    "schema_checks", Path(__file__).parents[1] / "recording" / "test_schemas.py")
assert _spec is not None and _spec.loader is not None
checks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checks)


def test_the_navigation_schemas_are_valid_json_schema() -> None:
    for name, schema in WHEN_WRITTEN_SCHEMAS.items():
        assert checks.schema_problems(schema) == [], name
        assert schema["title"] == name


def _write(path: Path, navigation: bool) -> None:
    vehicles = [VehicleInfo("L", 0, "leader", "Remus100"), VehicleInfo("f1", 1, "follower", "Remus100")]
    t = np.arange(50) * 0.1
    with RunLogWriter(path, vehicles, metadata={"seed": "1"}, display_rate_hz=5.0) as w:
        for vid in ("L", "f1"):
            rows = np.zeros(len(t), dtype=TRUTH_DTYPE)
            rows["t"], rows["x"], rows["psi"] = t, t, 0.1
            w.write_rows(BatchKind.TRUTH, vid, rows)
        if navigation:
            nav = np.zeros(len(t), dtype=NAVIGATION_DTYPE)
            nav["t"], nav["x"], nav["y"], nav["psi"], nav["sigma"] = t, t + 0.5, 0.2, 0.12, 0.3
            nav["fix"][10] = FixKind.USBL_VEHICLE
            w.write_rows(BatchKind.NAVIGATION, "f1", nav)
            ranges = np.zeros(2, dtype=RANGE_DTYPE)
            ranges[0] = (0.4, 0, 0, 0.2, 8.3, 8.0)
            ranges[1] = (1.4, 0, 1, 1.2, math.nan, 8.1)
            w.write_rows(BatchKind.RANGE, "f1", ranges)


def test_navigation_messages_match_their_schemas_and_feed_a_believed_pose(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write(path, navigation=True)
    seen: dict[str, int] = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            doc = json.loads(message.data)
            assert checks.instance_problems(doc, json.loads(schema.data)) == [], channel.topic
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if channel.topic == topics.believed_pose_topic("f1"):
                assert set(doc) == checks.POSE_IN_FRAME
                assert doc["pose"]["position"]["x"] == 0.2  # ENU: x is east, the believed NED y
    assert seen[BatchKind.NAVIGATION.topic("f1")] == 50 and seen[BatchKind.RANGE.topic("f1")] == 2
    # Decimated like the true pose (5 Hz of 10 Hz rows).
    assert seen[topics.believed_pose_topic("f1")] == seen[topics.pose_topic("f1")] == 25
    run = load_run(path)
    assert list(run.navigation) == ["f1"] and run.navigation["f1"]["fix"][10] == FixKind.USBL_VEHICLE
    assert np.isnan(run.ranges["f1"]["range"][1])


def test_a_log_without_navigation_registers_nothing_of_it(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write(path, navigation=False)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert not {s.name for s in summary.schemas.values()} & set(WHEN_WRITTEN_SCHEMAS)
    assert not any("navigation" in c.topic or "believed" in c.topic or "ranges" in c.topic
                   for c in summary.channels.values())


def test_analyze_json_has_navigation_per_vehicle(missions_dir: Path, tmp_path: Path) -> None:
    from auvform.config.loader import load_mission
    from auvform.in_process import run_inproc

    m = load_mission(missions_dir / "formation_change.yaml", [
        "timing.duration_s=20", "inflection_points.0.at.t=5", "inflection_points.1.at.t=10",
        "vehicles.f2.navigation={kind: dead_reckoning, dvl_scale_sigma: 0.05}"])
    run_inproc(m, tmp_path / "run.mcap")
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "analyze", "--json",
                          str(tmp_path / "run.mcap"), "--plots", str(tmp_path / "plots"),
                          "--csv", str(tmp_path / "csv")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    metrics = json.loads(res.stdout)
    assert set(metrics["navigation"]) == set(m.ids)
    for entry in metrics["navigation"].values():
        assert {"rms_error_m", "max_error_m", "final_error_m", "error_per_distance"} <= set(entry)
    assert metrics["navigation"]["f2"]["final_error_m"] > 0.0 == metrics["navigation"]["f1"]["final_error_m"]
    for fid in ("f1", "f2", "f3"):
        assert {"believed_rms_position_error_m", "rms_position_error_m"} <= set(metrics["followers"][fid])
    assert (tmp_path / "plots" / "navigation_error.png").stat().st_size > 10_000
    lines = (tmp_path / "csv" / "navigation.csv").read_text().splitlines()
    assert lines[0] == "vehicle,t,x,y,z,psi,sigma,fix" and len(lines) == 1 + 200
    assert all(line.startswith("f2,") for line in lines[1:])
