"""The `inproc` transport: every agent of a run stepped in this one process, in lockstep.

It drives the same `Agent`, `LockstepCoordinator` and `RunRecording` as the Zenoh processes, with the
medium, the grants and the telemetry handed over as Python objects instead of Zenoh messages: the
recorded content is identical to a `zenoh` run with the same mission and seed.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from auvform.comms.lookahead import sync_ticks
from auvform.config.schema import Mission
from auvform.coordination.lockstep import LockstepCoordinator
from auvform.messages import MissionEvent
from auvform.onboard import factory
from auvform.onboard.agent import Agent, make_tdma
from auvform.recording.run_recording import RunRecording


def run_inproc(mission: Mission, out_path: Path, *, mission_path: Path | None = None,
               overrides: tuple[str, ...] = (), progress: Callable[[float], None] | None = None,
               stop: Callable[[], bool] | None = None) -> None:
    """Run a whole mission in this process and write its MCAP log to `out_path`."""
    from auvform.vehicle import FmuVehicle, fmu_path

    vehicles = []
    agents: list[Agent] = []
    recording = RunRecording.open(out_path, mission, mission_path=mission_path, overrides=overrides)
    interrupted = False
    try:
        for spec in mission.vehicles:
            vehicle = FmuVehicle(fmu_path(spec.model), factory.fmu_parameters(spec), instance_name=spec.id)
            vehicles.append(vehicle)
            agents.append(Agent(mission, spec.id, vehicle))
        for a in agents:
            recording.add_event(MissionEvent(t=0.0, kind="joined", vehicle=a.id))
        coord = LockstepCoordinator(mission)
        batch = mission.timing.telemetry_batch_ticks
        dt = mission.timing.control_dt_s
        tdma = make_tdma(mission)
        heard: list[tuple[int, bytes]] = []
        grant = coord.first_grant()
        while not grant.stop:
            if stop is not None and stop():
                interrupted = True
                break
            for cmd in grant.commands:
                recording.add_formation(cmd)
                if cmd.t > 0:
                    recording.add_event(MissionEvent(t=cmd.t, kind="formation_change", vehicle=cmd.follower,
                                                     detail=cmd.label))
                for a in agents:
                    a.apply(cmd)
            # Inside the window, the lookahead's own ends (as the Zenoh agents keep them, frame by frame).
            inner = sync_ticks(grant.tick_start, grant.tick_end, dt, tdma) if coord.frame_sync else []
            for end in (*inner, grant.tick_end):
                # Frames sent so far, in (sender, seq) order: the sort is stable.
                heard.sort(key=lambda item: item[0])
                frames = [data for _, data in heard]
                heard = []
                for a in agents:
                    a.hear(frames)
                for a in agents:
                    def send(data: bytes, address: int = a.address, sink: list = heard) -> None:
                        sink.append((address, data))

                    a.advance(end, send)
            for a in agents:
                if a.pending_telemetry() >= batch:
                    for kind, rows in a.take_telemetry():
                        recording.add_batch(kind, a.id, rows)
            if progress is not None:
                progress(grant.tick_end * mission.timing.control_dt_s)
            grant = coord.next_grant(grant, {a.id: a.report(grant.window) for a in agents})
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (see the launcher): keep what was simulated
        interrupted = True
        raise
    finally:
        for a in agents:
            for kind, rows in a.take_telemetry():
                recording.add_batch(kind, a.id, rows)
        end = max((a.tick for a in agents), default=0) * mission.timing.control_dt_s
        recording.add_event(MissionEvent(t=mission.timing.duration_s if not interrupted else end,
                                         kind="mission_end",
                                         detail="interrupted" if interrupted else "completed"))
        recording.close(interrupted=interrupted)
        for v in vehicles:
            v.close()
