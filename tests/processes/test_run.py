"""`auvsim run` end to end: separate OS processes over Zenoh, a valid MCAP, determinism, faults."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import auvform.in_process
from auvform.analysis.load import load_run
from auvform.cli import main
from auvform.messages import EventKind


def _wait_until_stepping(log: Path, vehicle: str, deadline: float) -> None:
    """Until the log being written holds ground truth of `vehicle`: the run is under way, however
    slowly its processes started (a partial log reads as a truncated one, complete chunks only)."""
    while time.monotonic() < deadline:
        if log.exists():
            try:
                run = load_run(log)
            except Exception:  # the file's first bytes are not written yet
                run = None
            if run is not None and vehicle in run.truth and len(run.truth[vehicle]["t"]):
                return
        time.sleep(0.2)
    raise AssertionError(f"{log} never held ground truth of {vehicle}")


def _copy_mission(missions_dir: Path, tmp_path: Path, name: str = "formation_change.yaml") -> Path:
    dst = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / name, dst)
    return dst


SHORT = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
         "--set", "inflection_points.1.at.t=20"]


def test_run_over_zenoh_writes_a_valid_mcap_and_a_summary(
    missions_dir: Path, tmp_path: Path, auvsim, processes_with
) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    out = tmp_path / "zenoh"
    res = auvsim("run", str(mission), "--out", str(out), *SHORT)
    assert res.returncode == 0, res.stderr
    assert "f1" in res.stdout and "f3" in res.stdout
    run = load_run(out / "run.mcap")
    assert not run.truncated
    assert set(run.truth) == {"leader", "f1", "f2", "f3"}
    assert len(run.truth["f1"]) == 300
    end = run.mission_events[-1]
    assert end.kind is EventKind.MISSION_END and not end.interrupted and end.stepping_s > 0
    assert processes_with(str(mission)) == []


def test_zenoh_and_inproc_give_identical_payloads_and_reruns_repeat(
    missions_dir: Path, tmp_path: Path, auvsim, processes_with, payloads
) -> None:
    mission = _copy_mission(missions_dir, tmp_path, "formation_change_acoustic.yaml")
    # The second change fires on the leader's position (about x = 45 m at t = 30 s): with agents
    # running a window apart, it must still fire at the same window in both transports.
    args = ["--set", "timing.duration_s=40", "--set", "inflection_points.0.at.t=15",
            "--set", "inflection_points.1.at={x: 45, y: 0, radius: 3}"]
    a = auvsim("run", str(mission), "--out", str(tmp_path / "a"), *args)
    b = auvsim("run", str(mission), "--out", str(tmp_path / "b"), *args)
    c = auvsim("run", str(mission), "--out", str(tmp_path / "c"), "--transport", "inproc", *args)
    for res in (a, b, c):
        assert res.returncode == 0, res.stderr
    pa, pb, pc = (payloads(tmp_path / d / "run.mcap") for d in "abc")
    assert pa.keys() == pc.keys()
    assert pa == pb
    assert pa == pc
    # The mission events too, but for the wall clock (the mission service's stepping time, wall_time).
    ea, ec = ([(e.t, e.kind, e.vehicle, e.interrupted, "" if e.kind is EventKind.MISSION_END else e.detail)
               for e in load_run(tmp_path / d / "run.mcap").mission_events] for d in "ac")
    assert ea == ec and len(ea) > 5
    # The acoustic run really used the modem: some frames delivered and some dropped or delayed.
    run = load_run(tmp_path / "a" / "run.mcap")
    assert len(run.modem) > 0
    assert next(c.t for c in run.formation_commands if c.label == "line abreast") == pytest.approx(30, abs=3)


def test_a_different_seed_changes_the_acoustic_run(
    missions_dir: Path, tmp_path: Path, auvsim, processes_with, payloads
) -> None:
    mission = _copy_mission(missions_dir, tmp_path, "formation_change_acoustic.yaml")
    args = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=15",
            "--set", "inflection_points.1.at.t=25", "--transport", "inproc", "--set", "channel.loss.p=0.3"]
    a = auvsim("run", str(mission), "--out", str(tmp_path / "a"), "--seed", "1", *args)
    b = auvsim("run", str(mission), "--out", str(tmp_path / "b"), "--seed", "2", *args)
    assert a.returncode == 0 and b.returncode == 0
    assert payloads(tmp_path / "a" / "run.mcap") != payloads(tmp_path / "b" / "run.mcap")


def test_invalid_mission_exits_2_naming_the_field_and_starts_nothing(
    missions_dir: Path, tmp_path: Path, auvsim, processes_with
) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    out = tmp_path / "bad"
    res = auvsim("run", str(mission), "--out", str(out), "--set", "vehicles.f2.formation.l_d=-1")
    assert res.returncode == 2
    assert "vehicles[f2].formation.l_d" in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()
    assert processes_with(str(mission)) == []


def test_kill_9_of_a_follower_the_run_finishes_and_records_the_loss(
    missions_dir: Path, tmp_path: Path, auvsim, processes_with
) -> None:
    mission = _copy_mission(missions_dir, tmp_path, "formation_change_acoustic.yaml")
    out = tmp_path / "fault"
    proc = subprocess.Popen([sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out),
                             "--quiet", "--set", "timing.duration_s=450", "--realtime", "--rtf", "30",
                             "--set", "timing.liveliness_timeout_s=3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = None
    deadline = time.monotonic() + 60
    while victim is None and time.monotonic() < deadline:
        pids = [p for p in processes_with(str(mission)) if "--id f2" in Path(f"/proc/{p}/cmdline")
                .read_bytes().replace(b"\0", b" ").decode()]
        victim = pids[0] if pids else None
        time.sleep(0.2)
    assert victim is not None
    # Kill it once it is stepping (its ground truth is in the log), so not before it has joined.
    _wait_until_stepping(out / "run.mcap", "f2", deadline + 60)
    os.kill(victim, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    run = load_run(out / "run.mcap")
    lost = [e for e in run.mission_events if e.kind == "vehicle_lost"]
    assert [e.vehicle for e in lost] == ["f2"]
    # The others went on to the end of the mission.
    for vid in ("leader", "f1", "f3"):
        assert run.truth[vid]["t"][-1] == pytest.approx(449.9, abs=0.5)
    assert run.truth["f2"]["t"][-1] < 440
    assert processes_with(str(mission)) == []


def test_run_from_a_log_repeats_the_run(missions_dir: Path, tmp_path: Path, auvsim, processes_with,
                                        payloads) -> None:
    mission = _copy_mission(missions_dir, tmp_path, "formation_change_acoustic.yaml")
    first = auvsim("run", str(mission), "--out", str(tmp_path / "first"), "--transport", "inproc",
                   "--seed", "5", "--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
                   "--set", "inflection_points.1.at.t=20")
    assert first.returncode == 0, first.stderr
    mission.unlink()  # the log must be enough
    again = auvsim("run", "--from", str(tmp_path / "first" / "run.mcap"), "--out", str(tmp_path / "again"),
                   "--transport", "inproc")
    assert again.returncode == 0, again.stderr
    assert payloads(tmp_path / "first" / "run.mcap") == payloads(tmp_path / "again" / "run.mcap")
    assert load_run(tmp_path / "again" / "run.mcap").metadata["auvsim"]["seed"] == "5"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_an_inproc_run_asks_it_to_stop_and_raises_nothing_inside_it(
        sig: int, missions_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # An exception raised wherever the signal lands could cut the MCAP writer short mid-chunk; the
    # run loop must only see stop() turn true, and the command exit 130 once the run has returned.
    seen: list[str] = []

    def fake_run(mission, out_path, *, stop, **kwargs) -> None:
        assert not stop()
        os.kill(os.getpid(), sig)
        time.sleep(0.05)  # the handler has run by now (signals are handled between bytecodes)
        seen.append(f"stop={stop()}")  # not reached if the signal raised here

    monkeypatch.setattr(auvform.in_process, "run_inproc", fake_run)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    code = main(["run", str(_copy_mission(missions_dir, tmp_path)), "--out", str(tmp_path / "r"),
                 "--transport", "inproc", "--quiet"])
    assert seen == ["stop=True"]
    assert code == 130
    assert {s: signal.getsignal(s) for s in handlers} == handlers  # the command's handlers are gone


def test_sigterm_of_an_inproc_run_still_leaves_a_finished_log(missions_dir: Path, tmp_path: Path) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    out = tmp_path / "term"
    proc = subprocess.Popen([sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out),
                             "--transport", "inproc", "--set", "timing.duration_s=30000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_until_stepping(out / "run.mcap", "leader", time.monotonic() + 60)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    run = load_run(out / "run.mcap")
    assert not run.truncated
    assert run.summary["interrupted"] is True
    assert run.mission_events[-1].kind is EventKind.MISSION_END and run.mission_events[-1].interrupted
    assert 0 < run.t_end < 29999
