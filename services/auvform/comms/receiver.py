"""One vehicle's acoustic receiver: which frames it takes from the medium, when, and what they become.

The receiver owns the vehicle's modem, the count of frames taken from each sender, the vehicle's own
recent positions and the frame-taking policy (a `Hearing` strategy). An agent asks it, once per
control tick, for the leader frames its controller should see at that tick; the receiver takes from
the medium what the tick needs, hands the frames to the modem with the receiver's position, lets the
modem resolve what is due and returns the deliveries. When the medium does not hold a frame the tick
needs yet, it answers None: the agent comes back later (in-process runs) or the medium waits (Zenoh).

The modem's precondition (`Modem.deliver_due`): every frame that could still change the outcome of
a due frame has been ingested. Which frames those are, and so which the receiver must take, is the
strategy's business:

* `ScheduledHearing` (lockstep with a predictable schedule, `lookahead.schedule_predictable`): the
  controller consumes only its leader's frames, so at every tick it takes every frame the leader sent
  before that tick. The other senders matter only for collisions with a leader frame, so only at a
  tick where a leader frame is due does it take everyone else's frames sent before the tick. Frames
  of the others due at other ticks are resolved later, at the next such point or window start, with
  the same outcome and event times (the modem decides from reception intervals, not from when it is
  asked). So a leader never waits inside a window, and a follower waits for its leader, plus about
  once per TDMA cycle for the rest.
* `GrantedHearing` (lockstep without one): at each window start, every frame the coordinator
  counted as sent before it; inside the window nothing (the window is the lookahead itself).
* `ArrivalHearing` (realtime): whatever has arrived, at every tick.

A frame is ingested with the receiver's position one tick after the frame was sent, however late it
is taken, so when a frame is taken changes nothing in the result: this is what makes the lazy policy
equal to taking every frame at every tick (the reference the tests compare it with).

An `observe`r (the vehicle's navigation, when it is modelled) sees every frame the receiver takes
and every delivery the modem resolves, of every sender. It may name one more sender that is heard
like the leader (its frames are taken at every tick, so that they are resolved at the tick they are
due however lazily the others are taken): a vehicle that sends this one USBL fixes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol, cast

from auvform.comms.lookahead import WINDOW_LAG, SentCounter, frames_sent_before
from auvform.comms.modem import Delivery, Modem
from auvform.comms.tdma import TdmaSchedule
from auvform.comms.timebase import TIME_EPS_S, tick_at_or_after
from auvform.messages import AcousticFrame, MessageError

# How far back a realtime receiver keeps its own positions (frames older than this use the oldest).
REALTIME_TRACK_TICKS = 100


class Medium(Protocol):
    """Where a lockstep receiver takes the frames other modems sent (the Zenoh link, the in-process store)."""

    def frames(self, address: int, start: int, stop: int) -> Sequence[AcousticFrame] | None:
        """The frames `start` to `stop - 1` (in send order) of the modem `address`, decoded and
        checked (a transport drops malformed payloads before counting).

        None if they are not all there yet and the caller should come back (in-process runs);
        a transport that waits instead may return fewer when the sender is gone.
        """
        ...


class LiveMedium(Protocol):
    """Where a realtime receiver takes the frames that have reached its process."""

    def take_arrived(self) -> Sequence[AcousticFrame]:
        """Every frame that arrived since the last call, each sender's in send order."""
        ...


class PositionTrack:
    """The vehicle's own recent states by control tick, for ingesting frames taken late."""

    def __init__(self) -> None:
        self._first = 0
        self._rows: list[tuple[float, ...]] = []

    def record(self, tick: int, state: tuple[float, ...]) -> None:
        """The state at `tick` (ticks are recorded in order; recording a tick again replaces it)."""
        i = tick - self._first
        if i == len(self._rows):
            self._rows.append(state)
        elif 0 <= i < len(self._rows):
            self._rows[i] = state
        else:  # a gap (never in normal stepping): start over from here
            self._first, self._rows = tick, [state]

    def at(self, tick: int) -> tuple[float, ...]:
        """The state at `tick`, clamped to the ticks still held."""
        i = min(max(tick - self._first, 0), len(self._rows) - 1)
        return self._rows[i]

    def forget_before(self, tick: int) -> None:
        """Drop the states before `tick` (the last one is always kept)."""
        n = min(tick - self._first, len(self._rows) - 1)
        if n > 0:
            del self._rows[:n]
            self._first += n


class FrameObserver(Protocol):
    """Sees what a receiver hears (`Receiver.observe`)."""

    def heard(self, frame: AcousticFrame, own_x: float, own_y: float, own_z: float) -> None: ...
    def delivered(self, frame: AcousticFrame, t_delivery: float) -> None: ...


class Hearing(Protocol):
    """A frame-taking policy of a `Receiver` (see the module docstring)."""

    tracks_leader_frames: bool  # whether the receiver must note when taken leader frames fall due
    takes_inside_windows: bool  # whether it takes frames at ticks inside a window, not only at its start

    def begin_window(self, rx: Receiver, tick_start: int, frames_sent: Mapping[int, int],
                     medium: Medium) -> bool: ...
    def deliveries(self, rx: Receiver, k: int, medium: Medium | LiveMedium) -> list[Delivery] | None: ...
    def finish(self, rx: Receiver, frames_sent: Mapping[int, int], medium: Medium) -> None: ...


class Receiver:
    """The receiving side of one vehicle's acoustic link (module docstring).

    `modem` is the vehicle's modem (it also transmits: half-duplex needs both sides), `senders` the
    other modems' addresses, `dt` the control period and `hearing` the frame-taking policy.
    """

    def __init__(self, modem: Modem, senders: Sequence[int], dt: float, hearing: Hearing) -> None:
        self.modem = modem
        self.senders = list(senders)
        self.dt = dt
        self.hearing = hearing
        self.leader = -1  # the address whose deliveries reach the controller
        self.rejected_frames = 0
        self.track = PositionTrack()
        self.tick = 0  # the last tick whose position was recorded
        self.heard = dict.fromkeys(self.senders, 0)  # frames taken so far, per sender
        self.heard_all_tick = 0  # every frame sent before this tick has been taken
        # Delivery times of leader frames taken but not resolved yet: only a policy that takes the
        # others' frames lazily needs them, and only when frames take airtime (collisions).
        self._note_leader = hearing.tracks_leader_frames and modem.params.airtime_s > 0.0
        self.leader_due: list[float] = []
        self.observer: FrameObserver | None = None
        self.also_heard = -1  # another address heard like the leader (-1: none)

    def follow(self, address: int) -> None:
        """From now on deliveries of `address` (-1: nobody) reach the controller."""
        if address == self.leader:
            return
        self.leader = address
        if self._note_leader:
            self.leader_due = self.modem.pending_from(address)
            if self.also_heard >= 0 and self.also_heard != address:
                self.leader_due += self.modem.pending_from(self.also_heard)

    def takes_inside_window(self, sender: int, leader: int, also_heard: int = -1) -> bool:
        """Whether a lockstep receiver of this run that follows `leader` and hears `also_heard` like
        it (-1: none) may take frames of `sender` at a tick inside a window, not only as a window
        begins (every receiver of a run has this one's policy and channel).

        `ScheduledHearing` takes its leader's and the also-heard sender's frames at every tick and,
        when frames take airtime, everyone's at a tick where one of those is due (collisions), and
        nothing inside a window without either; `GrantedHearing` takes frames only as a window begins.
        """
        if not self.hearing.takes_inside_windows or (leader < 0 and also_heard < 0):
            return False
        return self._note_leader or sender in (leader, also_heard)

    def observe(self, observer: FrameObserver, also_heard: int = -1) -> None:
        """From now on `observer` sees every frame taken and every delivery; `also_heard` (-1: none)
        is heard like the leader (module docstring). Call before anything is heard."""
        self.observer = observer
        self.also_heard = also_heard

    def record_position(self, tick: int, state: tuple[float, ...]) -> None:
        """The vehicle's state at `tick` (x y z first), before anything is heard at that tick."""
        self.track.record(tick, state)
        self.tick = tick

    def deliveries(self, k: int, state: tuple[float, ...],
                   medium: Medium | LiveMedium) -> list[Delivery] | None:
        """The leader frames the controller sees at tick `k`, the vehicle being in `state`.

        None: the medium does not hold a frame this tick needs yet; ask again.
        """
        self.track.record(k, state)
        self.tick = k
        return self.hearing.deliveries(self, k, medium)

    def begin_window(self, tick_start: int, frames_sent: Mapping[int, int], medium: Medium) -> bool:
        """At the start of a lockstep window: take the frames that must be in by now (False: the
        medium does not hold them all yet). `frames_sent` is the coordinator's count per address."""
        return self.hearing.begin_window(self, tick_start, frames_sent, medium)

    def finish(self, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """At the end of a lockstep run: take the frames still unheard and resolve those due by the
        last tick, as taking every frame at every tick would have (their events belong in the log)."""
        if self.tick > 0:
            self.hearing.finish(self, frames_sent, medium)

    # -- primitives of the policies ------------------------------------------------------------------

    def ingest(self, frame: AcousticFrame) -> None:
        """Hand one frame to the modem, with the receiver's position one tick after it was sent."""
        track = self.track  # PositionTrack.at, inlined: every frame heard comes through here
        rows = track._rows
        pos = rows[min(max(min(round(frame.t_tx / self.dt) + 1, self.tick) - track._first, 0), len(rows) - 1)]
        try:
            delivery = self.modem.ingest_frame(frame, self.tick * self.dt, pos[0], pos[1], pos[2])
        except MessageError:  # a sender the mission does not have
            self.rejected_frames += 1
            return
        if delivery is None:
            return
        if self.observer is not None:
            self.observer.heard(frame, pos[0], pos[1], pos[2])
        if self._note_leader and (frame.sender == self.leader or frame.sender == self.also_heard):
            self.leader_due.append(delivery)

    def resolve_due(self, now: float, heard_until: float | None = None) -> list[Delivery]:
        """`Modem.deliver_due`, with the observer told of every delivery."""
        out = self.modem.deliver_due(now, heard_until)
        if self.observer is not None:
            for d in out:
                self.observer.delivered(d.frame, d.t_delivery)
        return out

    def take(self, address: int, want: int, medium: Medium) -> bool:
        """Take the frames of `address` up to number `want` (exclusive); False if not all there yet."""
        have = self.heard[address]
        if want <= have:
            return True
        frames = medium.frames(address, have, want)
        if frames is None:
            return False
        ingest = self.ingest
        for frame in frames:
            ingest(frame)
        self.heard[address] = have + len(frames)
        return True

    def catch_up(self, frames_sent: Mapping[int, int], tick: int, medium: Medium) -> bool:
        """Take every frame counted in `frames_sent`, which are all the frames sent before `tick`."""
        for address in self.senders:
            if not self.take(address, frames_sent.get(address, 0), medium):
                return False
        self.heard_all_tick = max(self.heard_all_tick, tick)
        self.track.forget_before(self.heard_all_tick)
        return True


class ScheduledHearing:
    """Lockstep with a predictable schedule: each tick takes the frames it needs, when it needs them.

    `WINDOW_LAG` windows may separate agents: a window starts by taking every frame sent before the
    window that many back began (the coordinator grants a window once everyone has reported that far).
    """

    tracks_leader_frames = True
    takes_inside_windows = True

    def __init__(self, senders: Sequence[int], dt: float, tdma: TdmaSchedule | None) -> None:
        self.dt = dt
        self.tdma = tdma
        self.counters = {a: SentCounter(a, dt, tdma) for a in senders}
        self._window_starts = [0] * WINDOW_LAG  # starts of the last WINDOW_LAG windows, oldest first

    def sent_before(self, rx: Receiver, tick: int) -> dict[int, int]:
        """What the schedule says each sender has sent before `tick`."""
        return {a: frames_sent_before(tick, a, self.dt, self.tdma) for a in rx.senders}

    def begin_window(self, rx: Receiver, tick_start: int, frames_sent: Mapping[int, int],
                     medium: Medium) -> bool:
        """Take every frame sent before the window WINDOW_LAG back (`frames_sent` is not needed)."""
        target = self._window_starts.pop(0)
        self._window_starts.append(tick_start)
        return rx.catch_up(self.sent_before(rx, target), target, medium)

    def take_all_before(self, rx: Receiver, k: int, medium: Medium) -> bool:
        """Take every sender's frames sent before tick `k`."""
        counters = self.counters
        for address in rx.senders:
            if not rx.take(address, counters[address].before(k), medium):
                return False
        rx.heard_all_tick = k
        return True

    def deliveries(self, rx: Receiver, k: int, medium: Medium | LiveMedium) -> list[Delivery] | None:
        """The leader's frames resolved at `k`, after taking what `k` needs."""
        medium = cast(Medium, medium)  # a lockstep receiver's
        leader = rx.leader
        if leader >= 0 and not rx.take(leader, self.counters[leader].before(k), medium):
            return None
        also = rx.also_heard
        if also >= 0 and also != leader and not rx.take(also, self.counters[also].before(k), medium):
            return None
        t = k * self.dt
        due = rx.leader_due
        if due and min(due) <= t + TIME_EPS_S and rx.heard_all_tick < k \
                and not self.take_all_before(rx, k, medium):
            return None
        return self.resolve(rx, k, t)

    def resolve(self, rx: Receiver, k: int, t: float) -> list[Delivery]:
        """Resolve what is due at tick `k` (time `t`); the leader's deliveries of that tick."""
        out = rx.resolve_due(t, rx.heard_all_tick * self.dt)
        if rx.leader_due:
            rx.leader_due = [d for d in rx.leader_due if d > t + TIME_EPS_S]
        if not out:  # most ticks
            return out
        leader = rx.leader
        # A frame resolved lazily, after its own tick (a sender that was not the leader then, before a
        # leader change), must not reach the controller: only what taking every frame at every tick
        # would have resolved at `k`.
        return [d for d in out if d.frame.sender == leader and self._resolution_tick(d) == k]

    def _resolution_tick(self, delivery: Delivery) -> int:
        """The tick at which taking every frame at every tick resolves `delivery`: the first one it
        is due at and was sent before."""
        sent = round(delivery.frame.t_tx / self.dt)
        return max(tick_at_or_after(delivery.t_delivery, self.dt), sent + 1)

    def finish(self, rx: Receiver, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """Take what the schedule says was sent before the last tick, resolve what is due by then."""
        if rx.catch_up(self.sent_before(rx, rx.tick), rx.tick, medium):
            rx.resolve_due((rx.tick - 1) * self.dt)


class GrantedHearing:
    """Lockstep without a predictable schedule: each window starts with the frames the coordinator
    counted as sent before it, and the windows are short enough that nothing else is needed."""

    tracks_leader_frames = False
    takes_inside_windows = False

    def __init__(self, dt: float) -> None:
        self.dt = dt

    def begin_window(self, rx: Receiver, tick_start: int, frames_sent: Mapping[int, int],
                     medium: Medium) -> bool:
        """Take every frame counted in the grant's `frames_sent`."""
        return rx.catch_up(frames_sent, tick_start, medium)

    def deliveries(self, rx: Receiver, k: int, medium: Medium | LiveMedium) -> list[Delivery]:
        """The leader's frames due at `k` (everything they could collide with is already in)."""
        leader = rx.leader
        return [d for d in rx.resolve_due(k * self.dt) if d.frame.sender == leader]

    def finish(self, rx: Receiver, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """Take the frames of the final count, resolve what is due by the last tick."""
        if rx.catch_up(frames_sent, rx.tick, medium):
            rx.resolve_due((rx.tick - 1) * self.dt)


class ArrivalHearing:
    """Realtime: whatever has reached the process, at every tick (the modem judges late frames)."""

    tracks_leader_frames = False
    takes_inside_windows = True  # every tick, whatever has come

    def __init__(self, dt: float) -> None:
        self.dt = dt

    def begin_window(self, rx: Receiver, tick_start: int, frames_sent: Mapping[int, int],
                     medium: Medium) -> bool:
        """Realtime has no windows."""
        raise TypeError("a realtime receiver has no lockstep windows")

    def deliveries(self, rx: Receiver, k: int, medium: Medium | LiveMedium) -> list[Delivery]:
        """Ingest what arrived, then the leader's frames due at `k`."""
        for frame in cast(LiveMedium, medium).take_arrived():  # a realtime receiver's
            rx.ingest(frame)
        rx.track.forget_before(k - REALTIME_TRACK_TICKS)
        leader = rx.leader
        return [d for d in rx.resolve_due(k * self.dt) if d.frame.sender == leader]

    def finish(self, rx: Receiver, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """Realtime ends where it ends: nothing left to resolve exactly."""
