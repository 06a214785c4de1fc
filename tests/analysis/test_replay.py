"""`replay:` vehicles: flown from a log instead of simulated, against simulated followers."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.load import load_run
from auvform.analysis.metrics import run_metrics
from auvform.config.loader import load_mission
from auvform.errors import ConfigError
from auvform.vehicle.replay import STATE_FIELDS, ReplayVehicle

SHORT = ["--set", "timing.duration_s=40", "--set", "inflection_points.0.at.t=15",
         "--set", "inflection_points.1.at.t=30"]


def _run(auvsim, mission: Path, out: Path, *args: str) -> Path:
    res = auvsim("run", str(mission), "--out", str(out), "--quiet", *SHORT, *args)
    assert res.returncode == 0, res.stderr
    return out / "run.mcap"


def test_replaying_a_runs_leader_from_its_own_log_gives_the_run_exactly(
        missions_dir: Path, tmp_path: Path, auvsim, payloads, processes_with) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    a = _run(auvsim, mission, tmp_path / "a", "--transport", "inproc")
    replay = ["--set", f"vehicles.leader.replay={{log: {a}, vehicle: leader}}"]
    b = _run(auvsim, mission, tmp_path / "b", "--transport", "inproc", *replay)
    c = _run(auvsim, mission, tmp_path / "c", *replay)  # separate processes over Zenoh
    pa, pb, pc = payloads(a), payloads(b), payloads(c)
    assert pb == pc  # zenoh == inproc
    # The leader's states, frames and guidance commands are those of run A, so is everything else.
    assert pb == pa
    ma, mb = run_metrics(load_run(a)), run_metrics(load_run(b))
    assert mb["followers"] == ma["followers"]
    assert processes_with(str(mission)) == []


def test_a_follower_flies_against_a_leader_recorded_in_a_bag(missions_dir: Path, tmp_path: Path,
                                                              auvsim) -> None:
    mission = tmp_path / "m.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    a = _run(auvsim, mission, tmp_path / "a", "--transport", "inproc")
    bag = tmp_path / "a.ros2.mcap"
    assert auvsim("export", str(a), "--ros2", str(bag)).returncode == 0
    replay = ["--set", f"vehicles.leader.replay={{log: {bag}, track: /leader/odom}}"]
    b = _run(auvsim, mission, tmp_path / "b", "--transport", "inproc", *replay)
    ra, rb = load_run(a), load_run(b)
    # The bag holds the leader's truth on the ticks in ENU: back in NED it is the same to rounding.
    for f in ("x", "y", "z", "u"):
        assert rb.truth["leader"][f] == pytest.approx(ra.truth["leader"][f], abs=1e-9)
    ma, mb = run_metrics(ra), run_metrics(rb)
    for fid, m in ma["followers"].items():
        got = mb["followers"][fid]
        assert got["rms_position_error_m"] == pytest.approx(m["rms_position_error_m"], abs=1e-6)
        assert got["packet_delivery_ratio"] == m["packet_delivery_ratio"]


def test_a_rerun_and_a_sweep_of_a_mission_with_a_relative_replay_log_find_the_log(
        missions_dir: Path, tmp_path: Path, auvsim, payloads) -> None:
    # The mission names its replay log relative to itself; `auvsim run --from` writes the logged
    # mission text into the new run's folder and sweeps write a copy into each run's, where that
    # relative path leads nowhere.
    import yaml

    from auvform.config.loader import file_overrides, load_mission
    from auvform.experiments.runner import RunJob, RunSpec, run_argv
    from auvform.recording.run_recording import read_rerun

    a = _run(auvsim, missions_dir / "formation_change.yaml", tmp_path / "a", "--transport", "inproc")
    folder = tmp_path / "missions"
    (folder / "logs").mkdir(parents=True)
    shutil.copy(a, folder / "logs" / "a.mcap")
    raw = yaml.safe_load((missions_dir / "formation_change.yaml").read_text())
    for v in raw["vehicles"]:
        if v["id"] == "leader":
            v["replay"] = {"log": "logs/a.mcap", "vehicle": "leader"}
    mission = folder / "replayed.yaml"
    mission.write_text(yaml.safe_dump(raw, sort_keys=False))
    log = (folder / "logs" / "a.mcap").resolve()
    assert f"vehicles.leader.replay.log={log}" in file_overrides(load_mission(mission))
    # A sweep's run flies a copy in its own folder: the log is named absolute, after the run's
    # overrides, so that one naming it relative to the mission file finds it too.
    moved = folder / "logs" / "moved.mcap"
    shutil.copy(a, moved)
    spec = RunSpec("r", tmp_path / "sweep" / "r", mission, ("vehicles.leader.replay.log=logs/moved.mcap",), 1)
    argv = run_argv(RunJob(spec, mission.read_text(), "key", "inproc", None), spec.run_dir / "mission.yaml")
    assert argv[-2:] == ["--set", f"vehicles.leader.replay.log={moved.resolve()}"]
    b = _run(auvsim, mission, tmp_path / "b", "--transport", "inproc")
    assert f"vehicles.leader.replay.log={log}" in read_rerun(b)[1]
    res = auvsim("run", "--from", str(b), "--out", str(tmp_path / "c"), "--transport", "inproc", "--quiet")
    assert res.returncode == 0, res.stderr
    assert payloads(tmp_path / "c" / "run.mcap") == payloads(b)


def test_replay_vehicle_interpolates_between_samples_and_holds_past_the_end() -> None:
    t = np.array([0.0, 1.0, 2.0])
    states = np.zeros((3, len(STATE_FIELDS)))
    states[:, 0] = [0.0, 10.0, 30.0]  # x
    states[:, 5] = [3.0, -3.0, -2.9]  # psi crosses +-pi between the first two samples
    v = ReplayVehicle(t, states)
    assert v.state_tuple()[0] == 0.0
    v.step(0.5)
    x, psi = v.state_tuple()[0], v.state_tuple()[5]
    assert x == 5.0
    assert abs(abs(psi) - np.pi) < 0.2  # through pi, not through 0
    v.step(0.5)
    assert v.state_tuple() == tuple(states[1])
    for _ in range(4):
        v.step(0.5)
    assert v.pose().x == 30.0 and v.time == 3.0


def test_replay_log_must_exist_and_name_a_track(tmp_path: Path, missions_dir: Path) -> None:
    m = missions_dir / "formation_change.yaml"
    with pytest.raises(ConfigError, match=r"vehicles\[leader\]\.replay\.log: no such log"):
        load_mission(m, [f"vehicles.leader.replay={{log: {tmp_path / 'none.mcap'}, vehicle: leader}}"])
    with pytest.raises(ConfigError, match=r"vehicles\[leader\]\.replay\.vehicle: give either"):
        load_mission(m, [f"vehicles.leader.replay={{log: {m}}}"])


@pytest.mark.parametrize("transport", ["inproc", "zenoh"])
def test_a_log_without_the_replayed_vehicle_stops_the_run_before_it_starts(
        missions_dir: Path, tmp_path: Path, auvsim, transport: str) -> None:
    a = _run(auvsim, missions_dir / "formation_change_acoustic.yaml", tmp_path / "a", "--transport", "inproc")
    out = tmp_path / "b"
    res = auvsim("run", str(missions_dir / "formation_change_acoustic.yaml"), "--out", str(out), "--quiet",
                 "--transport", transport, *SHORT,
                 "--set", f"vehicles.leader.replay={{log: {a}, vehicle: nobody}}", timeout=60)
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"auvsim run: error: {missions_dir / 'formation_change_acoustic.yaml'}: "
        f"vehicles[leader].replay.vehicle: {a} has no track of 'nobody' "
        "(it has leader, f1, f2, f3)"]
    assert not out.exists()


def test_a_replay_log_that_is_not_a_log_is_named_by_validate_and_run(
        missions_dir: Path, tmp_path: Path, auvsim) -> None:
    mission = missions_dir / "formation_change.yaml"
    text = tmp_path / "notes.mcap"
    text.write_text("not a log")
    replay = f"vehicles.leader.replay={{log: {text}, vehicle: leader}}"
    line = (f"{mission}: vehicles[leader].replay.log: {text}: not an MCAP file (it does not start with the "
            "MCAP magic bytes)")
    res = auvsim("validate", str(mission), "--set", replay)
    assert res.returncode == 2
    assert res.stderr.splitlines() == [f"auvsim validate: error: {line}"]
    out = tmp_path / "run"
    res = auvsim("run", str(mission), "--out", str(out), "--set", replay, "--transport", "inproc")
    assert res.returncode == 2
    assert res.stderr.splitlines() == [f"auvsim run: error: {line}"]
    assert not out.exists()
