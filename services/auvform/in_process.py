"""A whole run in this one process (`--transport inproc`): every agent stepped in lockstep.

It drives the same `Agent`, `LockstepCoordinator` and `RunRecording` as the Zenoh processes
(`processes/`), with the medium (`transport.inproc_medium`), the grants and the telemetry handed over
as Python objects instead of Zenoh messages: the recorded content is identical to a `zenoh` run with
the same mission and seed.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from auvform.analysis.replay import make_vehicle
from auvform.config.schema import Mission
from auvform.coordination.bookkeeping import MissionBook
from auvform.coordination.lockstep import LockstepCoordinator
from auvform.messages import FormationCommand, MissionEvent
from auvform.onboard.agent import Agent
from auvform.recording.run_recording import RunRecording
from auvform.transport.inproc_medium import FrameStore


def step_window(agents: list[Agent], store: FrameStore, tick_end: int) -> None:
    """Advance every agent to `tick_end`, each running until it needs a frame not sent yet.

    Whoever is blocked waits for someone behind it, who is never blocked on it in turn (an agent at
    tick k only needs frames sent before k), so every round moves someone on.
    """
    waiting = list(agents)
    while waiting:
        moved = False
        still = []
        for a in waiting:
            tick = a.tick
            done = a.advance(tick_end, store.sender(a.address), store)
            moved = moved or done or a.tick > tick
            if not done:
                still.append(a)
        if not moved:
            raise RuntimeError(f"in-process lockstep made no progress towards tick {tick_end}")
        waiting = still


class _Output:
    """Where the in-process run's MissionBook sends things: the recording, and the agents' commands."""

    def __init__(self, recording: RunRecording, agents: list[Agent]) -> None:
        self.recording = recording
        self.agents = agents

    def formation(self, cmd: FormationCommand) -> None:
        self.recording.add_formation(cmd)
        for a in self.agents:
            a.apply(cmd)

    def event(self, ev: MissionEvent) -> None:
        self.recording.add_event(ev)


def run_inproc(mission: Mission, out_path: Path, *, mission_path: Path | None = None,
               overrides: tuple[str, ...] = (), progress: Callable[[float], None] | None = None,
               stop: Callable[[], bool] | None = None) -> None:
    """Run a whole mission in this process and write its MCAP log to `out_path`.

    `progress` is called with the simulated time after each lockstep window. `stop` is asked before
    each window: once it returns True the run ends there as interrupted, and the log is finished.
    """
    vehicles = []
    agents: list[Agent] = []
    recording = RunRecording.open(out_path, mission, mission_path=mission_path, overrides=overrides)
    book = MissionBook(mission, _Output(recording, agents))  # agents: filled in below
    interrupted = False
    try:
        for spec in mission.vehicles:
            vehicle = make_vehicle(spec)
            vehicles.append(vehicle)
            agents.append(Agent(mission, spec.id, vehicle))
        book.joined()
        coord = LockstepCoordinator(mission)
        batch = mission.timing.telemetry_batch_ticks
        store = FrameStore(len(mission.vehicles))
        grant = coord.first_grant()
        while not grant.stop:
            if stop is not None and stop():
                interrupted = True
                break
            book.grant(grant)
            counts = store.counts()
            for a in agents:
                if not a.begin_window(grant.tick_start, counts, store):
                    raise RuntimeError(f"{a.id} misses frames at the start of window {grant.window}")
            step_window(agents, store, grant.tick_end)
            for a in agents:
                if a.pending_telemetry() >= batch:
                    for kind, rows in a.take_telemetry():
                        recording.add_batch(kind, a.id, rows)
            if progress is not None:
                progress(grant.tick_end * mission.timing.control_dt_s)
            grant = coord.next_grant(grant, {a.id: a.report(grant.window) for a in agents})
        if grant.stop:
            counts = store.counts()
            for a in agents:
                a.finish(counts, store)
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (see the launcher): keep what was simulated
        interrupted = True
        raise
    finally:
        try:
            for a in agents:
                for kind, rows in a.take_telemetry():
                    recording.add_batch(kind, a.id, rows)
            end = max((a.tick for a in agents), default=0) * mission.timing.control_dt_s
            book.end(interrupted=interrupted, t=end if interrupted else None)
            recording.close(interrupted=interrupted)
        finally:
            for v in vehicles:
                v.close()
