"""Run many missions in parallel, each as its own `auvsim run` subprocess, resumably.

Every run gets a directory `RUNS/<run id>/` holding a copy of its mission (`mission.yaml`), the
output of `auvsim run` (`run.log`), its log (`run.mcap`) and, once the run has finished and been
analysed, `metrics.json`: the completion marker, written atomically (temporary file + os.replace).
A run whose `metrics.json` is present and was made from the same mission text, overrides, seed and
settling band is skipped; any other run is (re)started.

Two backends make the runs (`execution`): `local`, a pool of threads on this machine, each
supervising one subprocess, and `ray` (`ray_backend`), a Ray task per run on a cluster. Both go
through `perform_run`, so a run's directory and record are the same whichever made it.

Each subprocess starts its own session (process group), so a Ctrl-C at the terminal reaches only
this process, which then stops the runs itself: SIGTERM to each group, SIGKILL after a grace period
(the zenoh launcher needs a few seconds to stop its agents). Runs that finished before the signal
keep their results.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import subprocess
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import psutil

from auvform.cluster import available_cores
from auvform.progress import ProgressBar
from auvform.recording.run_folder import LOG_NAME
from auvform.records import write_json_atomic
from auvform.subprocesses import CHILD_PREEXEC, auvsim_argv

METRICS_FILE = "metrics.json"
# Grace period between SIGTERM and SIGKILL of a run's process group.
STOP_GRACE_S = 35.0


@dataclass(frozen=True)
class RunSpec:
    """One run to make: a mission file with overrides and a seed, and the coordinates it stands for."""

    run_id: str
    run_dir: Path
    mission: Path
    overrides: tuple[str, ...]
    seed: int
    coords: tuple[tuple[str, Any], ...] = ()


def config_key(mission_text: str, overrides: Sequence[str], seed: int, band_m: float | None) -> str:
    """A digest of everything that determines a run's metrics (the transport does not)."""
    blob = json.dumps({"mission": mission_text, "overrides": list(overrides), "seed": seed, "band_m": band_m},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def read_record(run_dir: Path, key: str | None = None) -> dict[str, Any] | None:
    """The finished run's record (metrics.json), or None if absent, unreadable or for another config."""
    try:
        record = json.loads((run_dir / METRICS_FILE).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or (key is not None and record.get("config_key") != key):
        return None
    return record


def _machine_times() -> tuple[float, float]:
    """(busy, total) CPU seconds of the whole machine since boot, all CPUs."""
    t = psutil.cpu_times()
    idle = t.idle + getattr(t, "iowait", 0.0)
    total = sum(t)
    return total - idle, total


@dataclass(frozen=True)
class CpuUsage:
    """CPU used by this process and its (waited-for) children over a wall-clock interval."""

    wall_s: float
    cpu_s: float
    cores: int
    machine_busy: float | None
    """Fraction of all the machine's CPU time that was busy (any process)."""

    @property
    def utilisation(self) -> float:
        """cpu_s / (wall_s * cores): 1.0 means every core busy with our work the whole time."""
        return self.cpu_s / (self.wall_s * self.cores) if self.wall_s > 0 else 0.0

    def describe(self) -> str:
        """One phrase for a summary line."""
        text = (f"CPU {self.cpu_s / self.wall_s if self.wall_s > 0 else 0.0:.2f} of {self.cores} cores "
                f"({self.utilisation:.0%})")
        if self.machine_busy is not None:
            text += f", machine {self.machine_busy:.0%} busy"
        return text


class CpuMeter:
    """Measures CpuUsage between its creation and `stop()` (psutil).

    Runs made elsewhere (Ray workers' children) are not this process's children: their CPU time is
    passed to `stop` as `extra_cpu_s`.
    """

    def __init__(self) -> None:
        self._t0 = time.monotonic()
        self._proc = psutil.Process()
        self._times0 = self._proc.cpu_times()
        self._machine0 = _machine_times()

    def stop(self, extra_cpu_s: float = 0.0) -> CpuUsage:
        """The usage since the meter was created."""
        t1, m1 = self._proc.cpu_times(), _machine_times()
        t0, m0 = self._times0, self._machine0
        cpu = (t1.user - t0.user) + (t1.system - t0.system) + (t1.children_user - t0.children_user) \
            + (t1.children_system - t0.children_system) + extra_cpu_s
        busy = (m1[0] - m0[0]) / (m1[1] - m0[1]) if m1[1] > m0[1] else None
        return CpuUsage(time.monotonic() - self._t0, cpu, available_cores(), busy)


@dataclass
class Execution:
    """What a call of `execute_runs` did."""

    finished: dict[Path, dict[str, Any]] = field(default_factory=dict)
    """Run directory -> record (metrics.json) of every finished run, skipped ones included."""
    failed: dict[Path, str] = field(default_factory=dict)
    """Run directory -> why it failed."""
    skipped: int = 0
    started: int = 0
    interrupted: bool = False
    cpu: CpuUsage | None = None
    remote_cpu_s: float = 0.0
    """CPU time of the runs that Ray workers made (included in `cpu`)."""

    def summary(self, label: str, total: int) -> str:
        """One line: counts, wall time, throughput and CPU use."""
        fresh = len(self.finished) - self.skipped
        cpu = self.cpu
        wall = cpu.wall_s if cpu else 0.0
        rate = f"; {fresh / wall * 60:.1f} runs/min" if fresh and wall > 0 else ""
        state = "interrupted: " if self.interrupted else ""
        text = (f"{label}: {state}{len(self.finished)}/{total} runs finished ({self.started} started, "
                f"{self.skipped} already done), {len(self.failed)} failed in {wall:.1f} s{rate}")
        if cpu is not None and self.started:
            text += f"; {cpu.describe()}"
        return text


class Supervisor:
    """The running subprocesses, so that a stop can reach every one (and none starts after it)."""


    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._procs: dict[int, subprocess.Popen] = {}
        self.stopping = threading.Event()

    def start(self, argv: list[str], log: Any, env: dict[str, str] | None = None) -> subprocess.Popen | None:
        """Start `argv` in a session of its own with its output to `log`; None once stopping."""
        with self._lock:
            if self.stopping.is_set():
                return None
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True, preexec_fn=CHILD_PREEXEC,
                                    env={**os.environ, **dict(env)} if env else None)
            self._procs[proc.pid] = proc
            return proc

    def forget(self, proc: subprocess.Popen) -> None:
        """Stop tracking `proc` (it has ended)."""
        with self._lock:
            self._procs.pop(proc.pid, None)

    @property
    def running(self) -> int:
        """How many started processes are not yet forgotten."""
        with self._lock:
            return len(self._procs)

    def stop_all(self, grace_s: float = STOP_GRACE_S) -> None:
        """Stop every running process group: SIGTERM, then SIGKILL after `grace_s`."""
        with self._lock:
            self.stopping.set()
            procs = list(self._procs.values())
        for sig in (signal.SIGTERM, signal.SIGKILL):
            for p in procs:
                if p.poll() is None:
                    with contextlib.suppress(ProcessLookupError, PermissionError):
                        os.killpg(p.pid, sig)
            deadline = time.monotonic() + grace_s
            for p in procs:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    p.wait(timeout=max(0.0, deadline - time.monotonic()))
            if all(p.poll() is not None for p in procs):
                break
        for p in procs:
            # Children of the group leader (zenoh agents) may outlive it: make sure the group is gone.
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(p.pid, signal.SIGKILL)


def _last_line(path: Path) -> str:
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""


def analyse_run(mcap: Path, band_m: float | None) -> dict[str, Any]:
    """The `auvsim analyze --json` metrics of a run log."""
    from auvform.analysis.load import load_run
    from auvform.analysis.metrics import run_metrics
    from auvform.recording.encode import json_compatible

    return json_compatible(run_metrics(load_run(mcap), band_m))


@dataclass(frozen=True)
class RunJob:
    """Everything a worker needs to make one run; picklable, since Ray ships it to another node."""

    spec: RunSpec
    mission_text: str
    key: str
    transport: str
    band_m: float | None
    env: tuple[tuple[str, str], ...] = ()
    """Environment variables the run needs from the caller (a Ray worker's environment is its
    node's, not the caller's)."""


@dataclass(frozen=True)
class RunOutcome:
    """What became of one run: its record (metrics.json) if it finished, else why not."""

    run_dir: Path
    record: dict[str, Any] | None = None
    error: str | None = None
    """Why it failed; None for a finished run and for one stopped by an interrupt."""
    started: bool = False
    cpu_s: float = 0.0
    """CPU time of the run's processes, where the caller cannot measure it itself (Ray workers)."""


def run_argv(job: RunJob, mission_copy: Path) -> list[str]:
    """The `auvsim run` command line of a job."""
    spec = job.spec
    # --force: the folder is this job's own; a log left in it is an interrupted attempt, rerun.
    argv = auvsim_argv("run", str(mission_copy), "--out", str(spec.run_dir), "--seed", str(spec.seed),
                       "--transport", job.transport, "--quiet", "--force")
    for o in [*spec.overrides, *_original_files(spec)]:
        argv += ["--set", o]
    return argv


def _original_files(spec: RunSpec) -> list[str]:
    """Overrides keeping the run's copy of the mission on the files the original names relative to
    itself (FMUs, replay logs, a gridded current), its overrides' relative paths included; none for a
    mission that does not load (the run reports why)."""
    from auvform.config.loader import file_overrides, load_mission
    from auvform.errors import AuvsimError

    try:
        return file_overrides(load_mission(spec.mission, spec.overrides, spec.seed))
    except AuvsimError:
        return []


def perform_run(job: RunJob, sup: Supervisor, on_start: Any = None,
                node: str | None = None) -> RunOutcome:
    """Make one run in its directory: `auvsim run` as a subprocess of `sup`, analysis, metrics.json.

    `on_start()` is called once the subprocess is running; `node` (the Ray node that made the run)
    goes into the record. Returns without a record or error if `sup` is stopping.
    """
    spec = job.spec
    run_dir = spec.run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / METRICS_FILE).unlink(missing_ok=True)  # a stale record must not survive a failed rerun
    mission_copy = run_dir / "mission.yaml"
    mission_copy.write_text(job.mission_text)
    started = time.monotonic()
    with open(run_dir / "run.log", "wb") as log:
        proc = sup.start(run_argv(job, mission_copy), log, dict(job.env))
        if proc is None:
            return RunOutcome(run_dir)
        if on_start is not None:
            on_start()
        try:
            rc = _wait_interruptibly(proc)
        finally:
            sup.forget(proc)
    if rc != 0:
        error = None if sup.stopping.is_set() else f"exit code {rc}: {_last_line(run_dir / 'run.log')}"
        return RunOutcome(run_dir, error=error, started=True)
    try:
        metrics = analyse_run(run_dir / LOG_NAME, job.band_m)
    except Exception as exc:  # any analysis failure fails this run only
        return RunOutcome(run_dir, error=f"analysis failed: {exc}", started=True)
    record = {"run_id": spec.run_id, "config_key": job.key, "seed": spec.seed,
              "coords": dict(spec.coords), "overrides": list(spec.overrides), "transport": job.transport,
              "wall_s": time.monotonic() - started, "metrics": metrics}
    if node is not None:
        record["node"] = node
    write_json_atomic(run_dir / METRICS_FILE, record)
    return RunOutcome(run_dir, record=record, started=True)


def _wait_interruptibly(proc: subprocess.Popen) -> int:
    # A blocking wait() sits in waitpid, where an exception raised into the thread (Ray's task
    # cancellation) would not arrive until the run ended by itself.
    while True:
        with contextlib.suppress(subprocess.TimeoutExpired):
            return proc.wait(timeout=0.2)


class Tally:
    """The Execution of a call being filled in from several threads, and the progress bar it draws."""

    def __init__(self, result: Execution, progress: ProgressBar) -> None:
        self.result = result
        self.progress = progress
        self.lock = threading.Lock()
        self.running = 0

    def started(self) -> None:
        """A run's processes are up."""
        with self.lock:
            self.result.started += 1
            self.running += 1

    def set_running(self, n: int) -> None:
        """How many runs are under way (a backend that does not report starts sets it)."""
        with self.lock:
            self.running = n

    def add(self, outcome: RunOutcome, remote: bool = False) -> None:
        """Fold a run's outcome into the result; `remote`: its start was not reported by `started`."""
        with self.lock:
            if outcome.started and remote:
                self.result.started += 1
            elif outcome.started:
                self.running -= 1
            if outcome.record is not None:
                self.result.finished[outcome.run_dir] = outcome.record
            elif outcome.error is not None:
                self.result.failed[outcome.run_dir] = outcome.error

    def redraw(self) -> None:
        """Update the bar."""
        with self.lock:
            r = self.result
            done, failed, running = len(r.finished) + len(r.failed), len(r.failed), self.running
        self.progress.update(done, running=running, failed=failed)
