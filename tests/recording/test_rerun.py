"""What `auvsim run --from RUN.mcap` takes from a log: the mission text, its overrides and seed, and
the files the mission named, absolute, from the logged configuration validated into a Mission again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from auvform.config.loader import file_overrides, mission_from_data
from auvform.errors import ConfigError
from auvform.recording.run_log import RunLogWriter, VehicleInfo
from auvform.recording.run_recording import RunRecording, read_rerun

KIN = Path(__file__).parents[1] / "data" / "byo" / "KinAuv.model.yaml"


def test_a_rerun_names_every_file_of_the_logged_mission_absolute(missions_dir: Path, tmp_path: Path) -> None:
    # As the loader leaves a mission whose files were relative to it: every path made absolute (the
    # files need not exist here: only the loader checks them, before a run).
    raw = yaml.safe_load((missions_dir / "formation_change.yaml").read_text())
    files = {"fmu": tmp_path / "models" / "KinAuv.fmu", "log": tmp_path / "logs" / "a.mcap",
             "bag": tmp_path / "bags" / "a.ros2.mcap", "grid": tmp_path / "data" / "current.nc"}
    by_id = {v["id"]: v for v in raw["vehicles"]}
    by_id["leader"]["replay"] = {"log": str(files["log"]), "vehicle": "leader"}
    by_id["f1"]["model"] = {**yaml.safe_load(KIN.read_text()), "fmu": str(files["fmu"])}
    by_id["f2"]["replay"] = {"log": str(files["bag"]), "track": "/f2/odom"}
    raw["environment"] = {"current": {"kind": "gridded", "file": str(files["grid"])}}
    mission = mission_from_data(raw, seed=7)
    text = tmp_path / "mission.yaml"
    text.write_text("name: as written\n")
    log = tmp_path / "run.mcap"
    RunRecording.open(log, mission, mission_path=text, overrides=("timing.duration_s=30",)).close()

    got_text, overrides, seed = read_rerun(log)
    assert (got_text, seed) == ("name: as written\n", 7)
    # The run's overrides, then the files: after them, so that they win over a relative path an
    # override of the original run gave; the same overrides a sweep gives its runs' copies.
    assert overrides == ["timing.duration_s=30", *file_overrides(mission)]
    assert overrides[1:] == [f"vehicles.leader.replay.log={files['log']}",
                             f"vehicles.f1.model.fmu={files['fmu']}",
                             f"vehicles.f2.replay.log={files['bag']}",
                             f"environment.current.file={files['grid']}"]


def test_a_log_without_a_configuration_gives_no_file_and_a_refused_one_is_named(tmp_path: Path) -> None:
    bare = tmp_path / "bare.mcap"
    RunLogWriter(bare, [VehicleInfo("L", 0, "leader", "Unicycle")],
                 metadata={"seed": "5", "overrides": '["seed=1"]'}).close()
    assert read_rerun(bare) == ("", ["seed=1"], 5)
    refused = tmp_path / "refused.mcap"
    RunLogWriter(refused, [VehicleInfo("L", 0, "leader", "Unicycle")],
                 metadata={"seed": "5", "resolved_config": json.dumps({"name": "x", "vehicles": []})}).close()
    with pytest.raises(ConfigError, match=r"refused\.mcap \(the configuration recorded in the log\)"):
        read_rerun(refused)
