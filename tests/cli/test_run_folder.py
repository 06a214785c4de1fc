"""The run folder: one run at a time, never over an earlier log without --force, a lost log fails."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from auvform.analysis.load import load_run
from auvform.errors import ConfigError
from auvform.recording.run_folder import claim_run_folder

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "timing.duration_s=5", "--quiet"]


def _run(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "auvform.cli", "run", *args], cwd=cwd, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_default_folders_of_runs_started_in_the_same_second_differ(tmp_path: Path) -> None:
    now = time.time()
    with claim_run_folder(None, "paper straight", root=tmp_path / "runs", now=now) as a, \
            claim_run_folder(None, "paper straight", root=tmp_path / "runs", now=now) as b:
        stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
        assert a.path == tmp_path / "runs" / f"paper-straight-{stamp}"
        assert b.path == tmp_path / "runs" / f"paper-straight-{stamp}-2"


def test_a_folder_in_use_is_refused_even_with_force(tmp_path: Path) -> None:
    with claim_run_folder(tmp_path / "demo", "m"), pytest.raises(ConfigError, match="in use by another run"):
        claim_run_folder(tmp_path / "demo", "m", force=True)
    with claim_run_folder(tmp_path / "demo", "m"):  # released: free again
        pass


def test_an_existing_log_is_kept_unless_forced(tmp_path: Path) -> None:
    (tmp_path / "demo").mkdir()
    log = tmp_path / "demo" / "run.mcap"
    log.write_bytes(b"an earlier run")
    with pytest.raises(ConfigError, match=r"run\.mcap exists .*--force"):
        claim_run_folder(tmp_path / "demo", "m")
    assert log.read_bytes() == b"an earlier run"
    with claim_run_folder(tmp_path / "demo", "m", force=True):
        assert not log.exists()


def test_concurrent_runs_without_out_each_get_a_complete_log(tmp_path: Path) -> None:
    """The issue's `auvsim run straight_1m.yaml & auvsim run blended.yaml &` (and the same mission
    twice, which shares even the mission part of the name), over Zenoh."""
    paper = ROOT / "mission" / "paper"
    missions = [paper / "straight_1m.yaml", paper / "blended.yaml", paper / "blended.yaml"]
    procs = [_run(str(m), *SHORT, cwd=tmp_path) for m in missions]
    results = [(p.wait(timeout=240), *p.communicate()) for p in procs]
    for rc, _, err in results:
        assert rc == 0, err
        assert "not finished" not in err
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(folders) == 3
    assert sum(f.startswith("paper-blended-") for f in folders) == 2
    assert sum(f.startswith("paper-straight-1m-") for f in folders) == 1
    for folder in folders:
        run = load_run(tmp_path / "runs" / folder / "run.mcap")
        assert not run.truncated and run.t_end == pytest.approx(4.9)


def test_out_on_a_folder_with_a_log_is_refused_and_the_log_kept(tmp_path: Path) -> None:
    paper = ROOT / "mission" / "paper"
    first = _run(str(paper / "straight_1m.yaml"), "--out", "runs/demo", "--transport", "inproc", *SHORT,
                 cwd=tmp_path)
    assert first.wait(timeout=120) == 0, first.communicate()[1]
    log = tmp_path / "runs" / "demo" / "run.mcap"
    before = log.read_bytes()
    second = _run(str(paper / "blended.yaml"), "--out", "runs/demo", "--transport", "inproc", *SHORT,
                  cwd=tmp_path)
    _, err = second.communicate(timeout=120)
    assert second.returncode == 2
    assert err.splitlines() == ["auvsim run: error: --out: runs/demo/run.mcap exists (the log of an earlier "
                                "run): give another --out, or --force to replace it"]
    assert log.read_bytes() == before
    forced = _run(str(paper / "blended.yaml"), "--out", "runs/demo", "--transport", "inproc", "--force",
                  *SHORT, cwd=tmp_path)
    assert forced.wait(timeout=120) == 0, forced.communicate()[1]
    assert load_run(log).info.mission_name == "paper-blended"


def test_a_run_whose_log_is_lost_exits_non_zero(tmp_path: Path, missions_dir: Path, processes_with) -> None:
    mission = tmp_path / f"lost-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "paper" / "straight_1m.yaml", mission)
    out = tmp_path / "lost"
    proc = _run(str(mission), "--out", str(out), "--set", "timing.duration_s=600", "--quiet", cwd=tmp_path)
    log = out / "run.mcap"
    deadline = time.monotonic() + 120
    recorder: list[int] = []
    while time.monotonic() < deadline and not (recorder and log.exists() and log.stat().st_size > 0):
        recorder = [p for p in processes_with(str(mission)) if b" recorder " in
                    Path(f"/proc/{p}/cmdline").read_bytes().replace(b"\0", b" ")]
        time.sleep(0.2)
    assert recorder, "the recorder did not start"
    time.sleep(1.0)
    os.kill(recorder[0], signal.SIGKILL)  # the log is never finished
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 1, err
    assert f"{log}: the log was not finished" in err
    assert processes_with(str(mission)) == []


def test_a_run_that_fails_before_writing_a_log_leaves_no_folder(tmp_path: Path) -> None:
    paper = ROOT / "mission" / "paper"
    # Nothing listens on port 1: the launcher's own session cannot open, after the folder was claimed.
    for out in ("runs/demo", None):
        flags = ["--out", out] if out else []
        proc = _run(str(paper / "straight_1m.yaml"), *flags, "--connect", "tcp/127.0.0.1:1", *SHORT,
                    cwd=tmp_path)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 1, err
        assert "cannot open a Zenoh client session on tcp/127.0.0.1:1" in err
        assert list((tmp_path / "runs").iterdir()) == []
    (tmp_path / "mine").mkdir()  # a folder the user made is theirs: kept
    proc = _run(str(paper / "straight_1m.yaml"), "--out", "mine", "--connect", "tcp/127.0.0.1:1", *SHORT,
                cwd=tmp_path)
    assert proc.wait(timeout=120) == 1
    assert (tmp_path / "mine").is_dir()
