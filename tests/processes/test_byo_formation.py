"""A formation with a vehicle FMU from another exporter (PythonFMU: its own names, degrees, ENU) as the
leader and as a follower, mixed with REMUS 100 followers; and the built-in FMUs flown as FMI 3."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.load import load_run

DATA = Path(__file__).parents[1] / "data" / "byo"

# The mapping as a vehicle's `model:` block of the mission below.
KIN = "\n" + textwrap.indent((DATA / "KinAuv.model.yaml").read_text(), " " * 6)

MISSION = f"""
name: byo-formation
seed: 1
timing: {{duration_s: 40, control_dt_s: 0.1}}
vehicles:
  - id: leader
    role: leader
    model:{KIN}
    initial: {{x: 0, y: 0, z: 5, psi: 0, u: 1.0}}
  - id: kin
    role: follower
    model:{KIN}
    leader: leader
    initial: {{x: -2, y: 5, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: pi/2}}
  - id: remus1
    role: follower
    model: Remus100
    leader: leader
    initial: {{x: 1, y: -5, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: -pi/2}}
  - id: remus2
    role: follower
    model: Remus100
    leader: kin
    initial: {{x: -1, y: 9, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: pi/2}}
leader_trajectory: {{type: line, start: [0, 0], heading: 0, speed: 1.0, depth: 5}}
inflection_points:
  - at: {{t: 20}}
    label: column
    shape: column
    spacing: 4
channel: perfect
"""


@pytest.fixture(scope="module")
def byo_mission(tmp_path_factory: pytest.TempPathFactory, byo_fmu) -> Path:
    folder = tmp_path_factory.mktemp("byo-mission")
    (folder / "models").symlink_to(byo_fmu("KinAuv").parent)
    path = folder / "mission.yaml"
    path.write_text(MISSION)
    return path


def test_a_third_party_fmu_leads_and_follows_over_zenoh_and_inproc_alike(byo_mission, tmp_path, auvsim,
                                                                           processes_with, payloads):
    # Run from another directory: the FMU is found beside the mission file, in every agent process.
    zenoh = auvsim("run", str(byo_mission), "--out", str(tmp_path / "zenoh"), "--quiet", cwd=tmp_path)
    inproc = auvsim("run", str(byo_mission), "--out", str(tmp_path / "inproc"), "--quiet",
                    "--transport", "inproc", cwd=tmp_path)
    assert zenoh.returncode == 0, zenoh.stderr
    assert inproc.returncode == 0, inproc.stderr
    assert payloads(tmp_path / "zenoh" / "run.mcap") == payloads(tmp_path / "inproc" / "run.mcap")
    run = load_run(tmp_path / "zenoh" / "run.mcap")
    assert {v.model for v in run.vehicles} == {"KinAuv", "Remus100"}
    leader = run.truth["leader"]
    # The ENU, degree FMU flies the NED line: north at 1 m/s, at the trajectory's depth.
    assert leader["x"][-1] == pytest.approx(40.0, abs=1.0)
    assert np.abs(leader["y"]).max() < 0.1 and leader["z"][-1] == pytest.approx(5.0, abs=0.1)
    # Every follower ends in the column, within three slots (4 m each) behind its leader.
    for follower, ahead in (("kin", "leader"), ("remus1", "leader"), ("remus2", "kin")):
        gap = np.hypot(run.truth[ahead]["x"][-1] - run.truth[follower]["x"][-1],
                       run.truth[ahead]["y"][-1] - run.truth[follower]["y"][-1])
        assert 2.0 < gap < 13.0, (follower, gap)
    assert processes_with(str(byo_mission)) == []
    # A rerun from the log finds the FMU although its copy of the mission is elsewhere.
    rerun = auvsim("run", "--from", str(tmp_path / "zenoh" / "run.mcap"), "--out", str(tmp_path / "rerun"),
                   "--quiet", "--transport", "inproc", cwd=tmp_path)
    assert rerun.returncode == 0, rerun.stderr
    assert payloads(tmp_path / "rerun" / "run.mcap") == payloads(tmp_path / "inproc" / "run.mcap")


def test_the_builtin_fmus_flown_as_fmi3_give_the_fmi2_results(missions_dir, tmp_path, auvsim):
    text = (missions_dir / "formation_change_acoustic.yaml").read_text()
    fmi3 = tmp_path / "fmi3.yaml"
    fmi3.write_text(text.replace("model: Remus100", "model: {builtin: Remus100, fmi: 3}"))
    assert fmi3.read_text() != text
    short = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
             "--set", "inflection_points.1.at.t=20", "--transport", "inproc", "--quiet"]
    fmi2 = missions_dir / "formation_change_acoustic.yaml"
    a = auvsim("run", str(fmi2), "--out", str(tmp_path / "a"), *short)
    b = auvsim("run", str(fmi3), "--out", str(tmp_path / "b"), *short)
    assert a.returncode == 0, a.stderr
    assert b.returncode == 0, b.stderr
    ra, rb = load_run(tmp_path / "a" / "run.mcap"), load_run(tmp_path / "b" / "run.mcap")
    assert {v.model for v in rb.vehicles} == {"Remus100-fmi3"}
    for vid, rows in ra.truth.items():
        other = rb.truth[vid]
        assert len(rows) == len(other) > 200
        for axis in ("x", "y", "z"):
            assert np.abs(rows[axis] - other[axis]).max() <= 1e-9, (vid, axis)


def test_a_sweep_flies_the_fmu_beside_the_mission_file(byo_mission, tmp_path, auvsim):
    # Each sweep run flies a copy of the mission in its own folder: the FMU stays beside the original.
    out = tmp_path / "sweep"
    res = auvsim("sweep", str(byo_mission), "--grid", "vehicles.kin.formation.l_d=3,5", "--seeds", "1",
                 "--jobs", "2", "--transport", "inproc", "--out", str(out),
                 "--set", "timing.duration_s=10", "--set", "inflection_points=[]", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    logs = sorted(out.rglob("run.mcap"))
    assert len(logs) == 2
    for log in logs:
        run = load_run(log)
        assert run.truth["leader"]["x"][-1] == pytest.approx(10.0, abs=1.0)
