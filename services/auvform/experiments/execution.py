"""Many runs at once, on a backend: `local`, a pool of threads on this machine each supervising one
`auvsim run` subprocess, or `ray`, a Ray task per run on a cluster (`ray_backend`). Both make each
run with `runner.perform_run`, so a run's directory and record are the same whichever made it; a
run whose record is already there is skipped.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from typing import Any

from auvform.cluster import available_cores
from auvform.experiments.ray_backend import run_on_ray
from auvform.experiments.runner import (
    CpuMeter,
    Execution,
    RunJob,
    RunSpec,
    Supervisor,
    Tally,
    config_key,
    perform_run,
    read_record,
)
from auvform.progress import ProgressBar
from auvform.subprocesses import forwarded_env


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    # SIGTERM takes the same path as Ctrl-C; only the main thread may install handlers.
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


BACKENDS = ("local", "ray")


def execute_runs(specs: Sequence[RunSpec], *, jobs: int | None, transport: str = "inproc",
                 band_m: float | None = None, label: str = "sweep", backend: str = "local",
                 ray_address: str | None = None) -> Execution:
    """Make every run of `specs` that has not finished yet.

    `backend` "local": a pool of `jobs` threads, each supervising one `auvsim run` subprocess;
    "ray": one Ray task per run on the cluster at `ray_address` (None: a Ray instance started here),
    at most `jobs` in flight when given. Returns what happened; on Ctrl-C or SIGTERM the running runs
    are stopped and the Execution comes back with `interrupted` set (the caller decides how to exit).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}")
    texts = {p: p.read_text() for p in {s.mission for s in specs}}
    keys = {s.run_dir: config_key(texts[s.mission], s.overrides, s.seed, band_m) for s in specs}
    if len(keys) != len(specs):
        raise ValueError("run directories must be unique")
    result = Execution()
    todo = []
    for s in specs:
        record = read_record(s.run_dir, keys[s.run_dir])
        if record is not None:
            result.finished[s.run_dir] = record
            result.skipped += 1
        else:
            todo.append(RunJob(s, texts[s.mission], keys[s.run_dir], transport, band_m, forwarded_env()))
    meter = CpuMeter()
    tally = Tally(result, ProgressBar(label, len(specs), initial=result.skipped))
    extra_cpu = 0.0
    try:
        with _sigterm_as_interrupt():
            if not todo:
                pass
            elif backend == "ray":
                extra_cpu = run_on_ray(todo, tally, max_in_flight=jobs, address=ray_address)
            else:
                _run_locally(todo, tally, jobs or available_cores())
    finally:
        tally.progress.close()
    result.remote_cpu_s = extra_cpu
    result.cpu = meter.stop(extra_cpu)
    return result


def _run_locally(todo: Sequence[RunJob], tally: Tally, jobs: int) -> None:
    """The local backend: a thread per run slot, each supervising one subprocess."""
    sup = Supervisor()

    def one(job: RunJob) -> None:
        # Folded in here, not by the loop below, so that runs finishing during a stop still count.
        tally.add(perform_run(job, sup, tally.started))

    pool = ThreadPoolExecutor(max_workers=max(1, min(jobs, len(todo))), thread_name_prefix="run")
    try:
        try:
            pending: set[Future] = {pool.submit(one, job) for job in todo}
            while pending:
                done, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
                for f in done:
                    f.result()  # a bug in perform_run surfaces here
                tally.redraw()
        except Exception:
            sup.stop_all(grace_s=5.0)
            raise
        except KeyboardInterrupt:
            tally.result.interrupted = True
            # A second Ctrl-C must not cut the clean-up short and orphan runs.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                sup.stop_all()
                pool.shutdown(wait=True, cancel_futures=True)
            finally:
                signal.signal(signal.SIGINT, previous)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
