"""RunLogWriter: a standard MCAP file (indexed, zstd, sim-time stamps), metadata, display topics."""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from auvform.errors import AuvsimError, ConfigError
from auvform.geometry import slot_position
from auvform.messages import (
    CONTROLLER_DTYPE,
    TRUTH_DTYPE,
    BatchKind,
    FormationCommand,
    MessageError,
    MissionEvent,
)
from auvform.recording import topics
from auvform.recording.frames import ned_to_enu
from auvform.recording.log_reader import read_log
from auvform.recording.run_log import RunLogWriter, VehicleInfo, read_run_info

VEHICLES = [VehicleInfo("L", 0, "leader", "Remus100"), VehicleInfo("f1", 1, "follower", "Remus100"),
            VehicleInfo("f2", 2, "follower", "Remus100")]
METADATA = {"mission_name": "demo", "seed": "42", "overrides": '["channel.loss.p=0.1"]', "version": "0.1.0",
            "git_commit": "abc123", "resolved_config": '{"name": "demo"}'}


def _track(vid: str, t: np.ndarray) -> np.ndarray:
    rows = np.zeros(len(t), dtype=TRUTH_DTYPE)
    rows["t"] = t
    rows["x"], rows["y"], rows["z"] = 1.5 * t, {"L": 0.0, "f1": 4.0, "f2": -4.0}[vid], 5.0
    rows["psi"] = 0.01 * t
    return rows


def _write(path: Path, order: list[str], t_end: float = 20.0, batch: int = 25,
           **kwargs: object) -> Counter[str]:
    t = np.arange(round(t_end / 0.1) + 1) * 0.1
    with RunLogWriter(path, VEHICLES, metadata=METADATA, attachments={"mission.yaml": b"name: demo\n"},
                      **kwargs) as w:
        w.write_formation_command(FormationCommand(0.0, "f1", 4.0, math.pi / 2))
        w.write_formation_command(FormationCommand(0.0, "f2", 4.0, -math.pi / 2))
        for start in range(0, len(t), batch):
            for vid in order:
                w.write_rows(BatchKind.TRUTH, vid, _track(vid, t[start:start + batch]))
        w.write_mission_event(MissionEvent(5.0, "vehicle_lost", "f2", "silent for 10 s"))
        w.write_summary({"interrupted": False})
    return Counter(topic for topic, *_ in _messages(path))


def _messages(path: Path) -> list[tuple[str, int, int, int, dict]]:
    with open(path, "rb") as f:
        return [(c.topic, m.log_time, m.publish_time, m.sequence, json.loads(m.data))
                for _, c, m in make_reader(f, validate_crcs=True).iter_messages(log_time_order=False)]


def _written(w: RunLogWriter, topic: str) -> int:
    """Messages of `topic` the open writer `w` has written so far: flushed, then read back from the
    unfinished file as after a crash."""
    w.flush()
    return sum(map(len, read_log(w.path, lambda c, _: c.topic == topic).messages.values()))


def test_the_file_is_indexed_zstd_mcap_stamped_in_simulation_time(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    counters = _write(path, ["L", "f1", "f2"])
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == sum(counters.values())
    assert summary.chunk_indexes and {ci.compression for ci in summary.chunk_indexes} == {"zstd"}
    messages = _messages(path)
    truth = [(log, pub, doc) for topic, log, pub, _, doc in messages if topic == "/f1/truth"]
    assert len(truth) == counters["/f1/truth"] == 201
    assert all(log == pub == round(doc["t"] * 1e9) for log, pub, doc in truth)
    for topic in counters:
        seqs = [s for tp, _, _, s, _ in messages if tp == topic]
        assert seqs == list(range(len(seqs))), topic


def test_metadata_attachment_and_run_info(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write(path, ["L", "f1", "f2"])
    with open(path, "rb") as f:
        reader = make_reader(f)
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    assert metadata[topics.RUN_METADATA_NAME] == METADATA
    vehicles = json.loads(metadata[topics.VEHICLES_METADATA_NAME]["vehicles"])
    assert [v["id"] for v in vehicles] == ["L", "f1", "f2"]
    assert attachments["mission.yaml"].data == b"name: demo\n"
    assert attachments["mission.yaml"].media_type == "application/yaml"
    info = read_run_info(path)
    assert (info.mission_text, info.seed, info.overrides) == ("name: demo\n", 42, ("channel.loss.p=0.1",))
    assert (info.version, info.commit, info.mission_name) == ("0.1.0", "abc123", "demo")
    assert json.loads(info.config_json) == {"name": "demo"}


def test_display_topics_are_decimated_and_in_enu(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    counters = _write(path, ["L", "f1", "f2"], display_rate_hz=2.0)
    assert counters["/L/truth"] == 201  # full rate
    assert counters["/L/pose"] == 41 and counters["/tf"] == 3 * 41 and counters["/scene"] == 41
    poses = [(log, doc) for topic, log, _, _, doc in _messages(path) if topic == "/f1/pose"]
    assert [log for log, _ in poses] == [round(k * 0.5e9) for k in range(41)]
    doc = poses[10][1]  # t = 5 s
    assert doc["frame_id"] == "world" and doc["timestamp"] == {"sec": 5, "nsec": 0}
    p = doc["pose"]["position"]
    assert (p["x"], p["y"], p["z"]) == pytest.approx(ned_to_enu(7.5, 4.0, 5.0))


def test_scene_draws_vehicles_and_slots_from_the_leader_truth(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write(path, ["L", "f1", "f2"])
    scenes = [doc for topic, _, _, _, doc in _messages(path) if topic == "/scene"]
    scene = scenes[20]  # t = 10 s
    by_id = {e["id"]: e for e in scene["entities"]}
    assert set(by_id) == {"L", "f1", "f2", "f1/slot", "f2/slot"}
    assert by_id["L"]["cubes"][0]["size"] == {"x": 1.6, "y": 0.19, "z": 0.19}
    leader = _track("L", np.array([10.0]))[0]
    expected = slot_position(leader["x"], leader["y"], leader["z"], leader["psi"], 4.0, math.pi / 2, 0.0)
    ball = by_id["f1/slot"]["spheres"][0]["pose"]["position"]
    assert (ball["x"], ball["y"], ball["z"]) == pytest.approx(ned_to_enu(*(float(v) for v in expected)))


def test_scene_does_not_depend_on_the_order_batches_arrive_in(tmp_path: Path) -> None:
    a, b = tmp_path / "a.mcap", tmp_path / "b.mcap"
    _write(a, ["L", "f1", "f2"], batch=25)
    _write(b, ["f2", "f1", "L"], batch=25)

    def scenes(path: Path) -> list[tuple[int, dict]]:
        return [(log, doc) for topic, log, _, _, doc in _messages(path) if topic == "/scene"]

    assert scenes(a) == scenes(b)
    assert [log for log, _ in scenes(a)] == [round(k * 0.5e9) for k in range(41)]


def test_a_vehicle_that_stops_reporting_does_not_freeze_the_scene(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    t = np.arange(1201) * 0.1
    with RunLogWriter(path, VEHICLES[:2], metadata={"seed": "1"}) as w:
        w.write_rows(BatchKind.TRUTH, "f1", _track("f1", t[:50]))  # f1 goes silent at t = 5 s
        for start in range(0, len(t), 100):
            w.write_rows(BatchKind.TRUTH, "L", _track("L", t[start:start + 100]))
        # Before close: every tick up to 30 s behind the newest one is out already.
        assert _written(w, "/scene") >= 2 * (120 - 30)
    scenes = [doc for topic, _, _, _, doc in _messages(path) if topic == "/scene"]
    assert len(scenes) == 241
    assert {e["id"] for e in scenes[-1]["entities"]} == {"L", "f1"}  # f1 at its last known pose


def test_telemetry_later_than_the_scene_lag_does_not_draw_a_tick_twice(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    t = np.arange(1201) * 0.1
    with RunLogWriter(path, VEHICLES[:2], metadata={"seed": "1"}, scene_lag_s=30.0) as w:
        # The leader's 120 s first: ticks up to 90 s are drawn.
        w.write_rows(BatchKind.TRUTH, "L", _track("L", t))
        w.write_rows(BatchKind.TRUTH, "f1", _track("f1", t))  # then f1's, most of it for ticks already drawn
    scenes = [(log, doc) for topic, log, _, _, doc in _messages(path) if topic == "/scene"]
    assert [log for log, _ in scenes] == [round(k * 0.5e9) for k in range(241)]  # once each
    ids = [{e["id"] for e in doc["entities"]} for _, doc in scenes]
    assert ids[0] == {"L"} and ids[-1] == {"L", "f1"}


def test_mission_events_and_formation_changes_go_to_the_log_topic(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write(path, ["L", "f1", "f2"])
    logs = [doc for topic, _, _, _, doc in _messages(path) if topic == "/log"]
    assert [d["level"] for d in logs] == [2, 2, 3]  # INFO, INFO, WARNING
    assert logs[0]["message"].startswith("f1: formation l_d=4 m alpha_d=90 deg")
    assert logs[2]["message"] == "vehicle_lost f2 silent for 10 s"


def test_non_finite_values_are_written_as_null(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    rows = _track("L", np.arange(3) * 0.1)
    rows["rpm"][1] = np.inf
    ctrl = np.zeros(2, dtype=CONTROLLER_DTYPE)
    ctrl["est_x"] = np.nan
    with RunLogWriter(path, VEHICLES, metadata={}) as w:
        w.write_rows(BatchKind.TRUTH, "L", rows)
        w.write_rows(BatchKind.CONTROLLER, "f1", ctrl)
    docs = {(topic, doc["t"]): doc for topic, _, _, _, doc in _messages(path)
            if topic in ("/L/truth", "/f1/controller")}
    assert docs[("/L/truth", 0.1)]["rpm"] is None and docs[("/L/truth", 0.2)]["rpm"] == 0.0
    assert docs[("/f1/controller", 0.0)]["est_x"] is None
    assert docs[("/f1/controller", 0.0)]["mode"] == "no_leader_data"


def test_invalid_telemetry_is_a_message_error(tmp_path: Path) -> None:
    with RunLogWriter(tmp_path / "run.mcap", VEHICLES, metadata={}) as w:
        rows = _track("L", np.arange(3) * 0.1)
        with pytest.raises(MessageError, match="unknown vehicle"):
            w.write_rows(BatchKind.TRUTH, "x9", rows)
        with pytest.raises(MessageError, match="wrong dtype"):
            w.write_rows(BatchKind.CONTROLLER, "f1", rows)
        bad = rows.copy()
        bad["t"][1] = np.nan
        with pytest.raises(MessageError, match="times"):
            w.write_rows(BatchKind.TRUTH, "L", bad)
        with pytest.raises(MessageError, match="not finite"):
            w.write_mission_event(MissionEvent(-1.0, "x"))
        with pytest.raises(MessageError, match="non-finite"):
            w.write_formation_command(FormationCommand(1.0, "f1", math.nan, 0.0))
        assert _written(w, "/L/truth") == 0


def test_close_is_idempotent_and_writing_after_it_fails(tmp_path: Path) -> None:
    w = RunLogWriter(tmp_path / "run.mcap", VEHICLES, metadata={})
    w.close()
    w.close()
    with pytest.raises(RuntimeError, match="closed"):
        w.write_rows(BatchKind.TRUTH, "L", _track("L", np.arange(2) * 0.1))


def test_configuration_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="display_rate_hz"):
        RunLogWriter(tmp_path / "a.mcap", VEHICLES, metadata={}, display_rate_hz=0.0)
    with pytest.raises(ConfigError, match="unique"):
        RunLogWriter(tmp_path / "b.mcap", [VEHICLES[0], VEHICLES[0]], metadata={})
    with pytest.raises(ConfigError, match="role"):
        VehicleInfo("L", 0, "boss", "Remus100")
    with pytest.raises(ConfigError, match="id"):
        VehicleInfo("a/b", 0, "leader", "Remus100")
    with pytest.raises(AuvsimError, match="cannot create the run log"):
        RunLogWriter(tmp_path / "missing" / "run.mcap", VEHICLES, metadata={})


def _held(t: np.ndarray, l_d: np.ndarray, alpha_d: float) -> np.ndarray:
    """Controller rows of f1 following L (address 0) with the given formation, desired depth 6 m."""
    rows = np.zeros(len(t), dtype=CONTROLLER_DTYPE)
    rows["t"], rows["leader"], rows["mode"], rows["des_z"] = t, 0, 2, 6.0
    rows["l_d"], rows["alpha_d"] = l_d, alpha_d
    return rows


def _widening_run(path: Path, command_first: bool) -> list[dict]:
    """f1 widens from 4 m to 8 m at t = 5 s; the command comes before or after the telemetry."""
    t = np.arange(101) * 0.1
    with RunLogWriter(path, VEHICLES[:2], metadata={}) as w:
        w.write_formation_command(FormationCommand(0.0, "f1", 4.0, math.pi / 2))
        late = FormationCommand(5.0, "f1", 8.0, math.pi / 2)
        if command_first:
            w.write_formation_command(late)
        for vid in ("L", "f1"):
            w.write_rows(BatchKind.TRUTH, vid, _track(vid, t))
        w.write_rows(BatchKind.CONTROLLER, "f1", _held(t, np.where(t < 5.0 - 1e-9, 4.0, 8.0), math.pi / 2))
        assert _written(w, "/scene") == 21  # every tick complete: nothing waits for close
        if not command_first:
            w.write_formation_command(late)
    return [doc for topic, _, _, _, doc in _messages(path) if topic == "/scene"]


def test_slots_follow_the_controllers_formation_whenever_the_command_arrives(tmp_path: Path) -> None:
    scenes = _widening_run(tmp_path / "early.mcap", command_first=True)
    assert _widening_run(tmp_path / "late.mcap", command_first=False) == scenes
    slot = {e["id"]: e for e in scenes[10]["entities"]}["f1/slot"]["spheres"][0]["pose"]["position"]
    leader = _track("L", np.array([5.0]))[0]
    x, y, _ = slot_position(leader["x"], leader["y"], leader["z"], leader["psi"], 8.0, math.pi / 2, 0.0)
    assert (slot["x"], slot["y"], slot["z"]) == pytest.approx(ned_to_enu(float(x), float(y), 6.0))


def test_scenes_wait_for_the_followers_controller_rows(tmp_path: Path) -> None:
    t = np.arange(101) * 0.1
    with RunLogWriter(tmp_path / "run.mcap", VEHICLES[:2], metadata={}) as w:
        for vid in ("L", "f1"):
            w.write_rows(BatchKind.TRUTH, vid, _track(vid, t))
        assert _written(w, "/scene") == 0
        w.write_rows(BatchKind.CONTROLLER, "f1", _held(t[:50], np.full(50, 4.0), math.pi / 2))
        assert _written(w, "/scene") == 10  # ticks 0.0 .. 4.5 s
