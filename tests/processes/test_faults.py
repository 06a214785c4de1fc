"""Faults in a running `auvsim run`: kill -9 of the leader, of the recorder and of `auvsim run` itself
(after its router's, too), a router restart, Ctrl-C.

Each test runs the real command on its own copy of a mission file, so the orphan scan (every process
whose command line names that file) sees only this test's processes. Ports are free ones; the
routers listen on loopback only. A fault is injected once the run is under way, which the test sees
for itself: a Zenoh client of the run's router watches the vehicles' telemetry (sleeping for a fixed
time instead would inject it during start-up on a loaded machine).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import psutil
import pytest
import zenoh

from auvform.analysis.load import load_run
from auvform.processes.router_process import LOOPBACK_ANY_PORT, spawn_router
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import open_session

ACOUSTIC = "formation_change_acoustic.yaml"
IDS = ["leader", "f1", "f2", "f3"]
# No inflection points: the runs here are shorter than the shipped mission and about faults only.
NO_CHANGES = ["--set", "inflection_points=[]"]
# Simulated seconds of a run that a test stops: far more than it steps before the fault is injected,
# even on an idle machine (lockstep runs many times faster than real time), so it is still under way.
LONG_RUN_S = 7200.0


def _copy_mission(missions_dir: Path, tmp_path: Path, name: str = ACOUSTIC) -> Path:
    dst = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / name, dst)
    return dst


def _cmdline(pid: int) -> list[str]:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace").split("\0")
    except OSError:
        return []


# Liveness bounds of the test harness (wall clock), not speed targets: generous, so that the tests
# pass on a machine loaded far beyond its cores (start-up alone can take minutes there).
WAIT_S = 600.0
RUN_S = 900.0


def _wait_for(what: str, predicate: Callable[[], object], timeout: float = WAIT_S) -> object:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _service_pid(processes_with, mission: Path, *tokens: str) -> int | None:
    """The PID of the run's service process whose argv contains `tokens` in a row (e.g. "--id", "f2")."""
    n = len(tokens)
    for pid in processes_with(str(mission)):
        argv = _cmdline(pid)
        if "auvform.cli" in argv and any(argv[i:i + n] == list(tokens) for i in range(len(argv))):
            return pid
    return None


class Run:
    """An `auvsim run` in the background, its output in files (a pipe could fill and block it)."""

    def __init__(self, mission: Path, out: Path, *args: str) -> None:
        self.mission = mission
        self.out = out
        out.mkdir(parents=True)
        self._stdout = (out / "stdout.txt").open("w")
        self._stderr = (out / "stderr.txt").open("w")
        argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet", *args]
        self.proc = subprocess.Popen(argv, stdout=self._stdout, stderr=self._stderr, stdin=subprocess.DEVNULL)

    def wait(self, timeout: float = RUN_S) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            self._stdout.close()
            self._stderr.close()

    @property
    def stderr(self) -> str:
        return (self.out / "stderr.txt").read_text()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


class Watch:
    """A Zenoh client of a run's router that counts each vehicle's telemetry messages."""

    def __init__(self, endpoint: str, run_id: str) -> None:
        self.counts: Counter[str] = Counter()
        self._lock = threading.Lock()
        self.session = open_session("client", connect=[endpoint])
        key = RunKeys("auvsim", run_id).telemetry_all()
        self._sub = self.session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.counts[RunKeys.last_segment(str(sample.key_expr))] += 1

    def snapshot(self) -> Counter[str]:
        with self._lock:
            return Counter(self.counts)

    def wait_for_more(self, than: Counter[str], n: int = 3) -> None:
        """Until every vehicle has sent `n` more telemetry messages than `than` (one flush is ~3)."""
        _wait_for(f"{n} more telemetry messages from every vehicle",
                  lambda: all(self.snapshot()[v] >= than[v] + n for v in IDS))

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()


@pytest.fixture
def runs() -> Iterator[Callable[..., Run]]:
    """Started runs, killed at the end if a test failed half-way (the children end with their router)."""
    started: list[Run] = []
    yield lambda *a: started.append(Run(*a)) or started[-1]
    for run in started:
        run.kill()


@pytest.fixture
def watch(processes_with) -> Iterator[Callable[[Run], Watch]]:
    """Watches of runs under way: found through the mission service's command line, closed at the end."""
    opened: list[Watch] = []

    def open_watch(run: Run) -> Watch:
        pid = _wait_for("the mission service", lambda: _service_pid(processes_with, run.mission, "mission"))
        argv = _cmdline(pid)
        opened.append(Watch(argv[argv.index("--connect") + 1], argv[argv.index("--run-id") + 1]))
        return opened[-1]

    yield open_watch
    for w in opened:
        w.close()


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_kill_9_of_the_leader_followers_switch_to_the_fallback_leader(
        mode: str, missions_dir: Path, tmp_path: Path, runs, watch, processes_with) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    # Lockstep runs many times faster than real time: long enough to be under way when the leader is
    # killed even where the test itself gets little CPU (a loaded machine).
    end = 200.0 if mode == "realtime" else 1500.0
    timing = ["--realtime", "--rtf", "20"] if mode == "realtime" else []
    run = runs(mission, tmp_path / "run", *timing, "--set", f"timing.duration_s={end:g}", *NO_CHANGES,
               "--set", "timing.liveliness_timeout_s=1")
    watch(run).wait_for_more(Counter(), n=6)  # some formation flight first
    os.kill(_service_pid(processes_with, mission, "--id", "leader"), signal.SIGKILL)
    assert run.wait() == 0, run.stderr
    rec = load_run(run.out / "run.mcap")
    lost = [e for e in rec.mission_events if e.kind == "vehicle_lost"]
    assert [e.vehicle for e in lost] == ["leader"], run.stderr
    # The mission names f1 as f3's fallback leader; f1 and f2 have none and keep their (lost) leader.
    fallback = [e for e in rec.mission_events if e.kind == "fallback_leader"]
    assert [(e.vehicle, e.detail) for e in fallback] == [("f3", "now follows f1")]
    commands = [c for c in rec.formation_commands if c.follower == "f3" and c.t > 0]
    assert [c.leader for c in commands] == ["f1"]
    # f3's controller rows name its leader's modem address: the leader's first, f1's at the end.
    leaders = rec.controller["f3"]["leader"]
    assert leaders[0] == rec.address("leader")
    assert leaders[-1] == rec.address("f1")
    # Lockstep applies the command at the next window; realtime when it arrives (a loaded agent may
    # lag its schedule by a few ticks, which at rtf 20 are a few simulated seconds).
    switched = rec.controller["f3"]["t"][np.argmax(leaders == rec.address("f1"))]
    assert switched == pytest.approx(commands[0].t, abs=5.0)
    assert rec.truth["leader"]["t"][-1] < switched <= lost[0].t + 5.0
    for vid in ("f1", "f2", "f3"):
        assert rec.truth[vid]["t"][-1] == pytest.approx(end - 0.1, abs=0.5)
    assert processes_with(str(mission)) == []


def test_kill_9_of_the_recorder_leaves_a_recoverable_log_and_no_orphans(
        missions_dir: Path, tmp_path: Path, runs, processes_with) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    run = runs(mission, tmp_path / "run", "--set", "timing.duration_s=450", *NO_CHANGES)
    log = run.out / "run.mcap"

    def every_vehicle_on_disk() -> bool:
        # The recorder flushes a chunk every few seconds; kill it once one holds everybody's truth.
        return log.exists() and set(load_run(log).truth) == set(IDS)

    _wait_for("a chunk with every vehicle's truth", every_vehicle_on_disk)
    os.kill(_service_pid(processes_with, mission, "recorder"), signal.SIGKILL)
    run.wait()
    # The agents and the mission service went on to the end and left; so did the router.
    assert processes_with(str(mission)) == []
    rec = load_run(log)
    assert rec.truncated
    assert any("not finished" in w for w in rec.warnings)
    # Complete chunks survive: some of every vehicle's ground truth, but not the whole mission.
    assert set(rec.truth) == set(IDS)
    assert 0 < rec.t_end < 449.0
    assert "warning" in run.stderr and "not finished" in run.stderr


@pytest.fixture
def routers(tmp_path: Path) -> Iterator[Callable[..., tuple[subprocess.Popen, str]]]:
    """Routers started by a test (on a port the system picks, or on a given endpoint), stopped at its
    end; each call returns the process and its endpoint."""
    started: list[subprocess.Popen] = []

    def start(endpoint: str = LOOPBACK_ANY_PORT) -> tuple[subprocess.Popen, str]:
        with (tmp_path / "router.log").open("a") as log:
            proc, where = spawn_router([endpoint], stderr=log)
        started.append(proc)
        return proc, where

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


def _restart(router: subprocess.Popen, endpoint: str, routers) -> None:
    """Kill the router, leave everyone a moment to notice, start a new one on the same endpoint."""
    router.kill()
    router.wait()
    time.sleep(1.0)  # everyone notices the loss and starts retrying
    routers(endpoint)


def test_router_restart_mid_run_in_realtime_agents_reconnect_and_the_run_completes(
        missions_dir: Path, tmp_path: Path, runs, watch, routers, processes_with) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    router, endpoint = routers()
    run = runs(mission, tmp_path / "run", "--connect", endpoint, "--realtime", "--rtf", "10",
               "--set", "timing.duration_s=200", "--set", "timing.liveliness_timeout_s=5", *NO_CHANGES)
    w = watch(run)
    w.wait_for_more(Counter())  # everyone is connected and flying
    _restart(router, endpoint, routers)
    w.wait_for_more(w.snapshot())  # telemetry flows again from every vehicle: they reconnected
    assert run.wait() == 0, run.stderr
    rec = load_run(run.out / "run.mcap")
    assert not rec.truncated
    # Nobody was declared lost: the tokens came back within the liveliness timeout.
    assert [e.kind for e in rec.mission_events if e.kind == "vehicle_lost"] == []
    end = [e for e in rec.mission_events if e.kind == "mission_end"]
    assert len(end) == 1 and not end[0].interrupted
    for vid in IDS:
        assert rec.truth[vid]["t"][-1] == pytest.approx(199.9, abs=0.5)
    assert processes_with(str(mission)) == []


def test_sigint_to_auvsim_run_stops_everything_and_finishes_the_log(
        missions_dir: Path, tmp_path: Path, runs, watch, processes_with) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    run = runs(mission, tmp_path / "run", "--set", f"timing.duration_s={LONG_RUN_S:g}", *NO_CHANGES)
    watch(run).wait_for_more(Counter())
    run.proc.send_signal(signal.SIGINT)
    assert run.wait(timeout=120) == 130
    assert "interrupted" in run.stderr
    assert processes_with(str(mission)) == []
    rec = load_run(run.out / "run.mcap")
    assert not rec.truncated and rec.warnings == []
    assert rec.summary is not None and rec.summary["interrupted"] is True
    assert 0 < rec.t_end < LONG_RUN_S - 1.0


@pytest.mark.parametrize("name", [ACOUSTIC, "formation_change.yaml"])
def test_router_restart_mid_run_in_lockstep_leaves_the_log_of_an_undisturbed_run(
        name: str, missions_dir: Path, tmp_path: Path, runs, watch, routers, processes_with,
        payloads) -> None:
    # The acoustic channel (TDMA, a frame a second per vehicle) and the perfect one (every vehicle
    # every tick: the most frames lost while the router is down); a formation change after the restart.
    mission = _copy_mission(missions_dir, tmp_path, name)
    args = ["--set", "timing.duration_s=300", "--set", "inflection_points.0.at.t=150",
            "--set", "inflection_points.1.at.t=250"]
    router, endpoint = routers()
    run = runs(mission, tmp_path / "run", "--connect", endpoint, *args)
    watch(run).wait_for_more(Counter())  # everyone is connected and flying
    _restart(router, endpoint, routers)
    assert run.wait() == 0, run.stderr
    reference = runs(mission, tmp_path / "undisturbed", "--transport", "inproc", *args)
    assert reference.wait() == 0, reference.stderr
    rec = load_run(run.out / "run.mcap")
    assert not rec.truncated and rec.warnings == []
    assert [e for e in rec.mission_events if e.kind == "vehicle_lost"] == []
    assert [e.detail.split(";")[0] for e in rec.mission_events if e.kind == "mission_end"] == ["completed"]
    assert payloads(run.out / "run.mcap") == payloads(reference.out / "run.mcap")
    assert "for frames of" not in run.stderr
    assert processes_with(str(mission)) == []


# How long every process of a run may take to end once its launcher is gone. A liveness bound, not a
# speed target: most end within a second or two; the recorder finishes the log at background priority.
ORPHANS_GONE_S = 120.0


@pytest.fixture
def leftovers() -> Iterator[list[psutil.Process]]:
    """Processes a test expects to end by themselves; SIGKILLed at its end if still there, so that a
    failed test leaves nothing behind (psutil checks that a PID is still the same process)."""
    procs: list[psutil.Process] = []
    yield procs
    for proc in procs:
        with contextlib.suppress(psutil.Error):
            proc.kill()


def _role(proc: psutil.Process) -> str:
    """A run's service process as `router`, `recorder`, `mission` or `agent:ID`."""
    argv = proc.cmdline()
    verb = argv[argv.index("auvform.cli") + 1]
    return f"{verb}:{argv[argv.index('--id') + 1]}" if "--id" in argv else verb


def _running(procs: list[psutil.Process]) -> list[psutil.Process]:
    """Those of `procs` still running (a zombie has ended: only its exit status is left)."""
    out = []
    for proc in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            if proc.is_running() and proc.status() != psutil.STATUS_ZOMBIE:
                out.append(proc)
    return out


def _still_running_after(procs: list[psutil.Process], timeout: float) -> list[psutil.Process]:
    """Polls until every one of `procs` has ended or `timeout` has passed; those still running."""
    deadline = time.monotonic() + timeout
    while (left := _running(procs)) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def _run_under_way(mission: Path, out: Path, runs, watch, leftovers) -> tuple[Run, dict[str, psutil.Process]]:
    """A lockstep run whose vehicles fly, and its launcher's children by role (to be ended at teardown)."""
    run = runs(mission, out, "--set", f"timing.duration_s={LONG_RUN_S:g}", *NO_CHANGES)
    watch(run).wait_for_more(Counter())  # every process is up and the vehicles fly
    children = psutil.Process(run.proc.pid).children()
    leftovers.extend(children)
    by_role = {_role(c): c for c in children}
    assert sorted(by_role) == sorted(["router", "recorder", "mission", *(f"agent:{v}" for v in IDS)])
    return run, by_role


@pytest.mark.parametrize("router_first", [False, True], ids=["launcher", "router-then-launcher"])
def test_kill_9_of_auvsim_run_leaves_no_process_of_the_run(
        router_first: bool, missions_dir: Path, tmp_path: Path, runs, watch, leftovers) -> None:
    # Mid-run, followers wait inside AgentLink.frames for frames of a leader that the launcher's
    # death stops too; with the router dead they also wait for frames nobody can deliver.
    mission = _copy_mission(missions_dir, tmp_path)
    run, by_role = _run_under_way(mission, tmp_path / "run", runs, watch, leftovers)
    if router_first:
        # Stopped, the launcher cannot stop the run itself when its router dies (that is the next
        # test): the children are left to the SIGTERM of its death.
        run.proc.send_signal(signal.SIGSTOP)
        by_role["router"].kill()
        time.sleep(1.0)  # everyone notices the loss and starts retrying (as in _restart)
    run.proc.kill()
    run.wait()
    left = _still_running_after(list(by_role.values()), ORPHANS_GONE_S)
    assert [role for role, c in by_role.items() if c in left] == [], run.stderr
    # They stopped on the SIGTERM of PR_SET_PDEATHSIG (an agent never gives up on the frames of a
    # sender the mission service has not declared lost: it says so every FRAME_NOTE_S while it
    # waits), and the log is finished.
    assert "for frames of" not in run.stderr
    assert not load_run(run.out / "run.mcap").truncated


def test_death_of_its_router_stops_auvsim_run_and_leaves_no_process(
        missions_dir: Path, tmp_path: Path, runs, watch, leftovers) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    run, by_role = _run_under_way(mission, tmp_path / "run", runs, watch, leftovers)
    by_role["router"].kill()
    # Without the launcher's own check its clients wait for the router for good.
    assert run.wait(timeout=ORPHANS_GONE_S) == 1, run.stderr
    assert "the run's Zenoh router exited (code -9): run stopped" in run.stderr
    left = _running(list(by_role.values()))
    assert [role for role, c in by_role.items() if c in left] == []
    assert "for frames of" not in run.stderr


def test_sigterm_to_a_realtime_agent_waiting_for_the_start_ends_it(
        missions_dir: Path, tmp_path: Path, routers, leftovers) -> None:
    # No mission service: the agent waits for the start time, which never comes.
    mission = _copy_mission(missions_dir, tmp_path)
    _, endpoint = routers()
    run_id = f"start-wait-{tmp_path.name}"
    alive = threading.Event()
    session = open_session("client", connect=[endpoint])
    key = RunKeys("auvsim", run_id).alive("agent", "f1")
    sub = session.liveliness().declare_subscriber(
        key, lambda s: alive.set() if s.kind == zenoh.SampleKind.PUT else None, history=True)
    with (tmp_path / "agent.log").open("w") as log:
        agent = subprocess.Popen([sys.executable, "-m", "auvform.cli", "agent", "--mission", str(mission),
                                  "--run-id", run_id, "--connect", endpoint, "--id", "f1", "--realtime",
                                  "--rtf", "10"], stdin=subprocess.DEVNULL, stderr=log)
    leftovers.append(psutil.Process(agent.pid))
    try:
        # The token is declared once its link is up: from then on it waits for the start.
        _wait_for("the agent's liveliness token", alive.is_set)
        agent.terminate()
        try:
            code = agent.wait(timeout=ORPHANS_GONE_S)
        except subprocess.TimeoutExpired:
            code = None
    finally:
        sub.undeclare()
        session.close()
    stderr = (tmp_path / "agent.log").read_text()
    # Waiting out GRANT_TIMEOUT_S instead ends in an error: "no start time from the mission service".
    assert code == 0, stderr
    assert "no start time" not in stderr


# --- Slow is not dead (lockstep): a stopped or starved agent is waited for, not dropped -------------

# f3 follows f1, which a stop makes unreachable: f3 waits for f1's frames, the barrier for f1's reports.
CHAIN = ["--set", "vehicles.3.leader=f1", *NO_CHANGES]
# Longer than Zenoh's session lease (10 s): the router closes the stopped agent's session and its
# liveliness token goes, as if it had died.
STOPPED_S = 20.0


def test_sigstop_of_a_followed_follower_beyond_its_lease_leaves_the_log_of_an_undisturbed_run(
        missions_dir: Path, tmp_path: Path, runs, watch, processes_with, payloads) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    args = [*CHAIN, "--set", "timing.duration_s=900"]
    run = runs(mission, tmp_path / "run", *args)
    watch(run).wait_for_more(Counter())  # everyone is connected and flying
    f1 = _service_pid(processes_with, mission, "--id", "f1")
    os.kill(f1, signal.SIGSTOP)
    try:
        time.sleep(STOPPED_S)
    finally:
        os.kill(f1, signal.SIGCONT)
    assert run.wait(timeout=RUN_S) == 0, run.stderr
    # Its session was lost (not merely slow), and the run waited for it to come back.
    assert "vehicle f1 unreachable" in run.stderr and "vehicle f1 is back" in run.stderr, run.stderr
    reference = runs(mission, tmp_path / "undisturbed", "--transport", "inproc", *args)
    assert reference.wait() == 0, reference.stderr
    rec = load_run(run.out / "run.mcap")
    assert not rec.truncated and rec.warnings == []
    assert [e for e in rec.mission_events if e.kind == "vehicle_lost"] == []
    assert payloads(run.out / "run.mcap") == payloads(reference.out / "run.mcap")
    assert processes_with(str(mission)) == []


def test_a_follower_starved_for_3_s_is_waited_for_whatever_the_liveliness_timeout(
        missions_dir: Path, tmp_path: Path, runs, watch, processes_with, payloads) -> None:
    # Stopped for less than its session's lease, f1 keeps its token: it is only slow. Before slow
    # was told from dead, three seconds without a report dropped every follower (f3 waits for f1,
    # f2 for the barrier: "no report within 1 s").
    mission = _copy_mission(missions_dir, tmp_path)
    args = [*CHAIN, "--set", "timing.duration_s=3000", "--set", "timing.liveliness_timeout_s=1"]
    run = runs(mission, tmp_path / "run", *args)
    watch(run).wait_for_more(Counter())
    f1 = _service_pid(processes_with, mission, "--id", "f1")
    os.kill(f1, signal.SIGSTOP)
    try:
        time.sleep(3.0)
    finally:
        os.kill(f1, signal.SIGCONT)
    assert run.wait() == 0, run.stderr
    reference = runs(mission, tmp_path / "undisturbed", "--transport", "inproc", *args)
    assert reference.wait() == 0, reference.stderr
    rec = load_run(run.out / "run.mcap")
    assert [e for e in rec.mission_events if e.kind == "vehicle_lost"] == [], run.stderr
    assert payloads(run.out / "run.mcap") == payloads(reference.out / "run.mcap")
    assert processes_with(str(mission)) == []


def test_an_agent_unreachable_beyond_the_rejoin_grace_is_dropped_and_the_run_goes_on(
        missions_dir: Path, tmp_path: Path, runs, watch, processes_with) -> None:
    mission = _copy_mission(missions_dir, tmp_path)
    run = runs(mission, tmp_path / "run", *CHAIN, "--set", "timing.duration_s=900",
               "--set", "timing.rejoin_grace_s=5")
    watch(run).wait_for_more(Counter())
    f1 = _service_pid(processes_with, mission, "--id", "f1")
    os.kill(f1, signal.SIGSTOP)
    try:
        # The lease (10 s) and then the grace (5 s) expire; the others go on without f1 meanwhile.
        _wait_for("f1 dropped", lambda: "vehicle f1 lost" in run.stderr, timeout=WAIT_S)
    finally:
        os.kill(f1, signal.SIGCONT)
    assert run.wait(timeout=RUN_S) == 0, run.stderr
    rec = load_run(run.out / "run.mcap")
    lost = [(e.vehicle, e.detail) for e in rec.mission_events if e.kind == "vehicle_lost"]
    assert lost == [("f1", "unreachable for 5 s")]
    for vid in ("leader", "f2", "f3"):
        assert rec.truth[vid]["t"][-1] == pytest.approx(899.9, abs=0.01)
    # Back after being dropped, f1 learns it from the next grant and ends by itself, not as a failure.
    assert "dropped from the run by the mission service" in run.stderr
    assert processes_with(str(mission)) == []


@pytest.fixture
def cpu_hogs() -> Iterator[int]:
    """Four busy-looping processes per core, for the length of a test."""
    n = 4 * (os.cpu_count() or 1)
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], stdin=subprocess.DEVNULL)
            for _ in range(n)]
    yield n
    for hog in hogs:
        hog.kill()
        hog.wait()


def test_a_lockstep_run_beside_cpu_hogs_gives_the_log_of_an_unloaded_run(
        missions_dir: Path, tmp_path: Path, runs, processes_with, payloads, cpu_hogs) -> None:
    # The tightest liveliness timeout: a window that takes longer than 1 s of wall time used to drop
    # the vehicle that was late.
    mission = _copy_mission(missions_dir, tmp_path, "formation_change.yaml")
    args = ["--set", "timing.duration_s=60", "--set", "timing.liveliness_timeout_s=1",
            "--set", "timing.max_window_s=5", "--set", "inflection_points.0.at.t=20",
            "--set", "inflection_points.1.at.t=40"]
    run = runs(mission, tmp_path / "run", *args)
    assert run.wait(timeout=RUN_S) == 0, run.stderr
    reference = runs(mission, tmp_path / "reference", "--transport", "inproc", *args)
    assert reference.wait(timeout=RUN_S) == 0, reference.stderr
    rec = load_run(run.out / "run.mcap")
    assert [e for e in rec.mission_events if e.kind == "vehicle_lost"] == []
    assert payloads(run.out / "run.mcap") == payloads(reference.out / "run.mcap")
    assert processes_with(str(mission)) == []
