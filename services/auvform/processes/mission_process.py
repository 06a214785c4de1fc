"""`auvsim mission`: the mission service. Coordinates time, triggers formation changes at the
inflection points, and watches liveliness (joins and losses are mission events).

Dead or unreachable (lockstep): a vehicle whose process is known to have exited (whoever started it
says so on `control/exited/<id>`: `auvsim run` does) is dead, dropped at once. A vehicle whose
liveliness token went with no exit known is unreachable: its process may be stopped (SIGSTOP),
starved of CPU, or cut off, and its Zenoh session comes back by itself, declares its token again
and goes on where it was; the barrier waits `timing.rejoin_grace_s` for that and only then drops it.
A vehicle that is merely slow (its token is there, its report late) is waited for: no wall-clock
deadline drops it. Realtime runs keep the wall clock: a token away `timing.liveliness_timeout_s` is a
loss, as the others fly on meanwhile.
"""

from __future__ import annotations

import argparse
import queue
import threading
import time
from collections.abc import Callable

import zenoh

from auvform.comms.lookahead import WINDOW_LAG
from auvform.config.schema import Mission
from auvform.coordination.bookkeeping import MissionBook
from auvform.coordination.lockstep import LockstepCoordinator
from auvform.coordination.plan import MissionPlan
from auvform.errors import AuvsimError
from auvform.messages import (
    FormationCommand,
    Grant,
    MessageError,
    MissionEvent,
    StartMessage,
    WindowReport,
    decode_process_exit,
    decode_report,
    encode_json,
)
from auvform.processes.common import (
    RECORDER_AWAITING_VIEWER,
    STOP_DEADLINE_S,
    StopFlag,
    log,
    service_mission,
)
from auvform.subprocesses import describe_exit
from auvform.transport.keys import RunKeys
from auvform.transport.presence import Presence
from auvform.transport.zenoh_session import (
    RouterWatch,
    open_session,
    recoverable_publisher,
    reliable_publisher,
)

# How long the service lingers after its last message before closing (see the agent's CLOSE_LINGER_S).
CLOSE_LINGER_S = 0.5
# Wall-clock time to wait for every agent and the recorder to come up.
JOIN_TIMEOUT_S = 120.0
# Lockstep: after this long without a report, the grants some agent may not have had are sent again
# (a grant or a report can be lost while the router restarts; agents run each window once).
RESEND_S = 1.0
# Lockstep: how often a barrier that waits says for whom (a slow or unreachable vehicle is waited for).
WAITING_NOTE_S = 30.0
# Lockstep: after how long away an unreachable vehicle is said to be (not lost: see the docstring).
AWAY_NOTE_S = 2.0
# After an interrupt: how long to wait for the stopping agents' final reports, which say how far the
# run got (the launcher interrupts them together with this service, and waits 10 s for both).
FINALS_ON_STOP_S = 5.0


class MissionLink:
    """The mission service's Zenoh side."""

    def __init__(self, session: zenoh.Session, keys: RunKeys, mission: Mission) -> None:
        self.keys = keys
        self.mission = mission
        self.reports: queue.Queue[WindowReport] = queue.Queue()
        self.rejected = 0
        self.router = RouterWatch(session)
        self.presence = Presence(self.router)
        self.alive = self.presence.present
        self.recorder_up = threading.Event()
        self.recorder_awaits_viewer = False  # its token of RECORDER_AWAITING_VIEWER is there
        self._changed = self.presence.changed
        self.pub_grant = reliable_publisher(session, keys.grant(), express=True)
        # What the recorder logs must reach it even across a router restart.
        self.pub_events = recoverable_publisher(session, keys.events())
        self.pub_start = reliable_publisher(session, keys.start())
        self._formation_pubs = {f.id: recoverable_publisher(session, keys.formation(f.id))
                                for f in mission.followers}
        self.exits: dict[str, int] = {}  # vehicles whose process exit is known, with its exit status
        self._subs = [
            session.declare_subscriber(keys.report_all(), self._on_report),
            session.declare_subscriber(keys.exited_all(), self._on_exit),
            session.liveliness().declare_subscriber(keys.alive_all("agent"), self._on_agent, history=True),
            session.liveliness().declare_subscriber(keys.alive_all("recorder"), self._on_recorder,
                                                    history=True),
        ]
        self.token = session.liveliness().declare_token(keys.alive("mission", "mission"))

    def _on_report(self, sample: zenoh.Sample) -> None:
        try:
            rep = decode_report(sample.payload.to_bytes())
        except MessageError:
            self.rejected += 1
            return
        if rep.vehicle != RunKeys.last_segment(str(sample.key_expr)):
            self.rejected += 1  # a report must come on its own vehicle's key
            return
        self.reports.put(rep)

    def _on_exit(self, sample: zenoh.Sample) -> None:
        try:
            notice = decode_process_exit(sample.payload.to_bytes())
        except MessageError:
            self.rejected += 1
            return
        vid = notice.vehicle
        if vid != RunKeys.last_segment(str(sample.key_expr)) or vid not in self.mission.ids:
            self.rejected += 1
            return
        with self._changed:
            self.exits.setdefault(notice.vehicle, notice.code)
            self._changed.notify_all()

    def exited(self) -> dict[str, int]:
        """Vehicles whose process is known to have exited, with the exit status (a snapshot)."""
        with self._changed:
            return dict(self.exits)

    def unreachable_for(self, grace_s: float) -> list[str]:
        """Agents whose token has been away more than `grace_s` with no exit known."""
        exited = self.exited()
        return [vid for vid in self.presence.gone_for(grace_s) if vid not in exited]

    def _on_agent(self, sample: zenoh.Sample) -> None:
        vid = RunKeys.last_segment(str(sample.key_expr))
        if sample.kind == zenoh.SampleKind.PUT:
            self.presence.appeared(vid)
        else:
            self.presence.vanished(vid)

    def gone_for(self, timeout_s: float) -> list[str]:
        """Agents whose liveliness token has been absent for more than `timeout_s` (wall clock).

        A router restart or a short network cut withdraws every token and declares it again once
        the sessions reconnect; only an absence that lasts is a loss (`transport.presence`).
        """
        return self.presence.gone_for(timeout_s)

    def _on_recorder(self, sample: zenoh.Sample) -> None:
        if RunKeys.last_segment(str(sample.key_expr)) == RECORDER_AWAITING_VIEWER:
            self.recorder_awaits_viewer = sample.kind == zenoh.SampleKind.PUT
        elif sample.kind == zenoh.SampleKind.PUT:
            self.recorder_up.set()

    def wait_for_everyone(self, stop: StopFlag) -> None:
        deadline = time.monotonic() + JOIN_TIMEOUT_S
        want = set(self.mission.ids)
        with self._changed:
            while not (want <= self.alive and self.recorder_up.is_set()):
                if stop.is_set:
                    raise AuvsimError("interrupted while waiting for " + (
                        "a first viewer of the live view" if self.recorder_awaits_viewer else "agents"))
                if self.exits:
                    vid, code = sorted(self.exits.items())[0]
                    raise AuvsimError(f"agent {vid} exited before it joined ({describe_exit(code)})")
                if self.recorder_awaits_viewer and not self.recorder_up.is_set():
                    # Someone is to open the live view first, however long that takes.
                    deadline = time.monotonic() + JOIN_TIMEOUT_S
                if time.monotonic() > deadline:
                    missing = sorted(want - self.alive) + ([] if self.recorder_up.is_set() else ["recorder"])
                    raise AuvsimError(f"not everyone joined within {JOIN_TIMEOUT_S:.0f} s: missing {missing}")
                self._changed.wait(timeout=0.1)

    def event(self, ev: MissionEvent) -> None:
        """Publish a mission event (the link is its MissionBook's output)."""
        self.pub_events.put(encode_json(ev))

    def formation(self, cmd: FormationCommand) -> None:
        """Publish a formation command to its follower."""
        self._formation_pubs[cmd.follower].put(encode_json(cmd))

    def close(self) -> None:
        self.token.undeclare()
        for sub in self._subs:
            sub.undeclare()


class Progress:
    """The run's progress bar on stderr, in simulated seconds (only when stderr is a terminal)."""

    def __init__(self, total_s: float, enabled: bool) -> None:
        from auvform.progress import ProgressBar

        self.total_s = total_s
        self._bar = ProgressBar("run", total_s, unit="sim s", enabled=enabled)
        self.enabled = self._bar.enabled

    def update(self, t: float) -> None:
        self._bar.update(min(t, self.total_s))

    def done(self) -> None:
        self._bar.close()


class _Barrier:
    """The lockstep barrier's bookkeeping: reports by window, the grants agents may still lack.

    Reports are applied once per (window, vehicle) (a report sent again is the same report); a grant
    is kept until every active agent has reported a window at least as late, and the kept ones are
    sent again after RESEND_S without a report (agents ignore a grant they have already run).
    Vehicles are dropped only when dead or unreachable beyond the rejoin grace (module docstring).
    """

    def __init__(self, link: MissionLink, coord: LockstepCoordinator, book: MissionBook) -> None:
        self.link = link
        self.coord = coord
        self.book = book
        self.grace = link.mission.timing.rejoin_grace_s
        self.reports: dict[int, dict[str, WindowReport]] = {}  # by window, of the windows of interest
        self.newest: dict[str, int] = {}  # the newest window each agent has reported
        self.finished: set[str] = set()  # agents that sent their final report
        self._unconfirmed: dict[int, bytes] = {}  # grants sent, by window
        self._away: set[str] = set()  # active agents whose token is gone, no exit known (told once)
        self.reached_tick = 0  # the furthest tick any agent reported reaching

    @property
    def reached_s(self) -> float:
        """Simulation time (s) of the furthest tick any agent reported reaching."""
        return self.reached_tick * self.coord.dt

    def publish(self, grant: Grant) -> None:
        data = encode_json(grant)
        self._unconfirmed[grant.window] = data
        self.link.pub_grant.put(data)
        confirmed = min((self.newest.get(v, -1) for v in self.coord.active), default=grant.window)
        for window in [w for w in self._unconfirmed if w <= confirmed]:
            del self._unconfirmed[window]

    def wait(self, need: dict[str, int], stop: StopFlag, oldest_window: int) -> bool:
        """Until every active agent has reported the window `need` names, dropping agents that are
        dead or unreachable beyond the grace; False if interrupted."""
        return self._wait(lambda: [v for v, w in need.items()
                                   if v in self.coord.active and self.newest.get(v, -1) < w],
                          stop, oldest_window, final=False)

    def wait_for_finals(self, stop: StopFlag) -> None:
        """After the stop grant: until every active agent has sent its final report (the stop grant
        and any grant before it sent again meanwhile). One whose process has exited is not waited
        for, nor, after the rejoin grace, one that stays silent: it is only warned about (the run is
        over, it is not lost)."""
        self._wait(lambda: [v for v in self.coord.active if v not in self.finished
                            and v not in self.link.exited()], stop, 0, final=True)

    def _drop_the_lost(self) -> None:
        """Drop the dead (exit known) at once, and the unreachable once the grace is over."""
        link, coord = self.link, self.coord
        for vid, code in sorted(link.exited().items()):
            if vid in coord.active:
                _drop(coord, self.book, vid, f"process exited: {describe_exit(code)}")
        if not (link.presence.anyone_absent or self._away):
            return  # everyone's token is there (cheap: no look at the router)
        for vid in link.unreachable_for(self.grace):
            if vid in coord.active:
                _drop(coord, self.book, vid, f"unreachable for {self.grace:g} s")
        # Told once it has been away a moment (a killed process's token often goes before its exit
        # notice comes).
        away = {vid for vid in link.presence.gone_for(AWAY_NOTE_S) if vid in coord.active}
        t = coord.granted_until * coord.dt
        for vid in sorted(away - self._away):
            log("mission", f"vehicle {vid} unreachable near t={t:.1f} s (its session is lost, no exit "
                           f"known): waiting up to {self.grace:g} s for it to come back")
        for vid in sorted(self._away - away):
            if vid in coord.active:
                log("mission", f"vehicle {vid} is back")
        self._away = away

    def collect_finals(self, timeout_s: float) -> None:
        """After an interrupt: take the final reports the stopping agents send (each says where its
        vehicle got, `reached_s`) for up to `timeout_s`, or until every active agent has sent one."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0 and not set(self.coord.active) <= self.finished:
            try:
                rep = self.link.reports.get(timeout=min(0.05, left))
            except queue.Empty:
                continue
            if rep.vehicle in self.coord.active:
                self.reached_tick = max(self.reached_tick, rep.tick)
                if rep.window == -1:
                    self.finished.add(rep.vehicle)

    def _wait(self, missing: Callable[[], list[str]], stop: StopFlag, oldest_window: int, *,
              final: bool) -> bool:
        link, coord = self.link, self.coord
        silent_since = time.monotonic()
        resent_at = noted_at = silent_since
        while late := missing():
            if stop.is_set:
                return False
            if not final:
                self._drop_the_lost()
            try:
                rep = link.reports.get(timeout=0.05)
            except queue.Empty:
                now = time.monotonic()
                if now - max(silent_since, resent_at) > RESEND_S:
                    for data in self._unconfirmed.values():
                        link.pub_grant.put(data)
                    resent_at = now
                if final and now - max(silent_since, link.router.settled_since()) > self.grace:
                    log("mission", f"warning: no final report from {', '.join(late)}")
                    return True
                if now - max(silent_since, noted_at) > WAITING_NOTE_S:
                    log("mission", f"waiting for {', '.join(late)}: no report for {now - silent_since:.0f} s")
                    noted_at = now
                continue
            if rep.vehicle not in coord.active:
                continue
            self.reached_tick = max(self.reached_tick, rep.tick)
            if rep.window == -1:
                news = rep.vehicle not in self.finished
                self.finished.add(rep.vehicle)
                if news and not final:  # it stopped by itself (a SIGTERM) before the run's end
                    _drop(coord, self.book, rep.vehicle, "stopped")
            else:
                news = rep.window > self.newest.get(rep.vehicle, -1)
                if news and rep.window >= oldest_window:
                    self.reports.setdefault(rep.window, {})[rep.vehicle] = rep
                self.newest[rep.vehicle] = max(self.newest.get(rep.vehicle, -1), rep.window)
            if news:
                silent_since = time.monotonic()
        return True


def run_lockstep(link: MissionLink, stop: StopFlag, progress: Progress,
                 book: MissionBook) -> _Barrier:
    """Grant windows until the mission's end, dropping agents that die or fall silent. Returns the
    barrier once the stop grant is out (`wait_for_finals` confirms it arrived), or once interrupted
    (`stop` set; agents were sent a stop grant; `reached_s` says how far the run got)."""
    mission = link.mission
    coord = LockstepCoordinator(mission)
    barrier = _Barrier(link, coord, book)
    grant = coord.first_grant()
    while True:
        book.grant(grant)
        barrier.publish(grant)
        if grant.stop:
            return barrier
        progress.update(grant.tick_start * coord.dt)
        if not barrier.wait(coord.reports_needed(grant), stop, grant.window - WINDOW_LAG):
            link.pub_grant.put(encode_json(_stop_grant(grant)))
            return barrier
        grant = coord.next_grant(grant, barrier.reports.pop(grant.window, {}))
        barrier.reports.pop(grant.window - WINDOW_LAG - 1, None)


def _stop_grant(previous: Grant) -> Grant:
    return Grant(window=previous.window + 1, tick_start=previous.tick_end, tick_end=previous.tick_end,
                 stop=True)


def _drop(coord: LockstepCoordinator, book: MissionBook, vid: str, why: str) -> None:
    t = coord.loss_time
    log("mission", f"vehicle {vid} lost at t={t:.1f} s ({why})")
    book.lost(vid, t, why, coord.drop(vid))


def run_realtime(link: MissionLink, stop: StopFlag, progress: Progress, book: MissionBook) -> float:
    """Publish the epoch of t = 0, then fire inflection points on the wall clock. Returns the
    simulation time reached (the mission's duration unless interrupted)."""
    mission = link.mission
    timing = mission.timing
    plan = MissionPlan(mission)
    epoch = time.time() + 0.5
    link.pub_start.put(encode_json(StartMessage(epoch=epoch)))
    book.commands(plan.initial_commands())
    leader_xy: tuple[float, float] | None = None
    lost_seen: set[str] = set()
    finished: set[str] = set()  # vehicles that sent their final report
    t = 0.0
    while not stop.is_set:
        t = (time.time() - epoch) * timing.rtf
        if t >= timing.duration_s:
            t = timing.duration_s
            break
        while not link.reports.empty():
            rep = link.reports.get()
            if rep.vehicle == mission.leader.id:
                leader_xy = (rep.x, rep.y)
            if rep.window == -1:
                finished.add(rep.vehicle)
        # The wall clock decides here (the others fly on meanwhile): a token away for the liveliness
        # timeout is a loss, and an exit known (not after the vehicle finished) one at once.
        exited = {vid: f"process exited: {describe_exit(code)}" for vid, code in link.exited().items()
                  if vid not in finished}
        gone = {vid: "liveliness lost" for vid in link.gone_for(timing.liveliness_timeout_s)
                if vid not in finished}
        for vid, why in sorted({**gone, **exited}.items()):
            if vid not in lost_seen:
                lost_seen.add(vid)
                t_lost = max(t, 0.0)
                log("mission", f"vehicle {vid} lost at t={t_lost:.1f} s ({why})")
                fallbacks = plan.on_vehicle_lost(vid, t_lost)
                book.lost(vid, t_lost, why, fallbacks)
                book.commands(fallbacks)  # at once: a lockstep run sends them with its next grant
        if t >= 0:
            book.commands(plan.due(plan.tick_of(t) if t > 0 else 0, leader_xy))
            progress.update(t)
        time.sleep(min(0.05, timing.control_dt_s / timing.rtf))
    link.pub_grant.put(encode_json(_stop_grant_at(mission)))
    return min(max(t, 0.0), timing.duration_s)


def _stop_grant_at(mission: Mission) -> Grant:
    n = mission.timing.n_ticks
    return Grant(window=-1, tick_start=n, tick_end=n, stop=True)


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim mission`."""
    stop = StopFlag(exit_after_s=STOP_DEADLINE_S, role="mission")
    mission, keys = service_mission(args)
    session = open_session("client", connect=args.connect, config_file=args.zenoh_config)
    link = MissionLink(session, keys, mission)
    progress = Progress(mission.timing.duration_s, enabled=getattr(args, "progress", False))
    book = MissionBook(mission, link, clock=time.time)
    try:
        link.wait_for_everyone(stop)
        book.joined()
        started = time.monotonic()
        barrier = None
        if mission.timing.mode == "realtime":
            reached = run_realtime(link, stop, progress, book)
        else:
            barrier = run_lockstep(link, stop, progress, book)
        stepping = time.monotonic() - started
        if barrier is not None:
            if not stop.is_set:
                barrier.wait_for_finals(stop)
            else:
                barrier.collect_finals(FINALS_ON_STOP_S)
            reached = barrier.reached_s
        progress.done()
        # An interrupted run ends where it got to, as an in-process one does (`run_inproc`).
        book.end(interrupted=stop.is_set, stepping_s=stepping, t=reached if stop.is_set else None)
        if link.rejected:
            log("mission", f"dropped {link.rejected} malformed message(s)")
        # Zenoh's close can overtake messages still queued: let the last event and grant go first.
        time.sleep(CLOSE_LINGER_S)
    finally:
        link.close()
        session.close()
    return 0
