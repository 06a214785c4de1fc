"""Sweeps and zenoh runs on a real two-node Ray cluster: placement, identical results, Ctrl-C."""

from __future__ import annotations

import csv
import glob
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

# One cluster at a time: in a parallel run (pytest -n) this module's tests share one worker.
pytestmark = pytest.mark.xdist_group("ray")

# formation_change.yaml cut short, over an acoustic link with jitter so that seeds differ.
SHORT = ["--set", "timing.duration_s=12", "--set", "inflection_points.0.at.t=4",
         "--set", "inflection_points.1.at.t=8", "--set", "channel=micromodem_psk",
         "--set", "channel.jitter_s=0.1"]


def _table(path: Path, drop: tuple[str, ...] = ("run.wall_s",)) -> list[dict[str, str]]:
    # run.wall_s is the one column that is wall-clock time, not a result.
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(f)]


def test_a_ray_sweep_runs_on_both_nodes_and_equals_the_local_backend(two_nodes, missions_dir: Path,
                                                                     tmp_path: Path, auvsim) -> None:
    sweep = ["sweep", str(missions_dir / "formation_change.yaml"), *SHORT,
             "--grid", "channel.tdma.cycle_s=1,2", "--seeds", "2"]
    ray_out, local_out = tmp_path / "ray", tmp_path / "local"
    res = auvsim(*sweep, "--out", str(ray_out), "--backend", "ray", "--ray-address", two_nodes.address)
    assert res.returncode == 0, res.stderr
    assert "4/4 runs finished (4 started" in res.stderr
    nodes = {json.loads(Path(p).read_text())["node"] for p in glob.glob(str(ray_out / "runs/*/metrics.json"))}
    assert nodes == two_nodes.node_ids  # one CPU per node, one CPU per run: both nodes worked
    res = auvsim(*sweep, "--out", str(local_out), "--jobs", "2")
    assert res.returncode == 0, res.stderr
    ray_rows, local_rows = _table(ray_out / "results.csv"), _table(local_out / "results.csv")
    assert len(ray_rows) == 4 and ray_rows == local_rows
    assert len({r["mean.rms_position_error_m"] for r in ray_rows}) == 4  # the runs really differ
    wall = ("run.wall_s.mean", "run.wall_s.ci95")
    assert _table(ray_out / "summary.csv", wall) == _table(local_out / "summary.csv", wall)
    # Resumable across backends: the local backend finds every run the cluster made.
    again = auvsim(*sweep, "--out", str(ray_out))
    assert again.returncode == 0, again.stderr
    assert "(0 started, 4 already done)" in again.stderr


def test_a_zenoh_run_across_two_nodes_logs_as_a_local_run(two_nodes, missions_dir: Path, tmp_path: Path,
                                                          payloads, auvsim, processes_with) -> None:
    mission = tmp_path / "mission.yaml"
    mission.write_text((missions_dir / "formation_change.yaml").read_text())
    args = [str(mission), *SHORT, "--quiet"]
    placed = auvsim("run", *args, "--out", str(tmp_path / "ray"), "--ray-address", two_nodes.address)
    assert placed.returncode == 0, placed.stderr
    local = auvsim("run", *args, "--out", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    where = json.loads((tmp_path / "ray" / "placement.json").read_text())["nodes"]
    agents = {node for name, node in where.items() if name.startswith("agent:")}
    assert agents == two_nodes.node_ids
    assert where["recorder"] == where["mission"] == where["router"]
    a, b = payloads(tmp_path / "ray" / "run.mcap"), payloads(tmp_path / "local" / "run.mcap")
    assert len(a) > 5 and a == b
    assert processes_with(str(mission)) == []


def _interrupt_once(argv: list[str], ready: Callable[[], bool],
                    what: str) -> tuple[subprocess.Popen, str]:
    """Start `argv`, send it SIGINT once `ready()` (failing with `what` after 120 s), and return the
    process and its stderr once it has exited."""
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not ready():
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() < deadline, f"{what} within 120 s"
            time.sleep(0.1)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc, err


def test_ctrl_c_during_a_ray_sweep_leaves_no_process_on_either_node(two_nodes, missions_dir: Path,
                                                                    tmp_path: Path, processes_with) -> None:
    out = tmp_path / "interrupted"
    argv = [sys.executable, "-m", "auvform.cli", "sweep", str(missions_dir / "formation_change.yaml"),
            "--set", "timing.duration_s=600", "--grid", "channel.tdma.cycle_s=1,2,3", "--out", str(out),
            "--backend", "ray", "--ray-address", two_nodes.address]
    # Two runs at once on two nodes of one CPU each: one on each node.
    proc, err = _interrupt_once(argv, lambda: len(processes_with(f"{out}/runs/")) >= 2,
                                "the runs did not start")
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert processes_with(str(out)) == []
    assert not glob.glob(str(out / "runs" / "*" / "metrics.json"))  # 600 s runs: none could finish


def test_ctrl_c_during_a_placed_run_stops_every_process_and_finishes_the_log(
        two_nodes, missions_dir: Path, tmp_path: Path, processes_with) -> None:
    from auvform.analysis.load import load_run

    mission = tmp_path / "mission.yaml"
    mission.write_text((missions_dir / "formation_change.yaml").read_text())
    out = tmp_path / "ray"
    argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet",
            "--ray-address", two_nodes.address, "--realtime", "--rtf", "5", "--set", "timing.duration_s=600"]
    log = out / "run.mcap"
    proc, err = _interrupt_once(argv, lambda: log.exists() and log.stat().st_size >= 50_000,
                                "no telemetry was written")
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert processes_with(str(mission)) == []
    rec = load_run(out / "run.mcap")
    assert not rec.truncated
    assert rec.summary is not None and rec.summary["interrupted"] is True
    assert 0 < rec.t_end < 590
