"""`auvsim agent`: one AUV as its own OS process, talking to the rest of the run over Zenoh.

The agent publishes its pose only as acoustic frames on its medium key and learns others' poses only
from frames its modem decodes. Ground truth goes to its telemetry key, which no controller reads.

In lockstep the agent never decides for itself that another vehicle is gone: it waits for a sender's
frames, and for grants, until the mission service says the sender is lost (its `vehicle_lost`
event, or a grant's `dropped`), so that a slow or briefly unreachable vehicle is waited for
(`processes.mission_process`). Only a mission service whose token has been away for the rejoin grace
ends the wait.
"""

from __future__ import annotations

import argparse
import dataclasses
import queue
import threading
import time

import zenoh

from auvform.analysis.replay import make_vehicle
from auvform.config.schema import Mission
from auvform.coordination.lockstep import FrameHolding
from auvform.errors import AuvsimError
from auvform.messages import (
    BatchKind,
    DropReason,
    EventKind,
    FormationCommand,
    Grant,
    MessageError,
    decode_formation_command,
    decode_grant,
    decode_mission_event,
    decode_start,
    encode_batch,
    encode_json,
)
from auvform.onboard import factory
from auvform.onboard.agent import Agent
from auvform.processes.common import STOP_DEADLINE_S, StopFlag, log, service_mission
from auvform.transport.keys import RunKeys
from auvform.transport.presence import Presence
from auvform.transport.zenoh_medium import ZenohMedium
from auvform.transport.zenoh_session import (
    AGENT_BATCH_SIZE,
    RouterWatch,
    open_session,
    recoverable_publisher,
    recovering_subscriber,
    reliable_publisher,
)

# Realtime: how long an agent waits for the start time before concluding the mission service is gone.
GRANT_TIMEOUT_S = 60.0
# How long it lingers after its last message before closing the session. Zenoh sends the session's
# close ahead of data still queued (control priority), so a loaded agent that closed at once lost the
# tail of its telemetry: seen with 32 agents on 2 cores, where most logs missed their last batch.
CLOSE_LINGER_S = 0.5
# Telemetry with a row per frame received is compressed on the wire (modem events about 12 times):
# 16 vehicles on a perfect channel log 15 receptions a tick, and the telemetry publisher's recovery
# cache (`recoverable_publisher`, 256 samples: every batch of a run up to about 1500 s) kept them
# raw, 2 MB more per agent every 300 s. Per-tick kinds compress too little to be worth the CPU.
PER_RECEPTION_KINDS = frozenset({BatchKind.MODEM, BatchKind.LINK})


class AgentLink:
    """The agent's Zenoh side: its medium, grants, formation commands, telemetry, reports, liveliness.

    The medium (`transport.zenoh_medium`) carries the frames; the link around it hears the control
    plane, and tells the medium which senders the mission service has declared lost.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, mission: Mission, agent: Agent,
                 stopping: threading.Event | None = None) -> None:
        """`stopping`: once set (SIGTERM/SIGINT), waits for frames give up (`ZenohMedium.frames`)."""
        self.keys = keys
        self.stopping = stopping or threading.Event()
        self.mission = mission
        self.agent = agent
        self.rejected = 0  # malformed control-plane messages (the medium counts its own)
        self.session = session
        self._addresses = {vid: mission.address(vid) for vid in mission.ids}
        self.medium = ZenohMedium(session, keys, agent.id, self._addresses,
                                  lockstep=mission.timing.mode == "lockstep", stopping=self.stopping,
                                  note=lambda message: log(agent.id, message))
        self.grants: queue.Queue[bytes] = queue.Queue()
        self.commands: queue.Queue[FormationCommand] = queue.Queue()
        self.epoch: queue.Queue[float] = queue.Queue()
        self.pub_telemetry = recoverable_publisher(session, keys.telemetry(agent.id))
        self.telemetry_batches = 0  # published, said in the final report (WindowReport)
        self.pub_report = reliable_publisher(session, keys.report(agent.id), express=True)
        self.pub_final = reliable_publisher(session, keys.final(agent.id))
        self._subs = [
            session.declare_subscriber(keys.grant(), lambda s: self.grants.put(s.payload.to_bytes())),
            session.declare_subscriber(keys.formation(agent.id), self._on_command),
            session.declare_subscriber(keys.start(), self._on_start),
        ]
        self.dropped = threading.Event()  # the mission service dropped this vehicle from the run
        # The mission service's presence: a lockstep agent waits for grants as long as it is there,
        # or has been away less than the rejoin grace.
        self.mission_presence = Presence(RouterWatch(session))
        self._subs.append(session.liveliness().declare_subscriber(keys.alive_all("mission"),
                                                                   self._on_mission_alive, history=True))
        # Losses as the mission service decides them: a sender lost is not waited for any more.
        self._subs.append(recovering_subscriber(session, keys.events(), self._on_event))
        self.token = session.liveliness().declare_token(keys.alive("agent", agent.id))

    def _on_command(self, sample: zenoh.Sample) -> None:
        try:
            self.commands.put(decode_formation_command(sample.payload.to_bytes()))
        except MessageError:
            self.rejected += 1

    def _on_start(self, sample: zenoh.Sample) -> None:
        try:
            start = decode_start(sample.payload.to_bytes())
        except MessageError:
            self.rejected += 1
            return
        self.epoch.put(float(start.epoch))

    def _on_mission_alive(self, sample: zenoh.Sample) -> None:
        # A token's DELETE is not yet a death: a router restart withdraws every token (presence).
        name = RunKeys.last_segment(str(sample.key_expr))
        if sample.kind == zenoh.SampleKind.PUT:
            self.mission_presence.appeared(name)
        else:
            self.mission_presence.vanished(name)

    def _on_event(self, sample: zenoh.Sample) -> None:
        try:
            ev = decode_mission_event(sample.payload.to_bytes())
        except MessageError:
            self.rejected += 1
            return
        if ev.kind is not EventKind.VEHICLE_LOST or ev.vehicle not in self._addresses:
            return
        if ev.vehicle == self.agent.id:
            # Unreachable beyond the rejoin grace, we were dropped and the run went on without us
            # (the grants since, which would say so too, may never reach us): stop.
            self.dropped.set()
            self.medium.stop()
        else:
            self.medium.mark_dead(self._addresses[ev.vehicle])

    def mission_gone(self, grace_s: float) -> bool:
        """Whether the mission service's token has been away for more than `grace_s`."""
        return "mission" in self.mission_presence.gone_for(grace_s)

    def flush_telemetry(self) -> None:
        for kind, rows in self.agent.take_telemetry():
            self.pub_telemetry.put(encode_batch(kind, self.agent.address, rows,
                                                compress=kind in PER_RECEPTION_KINDS))
            self.telemetry_batches += 1

    def final_report(self) -> bytes:
        """The agent's last report ("done"), with the number of telemetry batches it published."""
        report = dataclasses.replace(self.agent.report(-1), telemetry_batches=self.telemetry_batches)
        return encode_json(report)

    def close(self) -> None:
        self.token.undeclare()
        self.medium.close()
        for sub in self._subs:
            sub.undeclare()


def _next_grant(link: AgentLink, stop: StopFlag) -> Grant | None:
    """The next grant, however long it takes while the mission service is there (it waits for
    vehicles that are slow or unreachable); an error once the service has been away, or not come,
    for the rejoin grace."""
    grace = link.mission.timing.rejoin_grace_s
    started = time.monotonic()
    while not stop.is_set:
        try:
            data = link.grants.get(timeout=0.1)
        except queue.Empty:
            presence = link.mission_presence
            seen = presence.present or presence.anyone_absent
            never_came = not seen and time.monotonic() - started > grace
            if never_came or (presence.anyone_absent and link.mission_gone(grace)):
                raise AuvsimError(f"no time grant, and no mission service for {grace:g} s "
                                  "(timing.rejoin_grace_s): is it running?") from None
            continue
        try:
            return decode_grant(data)
        except MessageError:
            link.rejected += 1
    return None


def run_lockstep(link: AgentLink, stop: StopFlag) -> None:
    """Advance window by window as the coordinator grants them.

    Each window is run once, in window order: the coordinator sends grants again when it hears
    nothing for a while (one may have been lost, as may our report), so a grant already run means our
    report did not arrive and is sent again; one that comes before the one it follows (that one was
    lost) waits for it.
    """
    agent = link.agent
    batch = agent.mission.timing.telemetry_batch_ticks
    holding = FrameHolding(agent.mission, agent.id, agent.receiver)
    expected = 0
    early: dict[int, Grant] = {}
    last_report: bytes | None = None
    while not stop.is_set:
        grant = early.pop(expected, None) or _next_grant(link, stop)
        if grant is None:
            break
        if grant.window < expected:  # a duplicate or stale grant
            if last_report is not None:
                link.pub_report.put(last_report)
            continue
        if agent.id in grant.dropped:
            # Unreachable beyond the rejoin grace, the run went on without us: not an error of ours.
            link.dropped.set()
            break
        if grant.window > expected:
            early.setdefault(grant.window, grant)
            continue
        sent = grant.frames_sent
        if grant.stop:
            agent.finish(sent, link.medium)
            break
        expected = grant.window + 1
        for cmd in grant.commands:
            agent.apply(cmd)
        for vid in grant.dropped:
            link.medium.mark_dead(agent.mission.address(vid))
        holding.apply(grant.commands, grant.dropped)
        link.medium.hold = holding.hold()
        if not (agent.begin_window(grant.tick_start, sent, link.medium)
                and agent.advance(grant.tick_end, link.medium.send_frame, link.medium)):
            break  # the medium gave up waiting for frames: we are stopping (ZenohMedium.frames)
        link.medium.flush()  # before we report and wait for a grant (transport.zenoh_medium)
        if agent.pending_telemetry() >= batch:
            link.flush_telemetry()
        last_report = encode_json(agent.report(grant.window))
        link.pub_report.put(last_report)


def _start_epoch(link: AgentLink, stop: StopFlag) -> float | None:
    """The wall-clock time of t = 0 from the mission service (realtime: within GRANT_TIMEOUT_S of
    wall time); None if stopped while waiting."""
    deadline = time.monotonic() + GRANT_TIMEOUT_S
    while not stop.is_set:
        try:
            return link.epoch.get(timeout=0.1)
        except queue.Empty:
            if time.monotonic() > deadline:
                raise AuvsimError("no start time from the mission service: is it running?") from None
    return None


def run_realtime(link: AgentLink, stop: StopFlag, rtf: float) -> None:
    """Pace simulation time to the wall clock; frames are used whenever they have arrived."""
    agent = link.agent
    timing = agent.mission.timing
    dt = timing.control_dt_s
    wall_epoch = _start_epoch(link, stop)
    if wall_epoch is None:
        return
    # Pace on the monotonic clock; the epoch comes as wall-clock time so that hosts agree on it.
    epoch = time.monotonic() + (wall_epoch - time.time())
    misses = 0
    for k in range(timing.n_ticks):
        if stop.is_set:
            break
        lag = time.monotonic() - (epoch + k * dt / rtf)
        if lag < 0:
            time.sleep(-lag)
        elif lag > dt / rtf:
            misses += 1
        while not link.commands.empty():
            agent.apply(link.commands.get())
        agent.advance(k + 1, link.medium.send_frame, link.medium)
        if agent.pending_telemetry() >= timing.telemetry_batch_ticks:
            link.flush_telemetry()
            link.pub_report.put(encode_json(agent.report(k)))
    if misses:
        log(agent.id, f"{misses} control deadline(s) missed at rtf {rtf:g}")
    # Late frames leave no mark of their own in the log (a late delivery's row is an ordinary one), so
    # say how many there were; LATE drops are also in the modem events.
    stats = agent.modem.stats
    late_drops = stats.dropped[DropReason.LATE]
    if stats.late or late_drops:
        log(agent.id, f"{stats.late} frame(s) delivered late, {late_drops} dropped as late")


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim agent`."""
    stop = StopFlag(exit_after_s=STOP_DEADLINE_S, role=args.vehicle_id)
    mission, keys = service_mission(args)
    spec = mission.vehicle(args.vehicle_id)
    start = factory.vehicle_start(mission, spec.id)  # the check `validate` and `run` make too
    vehicle = make_vehicle(spec, clock=factory.keeps_ros2_clock(mission, spec.id))
    session = open_session("client", connect=args.connect, config_file=args.zenoh_config,
                           batch_size=AGENT_BATCH_SIZE)
    link = None
    agent = None
    try:
        agent = Agent(mission, spec.id, vehicle, start=start)
        link = AgentLink(session, keys, mission, agent, stop.event)
        if mission.timing.mode == "realtime":
            run_realtime(link, stop, mission.timing.rtf)
        else:
            run_lockstep(link, stop)
        if link.dropped.is_set():
            log(spec.id, "dropped from the run by the mission service (unreachable beyond "
                         "timing.rejoin_grace_s): stopping")
        link.flush_telemetry()
        final = link.final_report()  # "done": the mission service may end, the recorder finish
        link.pub_report.put(final)
        link.pub_final.put(final)
        time.sleep(CLOSE_LINGER_S)
        rejected = link.rejected + link.medium.rejected + agent.rejected_frames
        if rejected:
            log(spec.id, f"dropped {rejected} malformed message(s)")
    finally:
        if link is not None:
            link.close()
        if agent is not None:
            agent.close()
        session.close()
        vehicle.close()
    return 0
