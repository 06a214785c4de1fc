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
import queue
import threading
import time

import zenoh

from auvform.analysis.replay import make_vehicle
from auvform.config.schema import Mission
from auvform.errors import AuvsimError
from auvform.messages import (
    AcousticFrame,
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
from auvform.processes.common import StopFlag, log, service_mission
from auvform.transport.frame_replay import REPLAY_AFTER_S, InOrder, SentFrames, request_replay
from auvform.transport.keys import RunKeys
from auvform.transport.presence import Presence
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
# Lockstep: how often an agent that waits for a sender's frames says so (it waits until the mission
# service says the sender is lost; lost frames are replayed meanwhile, see transport.frame_replay).
FRAME_NOTE_S = 30.0
# How long it lingers after its last message before closing the session. Zenoh sends the session's
# close ahead of data still queued (control priority), so a loaded agent that closed at once lost the
# tail of its telemetry: seen with 32 agents on 2 cores, where most logs missed their last batch.
CLOSE_LINGER_S = 0.5
# Taken frames are dropped from the link's store in chunks of at least this many per sender.
PRUNE_FRAMES = 256


class AgentLink:
    """The agent's Zenoh side: medium, grants, formation commands, telemetry, reports, liveliness.

    The medium subscriber's callback only stores each frame's bytes (callbacks run on Zenoh's
    threads and must take the GIL: with 16 vehicles an agent hears thousands of frames). Frames are
    checked on the agent's own thread when it takes them, in arrival order, so a malformed payload
    on a vehicle's key is dropped without shifting the count of that vehicle's frames; taken frames
    are then forgotten.
    """

    def __init__(self, session: zenoh.Session, keys: RunKeys, mission: Mission, agent: Agent,
                 stopping: threading.Event | None = None) -> None:
        """`stopping`: once set (SIGTERM/SIGINT), waits for frames give up (`frames`)."""
        self.keys = keys
        self.stopping = stopping or threading.Event()
        self.mission = mission
        self.agent = agent
        self.rejected = 0
        self.session = session
        self._lock = threading.RLock()  # a replay's reply may come while this thread holds it
        self._frames_arrived = threading.Condition(self._lock)
        self._others = {mission.address(vid): vid for vid in mission.ids if vid != agent.id}
        self._arrived: dict[int, list[bytes]] = {a: [] for a in self._others}  # appended by the callback
        # The well-formed frames, decoded; _base is the send number of the first one still held.
        self._frames: dict[int, list[AcousticFrame]] = {a: [] for a in self._others}
        self._base = dict.fromkeys(self._others, 0)
        self._waiting_for = -1  # the address whose frames the agent's thread is waiting for
        # Lockstep counts every sender's frames: they are taken once each, in send order, and lost
        # ones are asked for again (transport.frame_replay). Realtime takes them as they come.
        lockstep = mission.timing.mode == "lockstep"
        self._in_order = {a: InOrder() for a in self._others} if lockstep else None
        self.sent = SentFrames(session, keys.medium_replay(agent.id)) if lockstep else None
        self.grants: queue.Queue[bytes] = queue.Queue()
        self.commands: queue.Queue[FormationCommand] = queue.Queue()
        self._addresses = {vid: mission.address(vid) for vid in mission.ids}
        self.epoch: queue.Queue[float] = queue.Queue()
        self.pub_medium = reliable_publisher(session, keys.medium(agent.id), express=True)
        self.pub_telemetry = recoverable_publisher(session, keys.telemetry(agent.id))
        self.pub_report = reliable_publisher(session, keys.report(agent.id), express=True)
        self._subs = [
            session.declare_subscriber(keys.medium_all(), self._on_frame),
            session.declare_subscriber(keys.grant(), lambda s: self.grants.put(s.payload.to_bytes())),
            session.declare_subscriber(keys.formation(agent.id), self._on_command),
            session.declare_subscriber(keys.start(), self._on_start),
        ]
        self._dead: set[int] = set()
        self.dropped = threading.Event()  # the mission service dropped this vehicle from the run
        # The mission service's presence: a lockstep agent waits for grants as long as it is there,
        # or has been away less than the rejoin grace.
        self.mission_presence = Presence(RouterWatch(session))
        self._subs.append(session.liveliness().declare_subscriber(keys.alive_all("mission"),
                                                                   self._on_mission_alive, history=True))
        # Losses as the mission service decides them: a sender lost is not waited for any more.
        self._subs.append(recovering_subscriber(session, keys.events(), self._on_event))
        self.token = session.liveliness().declare_token(keys.alive("agent", agent.id))

    def send_frame(self, data: bytes) -> None:
        """Put one of our modem's frames on the medium (and keep it for replays)."""
        if self.sent is not None:
            self.sent.add(data)
        self.pub_medium.put(data)

    def _on_frame(self, sample: zenoh.Sample) -> None:
        address = self._addresses.get(str(sample.key_expr).rsplit("/", 1)[-1])
        if address not in self._arrived:
            if address is None:
                self.rejected += 1
            return
        self._arrive(address, sample.payload.to_bytes())

    def _arrive(self, address: int, data: bytes) -> None:
        self._arrived[address].append(data)
        if self._waiting_for == address:
            with self._lock:
                self._frames_arrived.notify()

    def _check_arrivals(self, address: int) -> None:
        """Move the new arrivals of `address` that are well-formed frames of it to its frames."""
        arrived, frames = self._arrived[address], self._frames[address]
        in_order = None if self._in_order is None else self._in_order[address]
        n = len(arrived)  # the callback may append more meanwhile: those stay for the next call
        for data in arrived[:n]:
            try:
                frame = AcousticFrame.decode(data)
            except MessageError:
                self.rejected += 1
                continue
            if frame.sender != address:  # a frame must come from the modem whose key it is on
                self.rejected += 1
                continue
            if in_order is None:
                frames.append(frame)
            else:
                in_order.take(frame, self._base[address] + len(frames), frames)
        del arrived[:n]

    def _forget_before(self, address: int, count: int) -> None:
        """Drop the stored frames of `address` before number `count`: they have been taken."""
        n = count - self._base[address]
        if n >= PRUNE_FRAMES:
            del self._frames[address][:n]
            self._base[address] = count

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
            self.stopping.set()
            with self._lock:
                self._frames_arrived.notify_all()
        elif (address := self._addresses[ev.vehicle]) in self._others:
            self.mark_dead(address)

    def mission_gone(self, grace_s: float) -> bool:
        """Whether the mission service's token has been away for more than `grace_s`."""
        return "mission" in self.mission_presence.gone_for(grace_s)

    def _gone(self, address: int) -> bool:
        """Whether the mission service has said that a sender is lost."""
        return address in self._dead

    def mark_dead(self, address: int) -> None:
        """A sender is gone: stop waiting for frames it will never send."""
        with self._lock:
            self._dead.add(address)
            self._frames_arrived.notify_all()

    def frames(self, address: int, start: int, stop: int) -> list[AcousticFrame] | None:
        """Frames `start` to `stop - 1` of `address` (the agent's Medium), waiting for those on their way.

        The sender may be behind: this wait is how agents keep the channel's lookahead inside a long
        window. After REPLAY_AFTER_S without a frame it asks the sender for the ones it lacks (lost
        while the router was down, or while the sender was unreachable). A sender the mission service
        has declared lost is not waited for; any other is, however long it takes (said every
        FRAME_NOTE_S). None once the agent is stopping: the sender may be stopped too, or the router
        gone, and a stopped agent must end (the tick that needed the frames is not stepped).
        """
        self._check_arrivals(address)
        frames = self._frames[address]
        base = self._base[address]
        if base + len(frames) < stop and not self._gone(address):
            started = progress_at = noted_at = time.monotonic()
            with self._lock:
                self._waiting_for = address
                try:
                    while base + len(frames) < stop and not self._gone(address):
                        if self.stopping.is_set():
                            return None
                        now = time.monotonic()
                        if now - noted_at > FRAME_NOTE_S:
                            log(self.agent.id, f"waiting {now - started:.0f} s for frames of "
                                               f"{self._others[address]}")
                            noted_at = now
                        if now - progress_at > REPLAY_AFTER_S:
                            self._request_replay(address, base + len(frames))
                            progress_at = now
                        if not self._arrived[address]:
                            self._frames_arrived.wait(timeout=0.05)
                        have = len(frames)
                        self._check_arrivals(address)
                        if len(frames) > have:
                            progress_at = time.monotonic()
                finally:
                    self._waiting_for = -1
        out = frames[start - base:stop - base]
        self._forget_before(address, start)
        return out

    def _request_replay(self, address: int, start: int) -> None:
        # Everything from the first frame lacking: a restart loses a run of frames, and a receiver
        # that asked only for what this tick needs would get them one tick (and one wait) at a time.
        key = self.keys.medium_replay(self._others[address])
        request_replay(self.session, key, start, lambda data: self._arrive(address, data))

    def take_arrived(self) -> list[AcousticFrame]:
        """Realtime: every frame that arrived since the last call, in (sender, arrival) order."""
        out: list[AcousticFrame] = []
        for address in sorted(self._others):
            self._check_arrivals(address)
            frames = self._frames[address]
            out.extend(frames)
            self._base[address] += len(frames)
            frames.clear()
        return out

    def flush_telemetry(self) -> None:
        for kind, rows in self.agent.take_telemetry():
            self.pub_telemetry.put(encode_batch(kind, self.agent.address, rows))

    def close(self) -> None:
        self.token.undeclare()
        if self.sent is not None:
            self.sent.close()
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
            agent.finish(sent, link)
            break
        expected = grant.window + 1
        for cmd in grant.commands:
            agent.apply(cmd)
        for vid in grant.dropped:
            link.mark_dead(agent.mission.address(vid))
        if not (agent.begin_window(grant.tick_start, sent, link)
                and agent.advance(grant.tick_end, link.send_frame, link)):
            break  # the link gave up waiting for frames: we are stopping (AgentLink.frames)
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
        agent.advance(k + 1, link.pub_medium.put, link)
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
    stop = StopFlag()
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
        link.pub_report.put(encode_json(agent.report(-1)))  # "done": the recorder may finish
        time.sleep(CLOSE_LINGER_S)
        if link.rejected or agent.rejected_frames:
            log(spec.id, f"dropped {link.rejected + agent.rejected_frames} malformed message(s)")
    finally:
        if link is not None:
            link.close()
        if agent is not None:
            agent.close()
        session.close()
        vehicle.close()
    return 0
