"""What every service process shares: loading the mission, signals, logging to stderr."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from types import FrameType

from auvform.config.loader import load_mission
from auvform.config.schema import Mission
from auvform.transport.keys import RunKeys


def service_mission(args: argparse.Namespace) -> tuple[Mission, RunKeys]:
    """The mission (with the same overrides and seed as the launcher) and the run's keys."""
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
