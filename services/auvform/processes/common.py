"""What every service process shares: loading the mission, signals, logging to stderr, its run id
and command line."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import uuid
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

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


class StopFlag:
    """Set by SIGINT/SIGTERM so that loops end cleanly (and files get finished)."""

    def __init__(self) -> None:
        self.event = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.event.set()

    @property
    def is_set(self) -> bool:
        return self.event.is_set()


def log(role: str, message: str) -> None:
    """A line on stderr tagged with the process's role."""
    print(f"[{role}] {message}", file=sys.stderr, flush=True)


def new_run_id(mission: Mission) -> str:
    """A run id unique on this Zenoh network: the mission name plus random hex."""
    safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in mission.name)[:40] or "run"
    return f"{safe}-{uuid.uuid4().hex[:10]}"


def service_argv(verb: str, mission_path: Path, args: argparse.Namespace, run_id: str,
                 connect: str) -> list[str]:
    """The command line of one service of a run (`auvsim VERB --mission ... --run-id ...`), with the
    run's overrides, seed and timing, as the launcher and the Ray placement start it."""
    argv = [sys.executable, "-m", "auvform.cli", verb, "--mission", str(mission_path), "--run-id", run_id,
            "--connect", connect]
    for o in args.overrides:
        argv += ["--set", o]
    if args.seed is not None:
        argv += ["--seed", str(args.seed)]
    if args.realtime:
        argv += ["--realtime", "--rtf", str(args.rtf)]
    return argv
