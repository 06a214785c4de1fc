"""The Ray backend of `sweep`, `study` and `tune`: one Ray task per run, anywhere on a cluster.

Each run is a Ray task that reserves the CPUs its processes use (1 for `inproc`; for `zenoh` one per
vehicle plus the router, recorder and mission service, capped at the largest node's CPUs so that
the task can be placed at all), runs `auvsim run` as a subprocess on whichever node Ray picks,
analyses the log there, writes `metrics.json` into the run directory and returns the record. Run
directories must therefore be on storage every node sees at the same path (on one machine they
are). Whether a run is done is decided by the same `metrics.json` as with the local backend, so a
sweep started on one backend can be resumed on the other.

Ctrl-C (or SIGTERM) cancels every task: a running task stops its subprocess's process group like
the local backend does (SIGTERM, SIGKILL after a grace period) before it ends, and the subprocess
is also tied to its worker (Linux `PR_SET_PDEATHSIG`), so that a worker that dies takes its run
with it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import resource
import signal
from collections import deque
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

from auvform.cluster import ray_connection
from auvform.experiments.runner import (
    STOP_GRACE_S,
    RunJob,
    RunOutcome,
    Supervisor,
    Tally,
    perform_run,
)

# Services of a zenoh run besides its agents: router, recorder, mission service.
ZENOH_SERVICES = 3


def remote_run(job: RunJob) -> RunOutcome:
    """The body of a run's Ray task (on a worker): the run, its analysis, its record."""
    import ray

    sup = Supervisor()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        outcome = perform_run(job, sup, node=ray.get_runtime_context().get_node_id())
    except KeyboardInterrupt:  # ray.cancel: stop the run, then let the cancellation through
        sup.stop_all()
        raise
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return dataclasses.replace(outcome, cpu_s=cpu)


@cache
def _vehicle_count(mission_text: str, overrides: tuple[str, ...]) -> int:
    from auvform.config.loader import load_mission_data, mission_from_data

    return len(mission_from_data(load_mission_data(mission_text, "mission"), list(overrides)).vehicles)


def cpus_per_run(job: RunJob, largest_node: float) -> float:
    """CPUs a run's task reserves: 1 for inproc, its processes for zenoh (at most `largest_node`)."""
    if job.transport != "zenoh":
        return 1.0
    need = _vehicle_count(job.mission_text, job.spec.overrides) + ZENOH_SERVICES
    return float(min(need, max(1.0, largest_node)))


def largest_node_cpus() -> float:
    """CPUs of the cluster's largest live node."""
    import ray

    return max((n["Resources"].get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")), default=1.0)


def run_on_ray(todo: Sequence[RunJob], tally: Tally, *, max_in_flight: int | None,
               address: str | None) -> float:
    """Make the runs of `todo` as Ray tasks; returns the CPU seconds they used.

    Outcomes go into `tally`; KeyboardInterrupt (Ctrl-C, or SIGTERM turned into it) cancels the
    tasks, waits for them to stop their runs and marks the result interrupted.
    """
    import ray

    with ray_connection(address):
        task = ray.remote(max_retries=0)(remote_run)
        largest = largest_node_cpus()
        queue = deque(todo)
        pending: dict[Any, RunJob] = {}
        cpu = 0.0

        def fold(ref: Any) -> None:
            nonlocal cpu
            job = pending.pop(ref)
            try:
                outcome = ray.get(ref)
            except ray.exceptions.TaskCancelledError:
                return
            except ray.exceptions.RayError as exc:
                outcome = RunOutcome(job.spec.run_dir, error=f"Ray task failed: {_first_line(exc)}",
                                     started=True)
            # The task saw the absolute path; the caller knows the run by the path it gave.
            outcome = dataclasses.replace(outcome, run_dir=job.spec.run_dir)
            cpu += outcome.cpu_s
            tally.add(outcome, remote=True)

        def submit() -> None:
            while queue and (max_in_flight is None or len(pending) < max_in_flight):
                job = queue.popleft()
                remote_job = dataclasses.replace(
                    job, spec=dataclasses.replace(job.spec, run_dir=Path(job.spec.run_dir).resolve()))
                ref = task.options(num_cpus=cpus_per_run(job, largest)).remote(remote_job)
                pending[ref] = job

        try:
            submit()
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
                for ref in ready:
                    fold(ref)
                submit()
                tally.set_running(len(pending))
                tally.redraw()
        except KeyboardInterrupt:
            tally.result.interrupted = True
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not orphan runs
            try:
                _cancel(pending, fold)
            finally:
                signal.signal(signal.SIGINT, previous)
        except BaseException:
            _cancel(pending, fold)
            raise
        tally.set_running(0)
        return cpu


def _cancel(pending: dict[Any, RunJob], fold: Any) -> None:
    """Cancel every pending task and wait until each has stopped its run (force after a grace)."""
    import ray

    for ref in list(pending):
        ray.cancel(ref, force=False)
    ready, rest = ray.wait(list(pending), num_returns=len(pending), timeout=STOP_GRACE_S + 10.0)
    for ref in ready:
        fold(ref)
    for ref in rest:
        ray.cancel(ref, force=True)  # the worker dies; PR_SET_PDEATHSIG takes its run down
    if rest:
        ray.wait(rest, num_returns=len(rest), timeout=10.0)
        for ref in rest:
            with contextlib.suppress(Exception):
                fold(ref)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[-1] if text else type(exc).__name__
