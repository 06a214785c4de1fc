"""`auvsim recorder`: subscribes to every key of a run and writes the MCAP log.

It finishes the file on SIGTERM/SIGINT, and on its own once the mission has stopped and every live
agent has sent its final report (so nothing in flight is lost).
"""

from __future__ import annotations

import argparse
import os
import queue
import time

from auvform.messages import (
    MessageError,
    decode_batch,
    decode_formation_command,
    decode_grant,
    decode_mission_event,
    decode_report,
)
from auvform.processes.common import StopFlag, log, service_mission
from auvform.recording.run_recording import RunRecording
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import open_session

RECORDER_NICENESS = 10
# After the stop, how long to wait for final reports of agents that went silent.
FINISH_GRACE_S = 10.0


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim recorder`."""
    # The agents' stepping comes first: the recorder queues what arrives and catches up when the
    # cores are free (it finishes the file after the mission's end either way).
    os.nice(RECORDER_NICENESS)
    stop = StopFlag()
    mission, keys = service_mission(args)
    inbox: queue.Queue[tuple[str, str, bytes]] = queue.Queue()

    def subscribe(topic: str):
        return lambda s: inbox.put((topic, str(s.key_expr), s.payload.to_bytes()))

    session = open_session("client", connect=args.connect, config_file=args.zenoh_config)
    recording = RunRecording.open(args.out, mission, mission_path=args.mission, overrides=args.overrides,
                                  live_port=args.live)
    subs = [
        session.declare_subscriber(keys.telemetry_all(), subscribe("telemetry")),
        session.declare_subscriber(keys.formation_all(), subscribe("formation")),
        session.declare_subscriber(keys.events(), subscribe("events")),
        session.declare_subscriber(keys.grant(), subscribe("grant")),
        session.declare_subscriber(keys.report_all(), subscribe("report")),
    ]
    token = session.liveliness().declare_token(keys.alive("recorder", "recorder"))
    ids_by_address = dict(enumerate(mission.ids))
    finals: set[str] = set()
    lost: set[str] = set()
    stopped_at: float | None = None
    # The mission service says how the run ended; an interrupted run is one even if this process was not.
    mission_interrupted = False
    mission_ended = False
    try:
        while not stop.is_set:
            if stopped_at is not None:
                # Done when every live agent sent its final report and the mission its end event.
                everyone_done = set(mission.ids) - lost <= finals and mission_ended
                if everyone_done or time.monotonic() - stopped_at > FINISH_GRACE_S:
                    break
            try:
                topic, key, data = inbox.get(timeout=0.1)
            except queue.Empty:
                continue
            try:
                if topic == "telemetry":
                    kind, address, rows = decode_batch(data)
                    vid = ids_by_address.get(address)
                    if vid is None or vid != RunKeys.last_segment(key):
                        raise MessageError(f"telemetry for address {address} on {key}")
                    recording.add_batch(kind, vid, rows)
                elif topic == "formation":
                    recording.add_formation(decode_formation_command(data))
                elif topic == "events":
                    ev = decode_mission_event(data)
                    recording.add_event(ev)
                    if ev.kind == "vehicle_lost":
                        lost.add(ev.vehicle)
                    if ev.kind == "mission_end":
                        mission_ended = True
                        mission_interrupted = ev.detail.startswith("interrupted")
                        if stopped_at is None:
                            stopped_at = time.monotonic()
                elif topic == "grant":
                    if decode_grant(data).stop and stopped_at is None:
                        stopped_at = time.monotonic()
                elif topic == "report":
                    rep = decode_report(data)
                    if rep.window == -1:
                        finals.add(rep.vehicle)
            except MessageError:
                recording.rejected += 1
    finally:
        token.undeclare()
        for sub in subs:
            sub.undeclare()
        # Drain what already arrived, then finish the file.
        while True:
            try:
                topic, key, data = inbox.get_nowait()
            except queue.Empty:
                break
            if topic == "telemetry":
                try:
                    kind, address, rows = decode_batch(data)
                    if address in ids_by_address:
                        recording.add_batch(kind, ids_by_address[address], rows)
                except MessageError:
                    recording.rejected += 1
        recording.close(interrupted=stop.is_set or mission_interrupted)
        session.close()
        if recording.rejected:
            log("recorder", f"dropped {recording.rejected} malformed message(s)")
    return 0

