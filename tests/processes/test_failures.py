"""A process of a Zenoh run that fails ends the run within seconds, with its own error as the run's
error and exit code, and no process of the run left; an agent killed by a signal is a vehicle lost,
seen at once (the launcher tells the mission service), and the run goes on.

The failing vehicle is a real third-party FMU (PythonFMU, tests/data/byo/Failing.py) whose doStep
returns an error at simulated time `fail_at`, or whose initialisation fails (`fail_at` < 0).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from auvform.analysis.load import load_run

MISSION = """
name: failing-fmu
seed: 1
timing: {{duration_s: {duration}, control_dt_s: 0.1}}
vehicles:
  - id: leader
    role: leader
    model: Remus100
    initial: {{x: 0, y: 0, z: 5, psi: 0, u: 1.0}}
  - id: faulty
    role: follower
    model: {{fmu: models/Failing.fmu}}
    parameters: {{fail_at: {fail_at}}}
    leader: leader
    initial: {{x: -2, y: 5, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: pi/2}}
  - id: f2
    role: follower
    model: Remus100
    leader: leader
    initial: {{x: -2, y: -5, z: 5, psi: 0, u: 1.0}}
    formation: {{l_d: 4, alpha_d: -pi/2}}
leader_trajectory: {{type: line, start: [0, 0], heading: 0, speed: 1.0, depth: 5}}
channel: perfect
"""


@pytest.fixture
def failing_mission(byo_fmu, mission_file) -> Callable[..., Path]:
    """`failing_mission(fail_at=…, duration=60)`: the mission, in this test's own folder."""
    def write(*, fail_at: float, duration: float = 60.0) -> Path:
        return mission_file(MISSION.format(fail_at=fail_at, duration=duration),
                            models=byo_fmu("Failing").parent)

    return write


def _last_line(stderr: str) -> str:
    return stderr.strip().splitlines()[-1]


@pytest.mark.parametrize("fail_at", [5.0, -1.0], ids=["mid-run", "before-joining"])
def test_an_agent_that_fails_ends_the_run_with_its_own_error(fail_at: float, failing_mission, tmp_path: Path,
                                                             auvsim, processes_with) -> None:
    mission = failing_mission(fail_at=fail_at)
    inproc = auvsim("run", str(mission), "--out", str(tmp_path / "inproc"), "--quiet",
                    "--transport", "inproc")
    started = time.monotonic()
    res = auvsim("run", str(mission), "--out", str(tmp_path / "zenoh"), "--quiet", timeout=120)
    elapsed = time.monotonic() - started
    # The FMU's error (FmuError, exit 3), as the in-process run gives it, and named by its agent.
    assert inproc.returncode == 3, inproc.stderr
    error = _last_line(inproc.stderr).removeprefix("auvsim run: error: ")
    assert "Failing" in error or "faulty" in error, error
    assert res.returncode == 3, res.stderr
    assert _last_line(res.stderr) == f"auvsim run: error: agent faulty: {error}"
    assert "not everyone joined" not in res.stderr
    # Process start-up takes a few seconds on a loaded machine; the join timeout (120 s) is far off.
    assert elapsed < 60.0
    assert processes_with(str(mission)) == []


def test_an_agent_killed_by_a_signal_is_lost_at_once_and_the_run_goes_on(
        failing_mission, tmp_path: Path, processes_with) -> None:
    # A liveliness timeout far longer than the run: only the launcher's notice can make the loss fast.
    # Long enough that the kill comes while the run still goes: with frames batched per window, a
    # 3000 s mission could be over before its log showed every vehicle's truth.
    duration = 10000.0
    mission = failing_mission(fail_at=1.0e9, duration=duration)
    out = tmp_path / "run"
    argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet",
            "--set", "timing.liveliness_timeout_s=1000", "--set", "timing.rejoin_grace_s=1000"]
    with (tmp_path / "stderr.txt").open("w") as err:
        run = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=err, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        victim = None
        while victim is None and time.monotonic() < deadline:
            for pid in processes_with(str(mission)):
                argv_of = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
                if b"agent" in argv_of and b"faulty" in argv_of:
                    victim = pid
            time.sleep(0.2)
        assert victim is not None
        # Wait until the log holds truth of every vehicle: the run is under way.
        while time.monotonic() < deadline:
            if (out / "run.mcap").exists():
                try:
                    if len(load_run(out / "run.mcap").truth) == 3:
                        break
                except Exception:  # a log being written may not be readable yet
                    pass
            time.sleep(0.5)
        os.kill(victim, signal.SIGKILL)
        code = run.wait(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    stderr = (tmp_path / "stderr.txt").read_text()
    assert code == 0, stderr
    assert "agent faulty killed by SIGKILL" in stderr
    rec = load_run(out / "run.mcap")
    lost = [e for e in rec.mission_events if e.kind == "vehicle_lost"]
    assert [(e.vehicle, e.detail) for e in lost] == [("faulty", "process exited: killed by SIGKILL")]
    for vid in ("leader", "f2"):
        assert rec.truth[vid]["t"][-1] == pytest.approx(duration - 0.1, abs=0.01)
    assert processes_with(str(mission)) == []


def test_stopping_a_run_whose_processes_are_still_starting_prints_no_traceback(tmp_path: Path) -> None:
    """Ctrl-C soon after the launch: the agents and the mission service may still be importing, before
    their own handlers are in place. Stopping them then must end them without a traceback."""
    from auvform.processes.common import MISSION, RECORDER, RunProcess
    from auvform.processes.launcher import ProcessGroup, _stop_in_order

    group = ProcessGroup()
    errs = {}
    starting = "import sys, time; print('up', flush=True); time.sleep(60)"  # no handlers of its own yet
    for name in (RunProcess.agent("a"), MISSION, RECORDER):
        errs[name] = open(tmp_path / f"{name.kind}.err", "w+")  # noqa: SIM115 (closed below)
        group.start(name, [sys.executable, "-c", starting], stderr=errs[name])
    time.sleep(1.0)
    started = time.monotonic()
    _stop_in_order(group)
    assert time.monotonic() - started < 5.0  # each ended at once, none waited out
    for name, err in errs.items():
        assert group.procs[name].poll() is not None
        err.seek(0)
        assert "Traceback" not in err.read(), name
        err.close()


@pytest.mark.parametrize("transport", ["zenoh", "inproc"])
def test_a_log_that_cannot_be_written_ends_the_run_at_once_with_one_line(
        missions_dir: Path, tmp_path: Path, mission_file, processes_with, transport: str) -> None:
    """A full disk, here a file size limit the run's processes inherit: the recorder says so in one
    line and exits, and the run stops instead of stepping on against a recorder that no longer reads."""
    import resource

    from auvform.vehicle import fmu_path

    fmu_path("Unicycle")  # built here, not under the limit
    mission = mission_file((missions_dir / "paper" / "straight_1m.yaml").read_text())
    out = tmp_path / "run"

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))

    started = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out),
                          "--quiet", "--set", "timing.duration_s=600", "--transport", transport],
                         capture_output=True, text=True, timeout=120, preexec_fn=limited)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    who = "recorder: " if transport == "zenoh" else ""
    assert res.stderr.splitlines()[-1] == (f"auvsim run: error: {who}{out / 'run.mcap'}: cannot write the "
                                           "log: File too large")
    assert time.monotonic() - started < 60  # stopped, not flown to the end of 600 s
    assert processes_with(str(mission)) == []
