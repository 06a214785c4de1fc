"""`auvsim recorder`: subscribes to every key of a run and writes the MCAP log.

It finishes the file on SIGTERM/SIGINT, and on its own once the mission has stopped, every live
agent has sent its final report and nothing more has come for a moment (Zenoh does not keep the order
of messages across keys, so what was sent before the end can arrive after it).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Mapping

import numpy as np
import zenoh

from auvform.messages import (
    BatchKind,
    EventKind,
    Grant,
    MessageError,
    MissionEvent,
    WindowReport,
    decode_batch,
    decode_formation_command,
    decode_grant,
    decode_mission_event,
    decode_report,
)
from auvform.processes.common import RECORDER_AWAITING_VIEWER, StopFlag, log, service_mission
from auvform.recording.live import LiveSink
from auvform.recording.run_recording import RunRecording
from auvform.transport.keys import RunKeys
from auvform.transport.zenoh_session import open_session, recovering_subscriber

# Payload bytes the recorder may hold received and not yet taken before the run waits for it (see
# Inbox): far more than it holds in a run that it keeps up with, writing at background priority.
INBOX_LIMIT_BYTES = 256 * 1024 * 1024
# The most telemetry (payload bytes) the recorder holds back before writing it (see _Backlog).
BACKLOG_LIMIT_BYTES = 64 * 1024 * 1024
# Where SCHED_IDLE is not available: the niceness of the recording thread.
RECORDER_NICENESS = 19
# How long a lockstep run with a live view waits, once a first viewer has connected, before it starts.
VIEWER_SETTLE_S = 1.0
# After the mission's end, how long to wait for final reports of agents that went silent.
FINISH_GRACE_S = 10.0
# Once the run is over, how long the subscriptions must stay silent before the file is finished.
QUIET_S = 0.3

Item = tuple[str, str, bytes]  # a sample as (topic, key, payload)


class RunEnd:
    """When the recorder (or the ROS 2 gateway) may finish: the mission has stopped, and every live
    agent has sent its final report and the mission its end event (or FINISH_GRACE_S has passed since
    the end event: the mission service has given up on those final reports). The mission service
    waits up to `grace_s` for final reports of vehicles it cannot reach before it ends: if no end
    event comes that long after the stop (plus FINISH_GRACE_S), the mission service is taken to be
    gone."""

    def __init__(self, ids: set[str], grace_s: float) -> None:
        self.ids = ids
        self.grace_s = grace_s
        self.finals: set[str] = set()
        # Telemetry batches each agent says (in its final report) it published.
        self.batches_published: dict[str, int] = {}
        self.lost: set[str] = set()
        self.stopped_at: float | None = None
        self.ended_at: float | None = None
        self.mission_ended = False
        # How the mission service says the run ended: an interrupted run is one even if the
        # recorder itself was not signalled.
        self.mission_interrupted = False

    def on_stop(self) -> None:
        if self.stopped_at is None:
            self.stopped_at = time.monotonic()

    def on_grant(self, grant: Grant) -> None:
        if grant.stop:
            self.on_stop()

    def on_report(self, rep: WindowReport) -> bool:
        """Take an agent's window report into account; True if it is the agent's final one."""
        if rep.window != -1:
            return False
        self.finals.add(rep.vehicle)
        if rep.telemetry_batches >= 0:
            self.batches_published[rep.vehicle] = rep.telemetry_batches
        return True

    def missing_batches(self, received: Mapping[str, int]) -> dict[str, int]:
        """Per vehicle that sent its final report and was not lost, how many of the telemetry batches
        it published are not among those `received` (none: left out)."""
        return {vid: n - received.get(vid, 0) for vid, n in sorted(self.batches_published.items())
                if vid not in self.lost and n > received.get(vid, 0)}

    def on_event(self, ev: MissionEvent) -> None:
        if ev.kind is EventKind.VEHICLE_LOST:
            self.lost.add(ev.vehicle)
        elif ev.kind is EventKind.MISSION_END:
            self.mission_ended = True
            self.mission_interrupted = ev.interrupted
            self.on_stop()
            if self.ended_at is None:
                self.ended_at = time.monotonic()

    def done(self) -> bool:
        now = time.monotonic()
        if self.ended_at is not None:
            return self.ids - self.lost <= self.finals or now - self.ended_at > FINISH_GRACE_S
        return self.stopped_at is not None and now - self.stopped_at > self.grace_s + FINISH_GRACE_S


class Inbox:
    """The recorder's subscriptions (and the ROS 2 gateway's), in one queue in arrival order.

    Every sample's payload is copied out of Zenoh in the subscribers' callbacks (Zenoh's threads,
    as soon as they have the GIL), so that Zenoh does not hold samples back while the writing thread,
    at background priority, writes a burst. Where it did (2000-sample `FifoChannel`s, full during
    such a burst), Zenoh 1.10.2 now and then delivered a payload whose tail was bytes of another
    message (about one telemetry batch in each 3000 s run of 16 vehicles); the batches' checksum
    (`messages.decode_batch`) refuses such a one. Only an inbox holding INBOX_LIMIT_BYTES not yet
    taken holds up the callbacks, hence Zenoh's receiving and the senders (reliable, blocking
    publishers): a recorder that far behind makes the run wait instead of filling memory.
    """

    def __init__(self, session: zenoh.Session, keys_by_topic: dict[str, str],
                 recovering: frozenset[str] = frozenset()) -> None:
        """`recovering`: the topics whose samples lost in a router restart are recovered
        (`zenoh_session.recovering_subscriber`)."""
        self._items: deque[Item] = deque()
        self._bytes = 0  # the payload bytes of _items
        self._lock = threading.Lock()
        self._not_empty = threading.Condition(self._lock)
        self._not_full = threading.Condition(self._lock)
        self._closed = False
        self._subs = []
        for topic, key in keys_by_topic.items():
            on_sample = functools.partial(self._on_sample, topic)
            self._subs.append(recovering_subscriber(session, key, on_sample) if topic in recovering
                              else session.declare_subscriber(key, on_sample))

    def _on_sample(self, topic: str, sample: zenoh.Sample) -> None:
        item = (topic, str(sample.key_expr), sample.payload.to_bytes())
        with self._lock:
            while self._bytes >= INBOX_LIMIT_BYTES and not self._closed:
                self._not_full.wait()
            if self._closed:
                return
            self._items.append(item)
            self._bytes += len(item[2])
            if len(self._items) == 1:
                self._not_empty.notify()

    def get(self, timeout: float) -> Item | None:
        """The next sample as (topic, key, payload), in arrival order; None if none came within
        `timeout` seconds."""
        with self._lock:
            if not self._items and not self._not_empty.wait_for(lambda: self._items, timeout):
                return None
            item = self._items.popleft()
            full = self._bytes >= INBOX_LIMIT_BYTES
            self._bytes -= len(item[2])
            if full and self._bytes < INBOX_LIMIT_BYTES:
                self._not_full.notify_all()  # each callback waiting looks again (one may fill it)
            return item

    def close(self) -> None:
        with self._lock:
            self._closed = True  # a callback waiting for room gives up: undeclaring waits for it
            self._not_full.notify_all()
        for sub in self._subs:
            sub.undeclare()


class _Backlog:
    """Telemetry received but not written yet: written in bulk once `flush_s` of wall time has passed
    since the last write, once it holds BACKLOG_LIMIT_BYTES, or once the run has stopped.

    Writing (JSON, compression) costs far more CPU than receiving, and even at background priority
    it takes time from the agents' stepping where cores are few (the scheduler still runs an idle
    thread now and then), so in lockstep the recorder writes in bursts, and a short run after it.
    """

    def __init__(self, flush_s: float) -> None:
        self.flush_s = flush_s
        self._items: list[Item] = []
        self._bytes = 0
        self._written_at = time.monotonic()

    def add(self, item: Item) -> None:
        self._items.append(item)
        self._bytes += len(item[2])

    def due(self, stopped: bool) -> bool:
        if not self._items:
            return False
        return (stopped or self._bytes >= BACKLOG_LIMIT_BYTES
                or time.monotonic() - self._written_at >= self.flush_s)

    def take(self) -> list[Item]:
        items, self._items, self._bytes = self._items, [], 0
        self._written_at = time.monotonic()
        return items


def background_priority() -> None:
    """Let this (the writing) thread run only on cores the agents leave idle.

    The agents' stepping comes first: the recorder queues what arrives and catches up when the cores
    are free (it finishes the file after the mission's end either way). On Linux the scheduling
    policy and niceness belong to a thread, so Zenoh's threads, started earlier, keep their normal
    priority and keep taking samples off the network while the writing waits, which lowering the
    whole process would not allow (the README's benchmark section has the figures).
    """
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        with contextlib.suppress(OSError):
            os.nice(RECORDER_NICENESS)


def normal_priority() -> None:
    """Back to normal scheduling once the stepping is over: what is still queued is then the only work
    left, and on a machine loaded by others an idle-priority thread could take longer to write it
    than the launcher waits before it kills the recorder. (Going back from SCHED_IDLE needs no
    privilege; a raised niceness, the fallback, cannot be undone, so it stays.)"""
    with contextlib.suppress(AttributeError, OSError):
        if os.sched_getscheduler(0) == os.SCHED_IDLE:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def take_the_rest(inbox: Inbox, receive: Callable[[Item], None], write_held: Callable[[], None],
                  missing: Callable[[], bool], stopped: Callable[[], bool]) -> None:
    """After the run's end, take what still comes until the subscriptions have been quiet for QUIET_S
    and no telemetry batch a final report announced is `missing`, or FINISH_GRACE_S has passed.

    Zenoh keeps the order of messages on one key, not across keys: what was published before the end
    (a formation command, the last telemetry) can come after the end event. A batch counts once it is
    written, so what the backlog holds is written (`write_held`) before anything is judged missing.
    """
    deadline = time.monotonic() + FINISH_GRACE_S
    while not stopped() and time.monotonic() < deadline:
        item = inbox.get(timeout=QUIET_S)
        if item is not None:
            receive(item)
            continue
        write_held()
        if not missing():
            return


def decode_telemetry(data: bytes, key: str,
                     ids_by_address: Mapping[int, str]) -> tuple[BatchKind, str, np.ndarray]:
    """A telemetry batch as (kind, vehicle id, rows); MessageError if malformed or not from the vehicle
    whose key it came on."""
    kind, address, rows = decode_batch(data)
    vid = ids_by_address.get(address)
    if vid is None or vid != RunKeys.last_segment(key):
        raise MessageError(f"telemetry for address {address} on {key}")
    return kind, vid, rows


def _open_live(port: int) -> LiveSink:
    """The live view's server, and a line saying where to open it."""
    live = LiveSink(port)
    log("recorder", f"live view on {live.url} (in Foxglove or Lichtblick: Open connection > Foxglove "
        "WebSocket)")
    return live


def _await_viewer(live: LiveSink, session: zenoh.Session, keys: RunKeys, stop: StopFlag) -> bool:
    """Hold a lockstep run until a first viewer has connected (it would be over before anyone could
    look); False if stopped first. Meanwhile a token tells the mission service to wait for us."""
    if live.wait_for_viewer(0.0):
        return True
    # The token before the line: whoever reads the line may count on the token being declared.
    waiting = session.liveliness().declare_token(keys.alive("recorder", RECORDER_AWAITING_VIEWER))
    log("recorder", "lockstep run: waiting for a first viewer before it starts (or watch a run as it "
        "flies: --realtime --rtf N)")
    try:
        while not stop.is_set:
            if live.wait_for_viewer(0.1):
                log("recorder", "a viewer connected: the run starts")
                # A moment for its panels to subscribe, or a run over in seconds would be half gone.
                return not stop.event.wait(VIEWER_SETTLE_S)
        return False
    finally:
        waiting.undeclare()


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim recorder`."""
    stop = StopFlag()
    mission, keys = service_mission(args)
    session = open_session("client", connect=args.connect, config_file=args.zenoh_config)
    live = _open_live(args.live) if args.live is not None else None
    try:
        recording = RunRecording.open(args.out, mission, mission_path=args.mission, overrides=args.overrides,
                                      live=live)
    except BaseException:
        if live is not None:
            live.close()
        raise
    background_priority()
    inbox = Inbox(session, {"telemetry": keys.telemetry_all(), "formation": keys.formation_all(),
                             "events": keys.events(), "grant": keys.grant(), "final": keys.final_all()},
                   recovering=frozenset({"telemetry", "formation", "events"}))
    token = None
    ids_by_address = dict(enumerate(mission.ids))
    end = RunEnd(set(mission.ids), mission.timing.rejoin_grace_s)

    received: dict[str, int] = {}  # telemetry batches written, per vehicle

    def handle(topic: str, key: str, data: bytes) -> None:
        try:
            if topic == "telemetry":
                kind, vid, rows = decode_telemetry(data, key, ids_by_address)
                recording.add_batch(kind, vid, rows)
                received[vid] = received.get(vid, 0) + 1
            elif topic == "formation":
                recording.add_formation(decode_formation_command(data))
            elif topic == "events":
                ev = decode_mission_event(data)
                recording.add_event(ev)
                end.on_event(ev)
            elif topic == "grant":
                end.on_grant(decode_grant(data))
            elif topic == "final":
                end.on_report(decode_report(data))
        except MessageError:
            recording.rejected += 1

    # Telemetry goes through the backlog (in arrival order, as everything on one key must);
    # the rest is small and says when the run ends, so it is handled at once.
    deferred = mission.timing.mode == "lockstep" and args.live is None and mission.recording.flush_s > 0
    backlog = _Backlog(mission.recording.flush_s) if deferred else None

    def write_backlog(everything: bool = False) -> None:
        if backlog is not None and (everything or backlog.due(end.stopped_at is not None)):
            for queued in backlog.take():
                handle(*queued)

    def receive(item: Item) -> None:
        if backlog is None or item[0] != "telemetry":
            handle(*item)
        else:
            backlog.add(item)
            write_backlog()

    try:
        if live is None or mission.timing.mode != "lockstep" or _await_viewer(live, session, keys, stop):
            token = session.liveliness().declare_token(keys.alive("recorder", "recorder"))
        while not stop.is_set and not end.done():
            item = inbox.get(timeout=0.1)
            if item is not None:
                receive(item)
            else:
                write_backlog()
        normal_priority()
        take_the_rest(inbox, receive, lambda: write_backlog(everything=True),
                      lambda: bool(end.missing_batches(received)), lambda: stop.is_set)
    finally:
        normal_priority()
        if token is not None:
            token.undeclare()
        # Take what already arrived, then finish the file. The session is closed whatever
        # happens: an open one can hold the process at its exit, and the run's publishers with it.
        try:
            while (item := inbox.get(timeout=0.0)) is not None:
                receive(item)
            write_backlog(everything=True)
        finally:
            inbox.close()
            missing = end.missing_batches(received)
            try:
                recording.close(interrupted=stop.is_set or end.mission_interrupted,
                                missing_batches=missing)
            finally:
                session.close()
        if recording.rejected:
            log("recorder", f"dropped {recording.rejected} malformed message(s)")
        for vid, n in missing.items():
            log("recorder", f"{n} telemetry batch(es) of {vid} did not arrive: its rows in the log are "
                "incomplete")
    return 0

