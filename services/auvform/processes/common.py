"""What every service process shares: loading the mission, signals, logging to stderr, its run id
and command line, and the ready line a launcher waits for."""

from __future__ import annotations

import argparse
import faulthandler
import os
import selectors
import signal
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from auvform.errors import AuvsimError
from auvform.subprocesses import auvsim_argv
from auvform.transport.keys import RunKeys

if TYPE_CHECKING:
    from auvform.config.schema import Mission


def service_mission(args: argparse.Namespace) -> tuple[Mission, RunKeys]:
    """The mission (with the same overrides and seed as the launcher) and the run's keys."""
    # Imported here: the router, which needs no mission, starts first and everything waits for it.
    from auvform.config.loader import load_mission

    mission = load_mission(args.mission, args.overrides, args.seed)
    if args.realtime:
        import dataclasses

        mission = dataclasses.replace(
            mission, timing=dataclasses.replace(mission.timing, mode="realtime", rtf=args.rtf))
    return mission, RunKeys(args.prefix, args.run_id)


# The name of the liveliness token a recorder declares while it waits for a first viewer of a lockstep
# run's live view (`auvsim run --live`): the mission service waits for it as long as it waits.
RECORDER_AWAITING_VIEWER = "awaiting-viewer"


# How long a process with no file to finish (agent, mission service, router, ROS 2 gateway) may take
# to end after SIGINT/SIGTERM: the mission service's wait for the agents' final reports (5 s) and
# the closing linger, with room for a loaded machine. Well inside the 120 s in which the tests want
# a killed launcher's processes gone.
STOP_DEADLINE_S = 30.0


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopFlag:
    """Set by SIGINT/SIGTERM so that loops end cleanly (and files get finished).

    The event is set by a thread of its own, never by a Python signal handler: a handler runs in the
    main thread wherever it happens to be, and `Event.set` there deadlocks when the main thread holds
    the event's lock (inside `event.wait`) or is already inside a handler's `Event.set` when a second
    signal comes (seen: a recorder and an agent of a kill -9'd launcher, hung for ever). The
    interpreter's C-level handler writes every signal's number to its wakeup fd; the thread reads it.

    With `exit_after_s`, a process that has not ended that long after the signal exits at once
    (`os._exit`, after printing every thread's stack): for a process with no file to finish, so that
    a Zenoh call that does not return once its router is gone cannot leave it running after its
    launcher died. A main thread blocked in such a call never runs a Python handler; the thread
    reading the fd still sees the signal.
    """

    def __init__(self, exit_after_s: float | None = None, role: str = "") -> None:
        self.event = threading.Event()
        self._role = role
        self._exit_after_s = exit_after_s
        self._previous = {sig: signal.getsignal(sig) for sig in _STOP_SIGNALS}
        for sig in _STOP_SIGNALS:
            signal.signal(sig, _noted_by_the_wakeup_fd)
        read_fd, self._write_fd = os.pipe()
        os.set_blocking(self._write_fd, False)
        self._previous_wakeup_fd = signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        threading.Thread(target=self._watch, args=(read_fd,), daemon=True, name="stop-flag").start()

    def _watch(self, read_fd: int) -> None:
        stops = {int(sig) for sig in _STOP_SIGNALS}
        signum = 0
        while signum not in stops:  # the fd carries every signal's number, one byte each
            byte = os.read(read_fd, 1)
            if not byte:  # restore() closed it
                os.close(read_fd)
                return
            signum = byte[0]
        self.event.set()
        if self._exit_after_s is None:
            return
        time.sleep(self._exit_after_s)
        log(self._role, f"still running {self._exit_after_s:g} s after the signal to stop: exiting; "
                        "where it was:")
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        os._exit(128 + signum)

    @property
    def is_set(self) -> bool:
        return self.event.is_set()

    def restore(self) -> None:
        """Give SIGINT and SIGTERM back to the handlers before this flag (for a process that goes on)."""
        signal.set_wakeup_fd(self._previous_wakeup_fd)
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        os.close(self._write_fd)


def _noted_by_the_wakeup_fd(signum: int, frame: FrameType | None) -> None:
    """A Python handler does nothing here (see StopFlag); it only keeps the default action (the end
    of the process) from happening."""


def log(role: str, message: str) -> None:
    """A line on stderr tagged with the process's role."""
    print(f"[{role}] {message}", file=sys.stderr, flush=True)


def new_run_id(mission: Mission) -> str:
    """A run id unique on this Zenoh network: the mission name plus random hex."""
    safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in mission.name)[:40] or "run"
    return f"{safe}-{uuid.uuid4().hex[:10]}"


@dataclass(frozen=True)
class RunProcess:
    """One OS process of a zenoh run, as the launcher and the Ray placement hold it: a service
    (`kind` router, recorder, mission or ros2) or the agent of `vehicle`."""

    kind: str
    vehicle: str | None = None

    @classmethod
    def agent(cls, vehicle_id: str) -> RunProcess:
        """The agent process of a vehicle."""
        return cls("agent", vehicle_id)

    @property
    def is_agent(self) -> bool:
        """The agent of a vehicle (not a service)."""
        return self.vehicle is not None

    @property
    def label(self) -> str:
        """Its name in lists and files: `recorder`, `agent:f1` (as `placement.json` keys it)."""
        return self.kind if self.vehicle is None else f"{self.kind}:{self.vehicle}"

    @property
    def title(self) -> str:
        """Its name in a message: `recorder`, `agent f1`."""
        return self.kind if self.vehicle is None else f"{self.kind} {self.vehicle}"


ROUTER, RECORDER, MISSION, ROS2 = (RunProcess(k) for k in ("router", "recorder", "mission", "ros2"))


def service_argv(verb: str, mission_path: Path, args: argparse.Namespace, run_id: str,
                 connect: str) -> list[str]:
    """The command line of one service of a run (`auvsim VERB --mission ... --run-id ...`), with the
    run's overrides, seed and timing, as the launcher and the Ray placement start it."""
    argv = auvsim_argv(verb, "--mission", str(mission_path), "--run-id", run_id, "--connect", connect)
    for o in args.overrides:
        argv += ["--set", o]
    if args.seed is not None:
        argv += ["--seed", str(args.seed)]
    if args.realtime:
        argv += ["--realtime", "--rtf", str(args.rtf)]
    return argv


def announce_ready(lines: list[str]) -> None:
    """Print the lines the launcher waits for (`read_ready_line`), then send stdout to /dev/null.

    One write per line: a reader must never see part of one (print writes the line and its newline
    apart when Python's output is unbuffered, PYTHONUNBUFFERED). Nothing else goes to stdout: the
    launcher reads it only up to here and then closes its end, and a later write (Zenoh's own, say)
    would fail on the broken pipe.
    """
    for line in lines:
        os.write(sys.stdout.fileno(), f"{line}\n".encode())
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def read_ready_line(proc: subprocess.Popen, prefix: str, *, name: str, ready: str, timeout_s: float) -> str:
    """Read the stdout of `proc`, a service just started, up to the first complete line that starts
    with `prefix` (`announce_ready`), and return the rest of that line; the pipe is closed then (the
    service writes nothing else there).

    AuvsimError, and the service killed, if it exits first or stays silent: "NAME exited at start-up
    (code N)", "NAME did not READY within N s".
    """
    assert proc.stdout is not None
    try:
        deadline = time.monotonic() + timeout_s
        buffered = b""
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise AuvsimError(f"{name} did not {ready} within {timeout_s:.0f} s")
                if not sel.select(timeout=min(remaining, 0.5)):
                    if proc.poll() is not None:
                        raise AuvsimError(f"{name} exited at start-up (code {proc.returncode})")
                    continue
                chunk = proc.stdout.read1(4096)  # type: ignore[attr-defined]
                if not chunk:
                    code = proc.wait()
                    raise AuvsimError(f"{name} exited at start-up (code {code})")
                buffered += chunk
                *lines, _ = buffered.decode(errors="replace").split("\n")  # complete lines only
                for line in lines:
                    if line.startswith(prefix):
                        return line[len(prefix):].strip()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        proc.stdout.close()
