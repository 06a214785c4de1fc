"""load_run: a written log comes back as the same arrays, from complete and damaged files alike."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.load import load_run, missing_batches
from auvform.errors import AuvsimError
from auvform.messages import (
    CONTROLLER_DTYPE,
    MODEM_EVENT_DTYPE,
    TRUTH_DTYPE,
    BatchKind,
    DropReason,
    FormationCommand,
    MissionEvent,
    ModemEventKind,
)
from auvform.recording.run_log import RunLogWriter, VehicleInfo

VEHICLES = [VehicleInfo("L", 0, "leader", "Remus100"), VehicleInfo("f1", 1, "follower", "Unicycle")]


def _random_rows(dtype: np.dtype, n: int, rng: np.random.Generator) -> np.ndarray:
    rows = np.zeros(n, dtype=dtype)
    for name in dtype.names:
        if dtype[name].kind == "f":
            rows[name] = rng.normal(scale=100.0, size=n)
    rows["t"] = np.arange(n) * 0.1
    return rows


def test_rows_round_trip_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    truth = _random_rows(TRUTH_DTYPE, 500, rng)
    ctrl = _random_rows(CONTROLLER_DTYPE, 500, rng)
    ctrl["mode"] = rng.integers(0, 3, size=500)
    ctrl["leader"] = 0
    ctrl["est_x"][:10] = np.nan  # no leader data yet
    modem = np.zeros(4, dtype=MODEM_EVENT_DTYPE)
    modem[0] = (1.0, ModemEventKind.TX, 0, 1, -1, 7, 1.0, np.nan, 0.37)
    modem[1] = (1.5, ModemEventKind.DELIVERY, 0, 0, 1, 3, 1.1, 0.4, 0.37)
    modem[2] = (2.0, ModemEventKind.DROP, DropReason.HALF_DUPLEX, 0, 1, 4, 1.9, np.nan, 0.37)
    modem[3] = (2.5, ModemEventKind.DROP, DropReason.LATE, 0, 1, 65535, 2.4, np.nan, 0.37)
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, VEHICLES, metadata={"seed": "3", "overrides": '["a=1"]', "mission_name": "m"},
                      attachments={"mission.yaml": b"name: m\n"}) as w:
        w.write_formation_command(FormationCommand(0.0, "f1", 4.0, math.pi / 2, label="start"))
        w.write_rows(BatchKind.TRUTH, "L", truth[250:])  # batches may come late: the loader sorts by time
        w.write_rows(BatchKind.TRUTH, "L", truth[:250])
        w.write_rows(BatchKind.CONTROLLER, "f1", ctrl)
        w.write_rows(BatchKind.MODEM, "f1", modem)
        w.write_mission_event(MissionEvent(12.5, "vehicle_lost", "f1", "silent for 10 s", 1.7e9))
        w.write_summary({"interrupted": False, "value": math.inf})
    run = load_run(path)
    assert not run.truncated and run.warnings == []
    assert np.array_equal(run.truth["L"], truth)
    got = run.controller["f1"]
    assert np.array_equal(got["mode"], ctrl["mode"])
    assert np.isnan(got["est_x"][:10]).all()
    for name in CONTROLLER_DTYPE.names:
        assert np.array_equal(got[name], ctrl[name], equal_nan=True), name
    for name in MODEM_EVENT_DTYPE.names:
        assert np.array_equal(run.modem["f1"][name], modem[name], equal_nan=True), name
    assert run.formation_commands == (FormationCommand(0.0, "f1", 4.0, math.pi / 2, label="start"),)
    assert run.mission_events == (MissionEvent(12.5, "vehicle_lost", "f1", "silent for 10 s", 1.7e9),)
    assert run.summary == {"interrupted": False, "value": None}
    assert run.vehicles == tuple(VEHICLES)
    assert run.info is not None and (run.info.seed, run.info.overrides) == (3, ("a=1",))
    assert run.info.mission_text == "name: m\n"
    assert run.leader_id == "L" and run.follower_ids == ["f1"]
    assert "f1" not in run.truth  # no truth written for f1


def test_a_code_without_a_label_is_written_as_its_number_and_read_back(tmp_path: Path) -> None:
    modem = np.zeros(2, dtype=MODEM_EVENT_DTYPE)
    modem[0] = (1.0, ModemEventKind.DROP, 42, 0, 1, 3, 0.9, np.nan, 0.37)  # no DropReason has code 42
    modem[1] = (2.0, ModemEventKind.DROP, DropReason.BURST_LOSS, 0, 1, 4, 1.9, np.nan, 0.37)
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, VEHICLES, metadata={}) as w:
        w.write_rows(BatchKind.MODEM, "f1", modem)
    assert list(load_run(path).modem["f1"]["reason"]) == [42, DropReason.BURST_LOSS]


def test_rows_of_a_vehicle_come_sorted_by_time(tmp_path: Path) -> None:
    rows = _random_rows(TRUTH_DTYPE, 30, np.random.default_rng(2))
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, VEHICLES, metadata={"seed": "1"}) as w:
        for i in (2, 0, 1):
            w.write_rows(BatchKind.TRUTH, "L", rows[10 * i:10 * i + 10])
    assert np.array_equal(load_run(path).truth["L"]["t"], rows["t"])


def test_not_an_mcap_file_is_a_clear_error(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("this is not a run log\n")
    with pytest.raises(AuvsimError, match=r"notes\.mcap: not an MCAP file"):
        load_run(text)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(AuvsimError, match=r"empty\.mcap: the file is empty"):
        load_run(empty)
    with pytest.raises(AuvsimError, match="no such file"):
        load_run(tmp_path / "missing.mcap")
    with pytest.raises(AuvsimError, match="is a directory"):
        load_run(tmp_path)


def test_every_kind_of_telemetry_round_trips_and_is_cut_by_until(tmp_path: Path) -> None:
    """Writer, loader and `Run.until` loop over the registry: each kind comes back as written."""
    rng = np.random.default_rng(4)
    written = {kind: _random_rows(kind.dtype, 40, rng) for kind in BatchKind}
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, VEHICLES, metadata={"seed": "1"}, physical=True) as w:
        for kind, rows in written.items():
            w.write_rows(kind, "f1", rows)
    run = load_run(path)
    assert run.warnings == []
    cut = run.until(1.95)
    for kind, rows in written.items():
        assert kind.topic("f1") == f"/f1/{kind.stem}"
        for name in kind.dtype.names:
            assert np.array_equal(run.rows(kind)["f1"][name], rows[name], equal_nan=True), (kind, name)
        assert len(cut.rows(kind)["f1"]) == 20, kind


def test_a_log_whose_recorder_refused_messages_says_rows_may_be_missing(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with RunLogWriter(path, VEHICLES, metadata={"seed": "3", "overrides": "[]", "mission_name": "m"},
                      attachments={"mission.yaml": b"name: m\n"}) as w:
        w.write_rows(BatchKind.TRUTH, "L", _random_rows(TRUTH_DTYPE, 10, np.random.default_rng(2)))
        w.write_summary({"interrupted": False, "rejected_messages": 2})
    run = load_run(path)
    assert not run.truncated
    assert [w for w in run.warnings if "refused 2 malformed or damaged message(s)" in w] == [
        f"{path}: the recorder refused 2 malformed or damaged message(s): the rows of any telemetry "
        "batch among them are missing"]


def test_a_log_whose_summary_counts_missing_batches_names_the_vehicle(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    recording_summary = {"interrupted": False, "rejected_messages": 0,
                         "missing_telemetry_batches": {"f1": 3, "L": 0, "x": "many"}}
    with RunLogWriter(path, VEHICLES, metadata={"seed": "3", "overrides": "[]", "mission_name": "m"},
                      attachments={"mission.yaml": b"name: m\n"}) as w:
        w.write_rows(BatchKind.TRUTH, "L", _random_rows(TRUTH_DTYPE, 10, np.random.default_rng(2)))
        w.write_summary(recording_summary)
    run = load_run(path)
    assert run.missing_telemetry == {"f1": 3}  # counts that are not positive integers mean nothing
    assert [w for w in run.warnings if "did not arrive" in w] == [
        f"{path}: 3 telemetry batch(es) of f1 did not arrive: its rows are incomplete"]
    assert missing_batches({"interrupted": False}) == {} and missing_batches(None) == {}
