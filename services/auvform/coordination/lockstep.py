"""Deterministic lockstep time: the coordinator grants windows of control ticks.

Agents step through a granted window without waiting for the coordinator and synchronise with it
once per window. Inside a window the channel's conservative lookahead still holds (a frame sent
inside a lookahead window cannot be consumed inside it, see `auvform.comms.lookahead`): at each tick
where the lookahead ends (one tick after any transmission: about once a second with acoustic TDMA
slots, every tick with a perfect channel) an agent waits for exactly the frames the schedule says
were sent before it, and ingests them. So the coordinator's windows need only stop at time-triggered
inflection points (a command takes effect at its exact tick), at `timing.max_window_s` (reports for
progress and liveliness; `timing.place_check_s` while a place trigger waits for the leader's
position) and at the mission's end. When the schedule
cannot say which frames to expect (no TDMA and frames longer than a tick), the windows fall back to
the lookahead itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from auvform.comms.lookahead import WINDOW_LAG, schedule_predictable, window_end_tick
from auvform.comms.receiver import Receiver
from auvform.config.schema import Mission
from auvform.coordination.plan import MissionPlan
from auvform.messages import FormationCommand, Grant, WindowReport


class LockstepCoordinator:
    """Pure window arithmetic and formation bookkeeping of one lockstep run."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.plan = MissionPlan(mission)
        self.dt = mission.timing.control_dt_s
        self.n_ticks = mission.timing.n_ticks
        self.max_ticks = max(1, int(mission.timing.max_window_s / self.dt + 1e-9))
        self.place_ticks = max(1, int(mission.timing.place_check_s / self.dt + 1e-9))
        self.tdma = mission.tdma_schedule()
        # When the schedule tells every receiver which frames to expect by when, agents keep the
        # lookahead themselves inside a window (see auvform.comms.lookahead): windows can be long.
        self.frame_sync = schedule_predictable(mission.channel, self.tdma, self.dt)
        self.window = 0
        self.tick = 0
        self.granted_until = 0  # the end of the last window granted: where the next one starts
        self.active: list[str] = list(mission.ids)
        self.frames_sent: dict[int, int] = {mission.address(v): 0 for v in mission.ids}
        self._dropped_pending: list[str] = []
        self._commands_pending: list[FormationCommand] = []
        self.leader_xy: tuple[float, float] | None = None

    def _window_end(self, tick_start: int) -> int:
        cap = min(self.max_ticks, self.place_ticks) if self.plan.place_triggers_pending else self.max_ticks
        if self.frame_sync:
            end = tick_start + cap
        else:
            end = window_end_tick(tick_start, self.dt, self.mission.channel, self.tdma, cap)
        trigger = self.plan.next_time_trigger_tick(tick_start)
        if trigger is not None:
            end = min(end, trigger)
        return min(max(end, tick_start + 1), self.n_ticks)

    def _grant(self, commands: list[FormationCommand]) -> Grant:
        if self.tick >= self.n_ticks:
            return Grant(window=self.window, tick_start=self.tick, tick_end=self.tick,
                         frames_sent=dict(self.frames_sent), stop=True)
        dropped, self._dropped_pending = self._dropped_pending, []
        extra, self._commands_pending = self._commands_pending, []
        self.granted_until = self._window_end(self.tick)
        return Grant(window=self.window, tick_start=self.tick, tick_end=self.granted_until,
                     frames_sent=dict(self.frames_sent), commands=[*extra, *commands], dropped=dropped)

    def reports_needed(self, grant: Grant) -> dict[str, int]:
        """What the grant after `grant` waits for: the window each active agent must have reported.

        With frame sync agents keep the channel's lookahead among themselves, so the coordinator
        lets them run WINDOW_LAG windows apart: it needs everyone's report of the window that far
        before `grant` (an agent begins a window by taking the frames sent before that one began,
        which are then all out), and the leader's report of `grant` itself while a place trigger is
        pending (it fires on the leader's position at the window's end). Without frame sync, and
        before the run's end, it needs everyone's report of `grant`.
        """
        full = not self.frame_sync or grant.tick_end >= self.n_ticks
        need = {vid: grant.window if full else grant.window - WINDOW_LAG for vid in self.active}
        leader = self.mission.leader.id
        if leader in need and self.plan.place_triggers_pending:
            need[leader] = grant.window
        return {vid: w for vid, w in need.items() if w >= 0}

    def first_grant(self) -> Grant:
        """Window 0, carrying every follower's initial formation."""
        return self._grant(self.plan.initial_commands() + self.plan.due(0, None))

    def next_grant(self, previous: Grant, reports: Mapping[str, WindowReport]) -> Grant:
        """The window after `previous`, given the reports of `previous` that `reports_needed` asked
        for (others may be there too; with frame sync their counts of frames sent are not used)."""
        for vid, rep in reports.items():
            self.frames_sent[self.mission.address(vid)] = rep.frames_sent
            if vid == self.mission.leader.id:
                self.leader_xy = (rep.x, rep.y)
        self.window = previous.window + 1
        self.tick = previous.tick_end
        return self._grant(self.plan.due(self.tick, self.leader_xy))

    @property
    def loss_time(self) -> float:
        """The simulation time from which an agent dropped now is gone: the next window's start
        (agents may already be anywhere in the windows granted so far)."""
        return self.granted_until * self.dt

    def drop(self, vehicle_id: str) -> list[FormationCommand]:
        """Remove a lost agent from the barrier; returns the fallback commands this causes, which
        are also sent with the next grant and are stamped with its start (`loss_time`)."""
        if vehicle_id not in self.active:
            return []
        self.active.remove(vehicle_id)
        self._dropped_pending.append(vehicle_id)
        commands = self.plan.on_vehicle_lost(vehicle_id, self.loss_time)
        self._commands_pending.extend(commands)
        return commands


class FrameHolding:
    """Whether one lockstep agent holds the frames it sends in a window to the window's end.

    Holding is always safe (`transport.zenoh_medium`: a medium publishes what it holds before its
    agent blocks); this decides when it is also fast. A window's frames are held when no other
    receiver can take them inside the window (`Receiver.takes_inside_window`, with who follows whom
    as the grants' commands say and the mission's USBL sources): they are then taken only as a later
    window begins, and they are out by then, since every agent publishes what it holds before it
    reports a window done. With `when_not_waiting`, they are also held when the agent's own receiver
    takes nothing inside the window (a leader under `ScheduledHearing`): such an agent runs its
    window through without waiting for anyone, and its frames come at the window's end, one window
    before its followers would otherwise have had to be in step with it.

    What an agent knows of the others' leaders is as of its own window; one that is a window ahead
    may already follow someone else. That costs at most a wait for the end of a window, never a
    result.
    """

    def __init__(self, mission: Mission, vehicle_id: str, receiver: Receiver, *,
                 when_not_waiting: bool = True) -> None:
        self.address = mission.address(vehicle_id)
        self.receiver = receiver
        self.when_not_waiting = when_not_waiting
        self._addresses = {v: mission.address(v) for v in mission.ids}
        self._others = [v for v in mission.ids if v != vehicle_id]
        self._leader = {v.id: self._addresses.get(v.leader or "", -1) for v in mission.vehicles}
        self._also_heard = {v.id: _usbl_source(mission, v.id) for v in mission.vehicles}
        self._gone: set[str] = set()

    def apply(self, commands: Sequence[FormationCommand], dropped: Sequence[str]) -> None:
        """A grant's commands (for every follower) and the vehicles it says are gone."""
        for cmd in commands:
            if cmd.leader is not None and cmd.follower in self._leader:
                self._leader[cmd.follower] = self._addresses.get(cmd.leader, -1)
        self._gone.update(dropped)

    def hold(self) -> bool:
        """Whether to hold the frames of the window about to start."""
        rx = self.receiver
        me = self.address
        if not any(rx.takes_inside_window(me, self._leader[v], self._also_heard[v])
                   for v in self._others if v not in self._gone):
            return True
        return self.when_not_waiting and not any(
            rx.takes_inside_window(a, rx.leader, rx.also_heard) for a in rx.senders)


def _usbl_source(mission: Mission, vehicle_id: str) -> int:
    """The address of the vehicle whose frames give `vehicle_id` USBL fixes (-1: none), heard like
    its leader (`Receiver.observe`)."""
    usbl = mission.vehicle(vehicle_id).navigation.fixes.usbl
    if usbl is None or usbl.from_station:
        return -1
    return mission.address(usbl.source)
