"""Runs that did not get to their end (interrupted, truncated) and frames still in flight at the end:
real runs, analysed as a user would."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auvform.analysis.load import load_run
from auvform.messages import EventKind

ROOT = Path(__file__).resolve().parents[2]


def _analyze(log: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "auvform.cli", "analyze", str(log), *extra],
                          capture_output=True, text=True, timeout=120)


def test_an_interrupted_zenoh_run_says_so_and_is_measured_over_the_shared_span(
        tmp_path: Path, processes_with) -> None:
    mission = tmp_path / f"interrupted-{tmp_path.name}.yaml"
    shutil.copy(ROOT / "mission" / "formation_change.yaml", mission)  # a perfect channel
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out),
                             "--set", "timing.duration_s=3000", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = out / "run.mcap"
    deadline = time.monotonic() + 120
    while not (log.exists() and log.stat().st_size > 0) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert processes_with(str(mission)) == []

    run = load_run(log)
    ends = {vid: float(rows["t"][-1]) for vid, rows in run.truth.items()}
    assert len(ends) == 4 and max(ends.values()) < 3000
    end = [e for e in run.mission_events if e.kind is EventKind.MISSION_END]
    assert len(end) == 1 and end[0].interrupted
    # The recorded end is where the run got (the furthest vehicle's next tick), not the planned 3000 s.
    assert end[0].t == pytest.approx(max(ends.values()) + 0.1)

    res = _analyze(log, "--json", "--csv", str(tmp_path / "csv"))
    assert res.returncode == 0, res.stderr
    m = json.loads(res.stdout)
    assert m["interrupted"] is True and m["planned_duration_s"] == 3000
    shared = min(ends.values())
    assert m["t_end_s"] == pytest.approx(shared)
    [warning] = [w for w in m["warnings"] if "interrupted" in w]
    assert warning.startswith(f"the run was interrupted at t={end[0].t:g} s of the planned 3000 s: metrics "
                              f"cover t <= {shared:g} s, the span all vehicles share")
    assert f"auvsim analyze: warning: {warning}" in res.stderr
    # A perfect channel delivers every frame whose fate the shared span holds.
    assert m["packet_delivery_ratio"] == 1.0
    assert all(f["packet_delivery_ratio"] == 1.0 for f in m["followers"].values())
    with open(tmp_path / "csv" / "mission_events.csv") as f:
        [row] = [r for r in csv.DictReader(f) if r["kind"] == "mission_end"]
    assert float(row["t"]) == pytest.approx(end[0].t)

    table = _analyze(log)
    assert table.returncode == 0
    head = table.stdout.splitlines()[:2]
    assert head[0].endswith("(INTERRUPTED)") and head[1] == f"incomplete run: {warning}"


@pytest.fixture(scope="module")
def perfect_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("perfect") / "run"
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "run",
                          str(ROOT / "mission" / "paper" / "straight_1m.yaml"), "--out", str(out), "--quiet",
                          "--transport", "inproc", "--set", "timing.duration_s=20"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return out / "run.mcap"


def test_a_perfect_link_delivers_every_frame_and_counts_the_last_one_in_flight(perfect_log: Path) -> None:
    res = _analyze(perfect_log, "--json")
    assert res.returncode == 0, res.stderr
    m = json.loads(res.stdout)
    assert m["warnings"] == [] and m["interrupted"] is False
    assert m["packet_delivery_ratio"] == 1.0
    # The leader's frame of the last tick is still travelling when the run ends: one per follower.
    assert m["frames"]["in_flight"] == 4 and m["frames"]["dropped"] == 0
    for f in m["followers"].values():
        assert f["packet_delivery_ratio"] == 1.0 and f["frames_in_flight"] == 1
        assert f["phases"][-1]["frames_in_flight"] == 1
    assert "4 in flight at the end (not counted)" in _analyze(perfect_log).stdout


def test_a_truncated_log_says_so_and_is_measured_over_the_shared_span(perfect_log: Path,
                                                                      tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    data = perfect_log.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    run = load_run(cut)
    assert run.truncated
    shared = min(float(rows["t"][-1]) for rows in run.truth.values())
    res = _analyze(cut, "--json")
    assert res.returncode == 0, res.stderr
    m = json.loads(res.stdout)
    assert m["truncated"] is True and m["t_end_s"] == pytest.approx(shared)
    assert any(w.startswith(f"the log is truncated: metrics cover t <= {shared:g} s") for w in m["warnings"])
