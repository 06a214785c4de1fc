"""Damaged logs: a writer killed with SIGKILL, a file cut short, a file that is not MCAP."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader

from auvform.analysis.load import load_run
from auvform.errors import AuvsimError
from auvform.messages import TRUTH_DTYPE, BatchKind
from auvform.recording.run_log import RunLogWriter, VehicleInfo, read_run_info

ROWS = 4000
# Writes ROWS truth rows into two logs (about 7 chunks each), flushes only the first, waits to be killed.
_CHILD = textwrap.dedent(f"""
    import sys
    from pathlib import Path
    import numpy as np
    from auvform.messages import TRUTH_DTYPE, BatchKind
    from auvform.recording.run_log import RunLogWriter, VehicleInfo

    vehicles = [VehicleInfo("L", 0, "leader", "Unicycle")]
    writers = [RunLogWriter(Path(p), vehicles, metadata={{"seed": "5", "overrides": "[]"}},
                            attachments={{"mission.yaml": b"name: killed\\n"}}, chunk_size=262144,
                            flush_interval_s=None) for p in sys.argv[1:3]]
    for k in range({ROWS} // 100):
        rows = np.zeros(100, dtype=TRUTH_DTYPE)
        rows["t"] = (k * 100 + np.arange(100)) * 0.1
        rows["x"] = rows["t"] * 2.0
        for w in writers:
            w.write_rows(BatchKind.TRUTH, "L", rows)
    writers[0].flush()
    print("ready", flush=True)
    sys.stdin.read()
""")


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished log of ROWS truth rows in small chunks."""
    path = tmp_path_factory.mktemp("complete") / "full.mcap"
    t = np.arange(ROWS) * 0.1
    with RunLogWriter(path, [VehicleInfo("L", 0, "leader", "Unicycle")], metadata={"seed": "5"},
                      chunk_size=32768) as w:
        for start in range(0, ROWS, 100):
            rows = np.zeros(100, dtype=TRUTH_DTYPE)
            rows["t"] = t[start:start + 100]
            rows["x"] = rows["t"] * 2.0
            w.write_rows(BatchKind.TRUTH, "L", rows)
    return path


def _assert_prefix(rows: np.ndarray) -> None:
    """The recovered rows are the first ones written, none missing in between."""
    assert len(rows) > 0
    assert np.array_equal(rows["t"], np.arange(len(rows)) * 0.1)
    assert np.array_equal(rows["x"], rows["t"] * 2.0)


def test_a_killed_writer_leaves_a_readable_log(tmp_path: Path) -> None:
    flushed, unflushed = tmp_path / "flushed.mcap", tmp_path / "unflushed.mcap"
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(flushed), str(unflushed)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "ready"
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    assert child.returncode == -signal.SIGKILL
    with open(flushed, "rb") as f, pytest.raises(McapError):
        list(make_reader(f).iter_messages())  # no footer: the library's reader reads garbage as the footer

    run = load_run(flushed)
    assert run.truncated
    assert any("not finished" in w for w in run.warnings)
    assert len(run.truth["L"]) == ROWS  # flushed before the kill: nothing lost
    _assert_prefix(run.truth["L"])
    assert run.info is not None and run.info.seed == 5 and run.info.mission_text == "name: killed\n"

    partial = load_run(unflushed)
    assert partial.truncated
    _assert_prefix(partial.truth["L"])
    assert len(partial.truth["L"]) < ROWS  # the chunk in progress is lost, the complete ones are not
    assert read_run_info(unflushed).seed == 5


@pytest.mark.parametrize("fraction", [0.2, 0.5, 0.9, 0.999])
def test_a_file_cut_short_recovers_its_complete_chunks(tmp_path: Path, complete_log: Path,
                                                       fraction: float) -> None:
    data = complete_log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * fraction)])
    run = load_run(cut)
    assert run.truncated and run.warnings
    _assert_prefix(run.truth["L"])
    assert len(run.truth["L"]) <= ROWS
    full = load_run(complete_log)
    assert not full.truncated and len(full.truth["L"]) == ROWS


def test_a_file_cut_inside_its_magic_is_not_mcap_and_after_it_is_empty(tmp_path: Path,
                                                                         complete_log: Path) -> None:
    data = complete_log.read_bytes()
    (tmp_path / "a.mcap").write_bytes(data[:5])
    with pytest.raises(AuvsimError, match="not an MCAP file"):
        load_run(tmp_path / "a.mcap")
    (tmp_path / "b.mcap").write_bytes(data[:8])
    run = load_run(tmp_path / "b.mcap")
    assert run.truncated and dict(run.truth) == {} and run.info is None


def test_run_info_of_a_file_that_is_not_a_run_log(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    path.write_text("hello")
    with pytest.raises(AuvsimError, match=r"x\.mcap: not an MCAP file"):
        read_run_info(path)
    log = tmp_path / "nometa.mcap"
    RunLogWriter(log, [VehicleInfo("L", 0, "leader", "Unicycle")], metadata={"seed": "x"}).close()
    with pytest.raises(AuvsimError, match="seed 'x' is not an integer"):
        read_run_info(log)


def test_a_chunk_declaring_an_impossible_size_is_damaged_not_a_crash(tmp_path: Path,
                                                                     complete_log: Path) -> None:
    with open(complete_log, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    first = min(ci.chunk_start_offset for ci in summary.chunk_indexes)
    data = bytearray(complete_log.read_bytes())
    size_at = first + 9 + 16  # after the record head, the chunk's start and end times
    data[size_at:size_at + 8] = b"\xff" * 8
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    run = load_run(bad)
    assert any(f"chunk at byte {first} is damaged" in w for w in run.warnings), run.warnings
    assert 0 < len(run.truth["L"]) < ROWS


def test_a_recorded_configuration_that_is_not_json_is_named(tmp_path: Path) -> None:
    log = tmp_path / "badconfig.mcap"
    RunLogWriter(log, [VehicleInfo("L", 0, "leader", "Unicycle")],
                 metadata={"seed": "5", "resolved_config": '{"timing": \x00}'}).close()
    with pytest.raises(AuvsimError, match=r"badconfig\.mcap: the recorded configuration is not a JSON"):
        read_run_info(log)
    run = load_run(log)
    assert run.info is None
    assert any("the recorded configuration is not a JSON object" in w for w in run.warnings)
