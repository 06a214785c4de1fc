"""One AUV as the co-simulation runs it: its vehicle model, its trajectory planner and its modem.

The agent knows nothing of processes or Zenoh: a transport hands it the frames heard on the medium
and the formation commands, asks it to advance through a range of control ticks, and collects the
frames it transmits and its telemetry. The in-process runner and the Zenoh agent process drive the
same class, which is what makes their results identical.

Order of one control tick at time t_k (documented because results depend on it):
1. read the vehicle's pose at t_k;
2. hear what the tick needs (see below), then the modem resolves frames due by t_k (sent strictly
   before t_k); frames from the current leader go to the follower controller;
3. guidance (leader) or the formation controller (follower) computes the autopilot command;
4. if the modem's TDMA slot (or, without TDMA, every tick) is due, it broadcasts the pose of t_k;
5. the command is applied and the vehicle is stepped to t_k+1; the truth row for t_k is recorded.

What a tick needs to hear (lockstep with a predictable schedule, `advance(..., medium)`): the
controller consumes only its leader's frames, so at every tick the agent first takes every frame its
leader sent before t_k. Other senders matter only for collisions with a leader frame, so only at a
tick where a leader frame is due does it also take everyone else's frames sent before t_k. Frames
of the others that are due at other ticks are resolved later, at the next such point or window
start, with the same outcome and the same event times (the modem decides from reception intervals,
not from when it is asked). So a leader never waits inside a window and a follower waits only for
its leader, plus about once per TDMA cycle for the rest: agents run in parallel instead of meeting
at every slot. A frame is ingested with the receiver's position one tick after it was sent, however
late it is taken, so when a frame is taken changes nothing in the result.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Protocol

import numpy as np

from auvform.comms.lookahead import SentCounter, frames_sent_before, schedule_predictable
from auvform.comms.modem import Delivery, Modem
from auvform.comms.tdma import TdmaSchedule
from auvform.comms.timebase import TIME_EPS_S, tick_at_or_after
from auvform.config.schema import Mission
from auvform.messages import (
    CONTROLLER_DTYPE,
    TRUTH_DTYPE,
    AcousticFrame,
    BatchKind,
    FormationCommand,
    MessageError,
    WindowReport,
)
from auvform.onboard import factory
from auvform.state import Pose

REALTIME_LATE_BOUND_S = 2.0
# With a predictable schedule, agents may run this many lockstep windows apart: an agent starts a
# window by taking the frames sent before the window this many back began (the coordinator,
# `coordination.lockstep`, grants a window once everyone has reported that far).
WINDOW_LAG = 1
# How far back a realtime agent keeps its own positions (frames older than this use the oldest).
REALTIME_TRACK_TICKS = 100


class Vehicle(Protocol):
    """What the agent needs of a vehicle model (auvform.vehicle.FmuVehicle provides it)."""

    def set_inputs(self, *values: float) -> None: ...
    def step(self, dt: float) -> None: ...
    def state_tuple(self) -> tuple[float, ...]: ...
    def pose(self) -> Pose: ...


class Medium(Protocol):
    """Where an agent takes the frames other modems sent (the Zenoh link, or the in-process store)."""

    def frames(self, address: int, start: int, stop: int) -> Sequence[AcousticFrame] | None:
        """The frames `start` to `stop - 1` (in send order) of the modem `address`, decoded and
        checked (a transport drops malformed payloads before counting).

        None if they are not all there yet and the caller should come back (in-process runs);
        a transport that waits instead may return fewer when the sender is gone.
        """
        ...


class _Track:
    """The vehicle's own recent positions by control tick, for ingesting frames taken late."""

    def __init__(self) -> None:
        self._first = 0
        self._rows: list[tuple[float, ...]] = []

    def record(self, tick: int, state: tuple[float, ...]) -> None:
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
        n = min(tick - self._first, len(self._rows) - 1)
        if n > 0:
            del self._rows[:n]
            self._first += n


def make_tdma(mission: Mission) -> TdmaSchedule | None:
    """The mission's TDMA schedule over modem addresses (None: every vehicle sends every tick)."""
    tdma = mission.channel.tdma
    if tdma is None:
        return None
    order = tdma.order or mission.ids
    return TdmaSchedule([mission.address(v) for v in order], tdma.slot_s, tdma.guard_s)


class Agent:
    """One vehicle's onboard software, advanced tick by tick in simulation time."""

    def __init__(self, mission: Mission, vehicle_id: str, vehicle: Vehicle) -> None:
        self.mission = mission
        self.spec = mission.vehicle(vehicle_id)
        self.id = vehicle_id
        self.address = mission.address(vehicle_id)
        self.vehicle = vehicle
        self.dt = mission.timing.control_dt_s
        # In realtime, frames can reach the process after they were due: deliver them late, or drop
        # them as LATE when they are too stale to be worth using.
        late_bound = REALTIME_LATE_BOUND_S if mission.timing.mode == "realtime" else None
        self.modem = Modem(self.address, list(range(len(mission.vehicles))), mission.channel,
                           seed=mission.seed, tdma=make_tdma(mission), late_bound_s=late_bound)
        self.tick = 0
        self.frames_sent = 0
        self.rejected_frames = 0
        self._truth: list[tuple[float, ...]] = []
        self._controller_rows: list[tuple[float, ...]] = []
        self.guidance = None
        self.controller = None
        self.leader_address = -1
        if self.spec.role == "leader":
            self.guidance = factory.make_guidance(mission, self.spec,
                                                  factory.make_trajectory(mission.leader_trajectory))
        else:
            self.controller = factory.make_follower(mission, self.spec)
            self.leader_address = mission.address(self.spec.leader)
        self._last_pose = vehicle.pose()
        self._track = _Track()
        self._track.record(0, vehicle.state_tuple())
        self._others = [mission.address(v) for v in mission.ids if v != vehicle_id]
        self._tdma = make_tdma(mission)
        # Whether the schedule tells which frames each sender has sent by when (lookahead module):
        # then ticks take frames as they need them, else the coordinator's windows bound the lookahead.
        self.frame_sync = schedule_predictable(mission.channel, self._tdma, self.dt)
        self._window_starts = [0] * WINDOW_LAG  # starts of the last WINDOW_LAG windows, oldest first
        self._counters = {a: SentCounter(a, self.dt, self._tdma) for a in self._others}
        self._heard = dict.fromkeys(self._others, 0)  # frames taken so far, per sender
        self._heard_all_tick = 0  # every frame sent before this tick has been taken
        self._collisions_possible = self.modem.params.airtime_s > 0.0
        self._leader_due: list[float] = []  # delivery times of leader frames taken, not yet resolved
        # Reference mode for tests: take every sender's frames at every tick (the simple schedule the
        # lazy one must reproduce).
        self.hear_everything = False

    # -- inputs from the transport ---------------------------------------------------------------

    def apply(self, command: FormationCommand) -> None:
        """Take a formation change addressed to this vehicle (others are ignored)."""
        if command.follower != self.id or self.controller is None:
            return
        self.controller.set_formation(factory.formation_params(command.l_d, command.alpha_d,
                                                               command.depth_offset))
        if command.leader is not None:
            address = self.mission.address(command.leader)
            if address != self.leader_address:
                self.leader_address = address
                self.controller.reset_leader()
                if self._collisions_possible:
                    self._leader_due = self.modem.pending_from(address)

    def hear(self, frames: Iterable[AcousticFrame]) -> None:
        """Frames heard on the medium since the last call, each sender's in seq order."""
        for frame in frames:
            self._ingest(frame)
        self._track.forget_before(self.tick - REALTIME_TRACK_TICKS)

    def _ingest(self, frame: AcousticFrame) -> None:
        # The receiver's position one tick after the frame was sent: what it was when lockstep took
        # frames eagerly, and the same whenever the frame is actually taken.
        pos = self._track.at(min(round(frame.t_tx / self.dt) + 1, self.tick))
        try:
            delivery = self.modem.ingest_frame(frame, self.tick * self.dt, pos[0], pos[1], pos[2])
        except MessageError:  # a sender the mission does not have
            self.rejected_frames += 1
            return
        if delivery is not None and frame.sender == self.leader_address and self._collisions_possible:
            self._leader_due.append(delivery)

    def begin_window(self, tick_start: int, frames_sent: Mapping[int, int], medium: Medium) -> bool:
        """At the start of a lockstep window: take the frames that must be in by now.

        With a predictable schedule, every frame sent before the start of the window WINDOW_LAG back
        (what the schedule says; agents may run that far apart); otherwise
        every frame the senders had sent by this window's start (`frames_sent`, by address, from the
        coordinator). False if the medium does not hold them all yet (cannot happen in-process).
        """
        if self.frame_sync:
            target = self._window_starts.pop(0)
            self._window_starts.append(tick_start)
            counts = {a: frames_sent_before(target, a, self.dt, self._tdma) for a in self._others}
            return self._catch_up(counts, target, medium)
        return self._catch_up(frames_sent, tick_start, medium)

    def finish(self, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """At the end of the run: take the frames still unheard and resolve those due by the last tick,
        as taking every frame at every tick would have (their events belong in the log)."""
        if self.tick == 0:
            return
        if self.frame_sync:
            frames_sent = {a: frames_sent_before(self.tick, a, self.dt, self._tdma) for a in self._others}
        if self._catch_up(frames_sent, self.tick, medium):
            self.modem.deliver_due((self.tick - 1) * self.dt)

    def _catch_up(self, frames_sent: Mapping[int, int], tick: int, medium: Medium) -> bool:
        """Take every frame counted in `frames_sent`, which are all the frames sent before `tick`."""
        for address in self._others:
            want = frames_sent.get(address, 0)
            have = self._heard[address]
            if want > have and not self._take(address, have, want, medium):
                return False
        self._heard_all_tick = max(self._heard_all_tick, tick)
        self._track.forget_before(self._heard_all_tick)
        return True

    def _take(self, address: int, have: int, want: int, medium: Medium) -> bool:
        frames = medium.frames(address, have, want)
        if frames is None:
            return False
        for frame in frames:
            self._ingest(frame)
        self._heard[address] = have + len(frames)
        return True

    def _hear_for_tick(self, k: int, medium: Medium) -> bool:
        """Take what tick `k` needs (see the module docstring); False if the medium must be asked again."""
        if self.hear_everything:
            return self._take_all_before(k, medium)
        leader = self.leader_address
        if leader >= 0 and not self._take_sent_before(leader, k, medium):
            return False
        leader_frame_due = self._leader_due and min(self._leader_due) <= k * self.dt + TIME_EPS_S
        if leader_frame_due and self._heard_all_tick < k:
            return self._take_all_before(k, medium)
        return True

    def _take_sent_before(self, address: int, k: int, medium: Medium) -> bool:
        have, want = self._heard[address], self._counters[address].before(k)
        return have >= want or self._take(address, have, want, medium)

    def _take_all_before(self, k: int, medium: Medium) -> bool:
        for address in self._others:
            if not self._take_sent_before(address, k, medium):
                return False
        self._heard_all_tick = k
        return True

    # -- stepping ----------------------------------------------------------------------------------

    def advance(self, tick_end: int, send: Callable[[bytes], None], medium: Medium | None = None) -> bool:
        """Run control ticks from the current tick up to (not including) `tick_end`.

        Without `medium`, the caller has already handed over (`hear`) every frame the window needs
        (lookahead-bounded windows, realtime). With it, each tick takes what it needs from the medium
        (module docstring); if the medium says to come back, stepping stops before that tick and
        False is returned. True once `tick_end` is reached.
        """
        dt = self.dt
        vehicle = self.vehicle
        modem = self.modem
        controller = self.controller
        truth = self._truth
        rows = self._controller_rows
        track = self._track
        for k in range(self.tick, tick_end):
            t = k * dt
            st = vehicle.state_tuple()  # x y z phi theta psi u v w p q r rudder stern rpm
            track.record(k, st)
            if medium is None:
                deliveries = modem.deliver_due(t)
            else:
                self.tick = k
                if not self._hear_for_tick(k, medium):
                    self._last_pose = vehicle.pose()
                    return False
                deliveries = modem.deliver_due(t, self._heard_all_tick * dt)
                if self._leader_due:
                    self._leader_due = [d for d in self._leader_due if d > t + TIME_EPS_S]
            pose = Pose(t, st[0], st[1], st[2], st[5], st[3], st[4])
            for delivery in deliveries:
                if (controller is not None and delivery.frame.sender == self.leader_address
                        and (medium is None or self._resolution_tick(delivery) == k)):
                    controller.observe_leader(delivery.frame.pose())
            if controller is not None:
                out = controller.step(pose, t)
                cmd = out.command
                rows.append(out.internals.as_tuple(self.leader_address))
            else:
                cmd = self.guidance.command(pose, t)
            if modem.tx_due(t - dt, t):
                send(modem.transmit(pose, t))
                self.frames_sent += 1
            truth.append((t, *st, *cmd))  # cmd is (u_ref, r_ref, z_ref)
            vehicle.set_inputs(*cmd)
            vehicle.step(dt)
        self.tick = max(self.tick, tick_end)
        self._last_pose = vehicle.pose()
        track.record(self.tick, vehicle.state_tuple())
        return True

    def _resolution_tick(self, delivery: Delivery) -> int:
        """The tick at which taking every frame at every tick resolves `delivery`: the first one it
        is due at and was sent before. A frame of a sender that was not the leader then, resolved
        lazily after a leader change, must not reach the controller."""
        sent = round(delivery.frame.t_tx / self.dt)
        return max(tick_at_or_after(delivery.t_delivery, self.dt), sent + 1)

    def report(self, window: int) -> WindowReport:
        """This agent's end-of-window report for the lockstep coordinator."""
        p = self._last_pose
        return WindowReport(window=window, vehicle=self.id, tick=self.tick, frames_sent=self.frames_sent,
                            x=p.x, y=p.y, z=p.z, psi=p.psi)

    # -- telemetry ---------------------------------------------------------------------------------

    def pending_telemetry(self) -> int:
        """Rows of ground truth waiting to be flushed."""
        return len(self._truth)

    def take_telemetry(self) -> list[tuple[int, np.ndarray]]:
        """Telemetry since the last call as (BatchKind, rows) pairs; empty kinds are left out."""
        out: list[tuple[int, np.ndarray]] = []
        if self._truth:
            out.append((BatchKind.TRUTH, np.array(self._truth, dtype=TRUTH_DTYPE)))
            self._truth.clear()
        if self._controller_rows:
            out.append((BatchKind.CONTROLLER, np.array(self._controller_rows, dtype=CONTROLLER_DTYPE)))
            self._controller_rows.clear()
        events = self.modem.drain_events()
        if len(events):
            out.append((BatchKind.MODEM, events))
        return out

