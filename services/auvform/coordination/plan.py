"""The formation controller of the paper's architecture (figure 1): active only at inflection points.

`MissionPlan` turns the mission's inflection points (and vehicle losses, for fallback leaders) into
`FormationCommand`s. It is pure: the mission service and the in-process runner both drive it with
simulation time and the leader's pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from auvform.config.schema import InflectionPoint, Mission
from auvform.control.shapes import shape_slots
from auvform.messages import FormationCommand


@dataclass
class _Holding:
    leader: str
    l_d: float
    alpha_d: float
    depth_offset: float


class MissionPlan:
    """Tracks the formation each follower holds and decides when it changes."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.dt = mission.timing.control_dt_s
        self._holding: dict[str, _Holding] = {}
        for f in mission.followers:
            assert f.formation is not None and f.leader is not None
            self._holding[f.id] = _Holding(f.leader, f.formation.l_d, f.formation.alpha_d,
                                           f.formation.depth_offset)
        self._pending = list(enumerate(mission.inflection_points))
        self._lost: set[str] = set()

    def tick_of(self, t: float) -> int:
        """The control tick at which a time `t` takes effect (the first tick at or after it)."""
        return math.ceil(t / self.dt - 1e-9)

    def initial_commands(self) -> list[FormationCommand]:
        """The formation every follower starts with, as commands at t = 0 (so the log holds it)."""
        return [self._command(fid, 0.0, "initial") for fid in self._holding]

    def next_time_trigger_tick(self, after_tick: int) -> int | None:
        """The first tick > after_tick at which a time-triggered inflection point fires."""
        ticks = [self.tick_of(ip.at.t) for _, ip in self._pending if ip.at.t is not None]
        later = [k for k in ticks if k > after_tick]
        return min(later) if later else None

    @property
    def place_triggers_pending(self) -> bool:
        """Whether an inflection point still waits for the leader to reach a place."""
        return any(ip.at.t is None for _, ip in self._pending)

    def due(self, tick: int, leader_xy: tuple[float, float] | None) -> list[FormationCommand]:
        """Commands of the inflection points that fire at `tick` (time reached, or the leader's last
        known position within the trigger radius of its point)."""
        t = tick * self.dt
        fired: list[tuple[int, InflectionPoint]] = []
        for i, ip in list(self._pending):
            at = ip.at
            if at.t is not None:
                hit = self.tick_of(at.t) <= tick
            else:
                assert at.x is not None and at.y is not None  # a place trigger has both (the schema)
                hit = (leader_xy is not None
                       and math.hypot(leader_xy[0] - at.x, leader_xy[1] - at.y) <= at.radius)
            if hit:
                fired.append((i, ip))
                self._pending.remove((i, ip))
        commands: list[FormationCommand] = []
        for i, ip in fired:
            commands.extend(self._apply(ip, t, ip.label or f"inflection {i}"))
        return commands

    def on_vehicle_lost(self, vehicle_id: str, t: float) -> list[FormationCommand]:
        """A vehicle is gone: followers of it switch to their fallback leader, if the mission names one."""
        self._lost.add(vehicle_id)
        commands = []
        for f in self.mission.followers:
            h = self._holding.get(f.id)
            if h is None or f.id in self._lost or h.leader != vehicle_id:
                continue
            if f.fallback_leader is not None and f.fallback_leader not in self._lost:
                h.leader = f.fallback_leader
                commands.append(self._command(f.id, t, f"fallback: {vehicle_id} lost"))
        return commands

    def _apply(self, ip: InflectionPoint, t: float, label: str) -> list[FormationCommand]:
        changed: list[str] = []
        if ip.shape is not None:
            fleet_leader = self.mission.leader.id
            active = [f.id for f in self.mission.followers if f.id not in self._lost]
            for fid, slot in zip(active, shape_slots(ip.shape, len(active), ip.spacing), strict=True):
                h = self._holding[fid]
                if fleet_leader not in self._lost:  # else keep the fallback leader they follow now
                    h.leader = fleet_leader
                h.l_d, h.alpha_d, h.depth_offset = slot.l_d, slot.alpha_d, slot.depth_offset
                changed.append(fid)
        for fid, spec in ip.formations.items():
            h = self._holding[fid]
            h.l_d, h.alpha_d, h.depth_offset = spec.l_d, spec.alpha_d, spec.depth_offset
            changed.append(fid)
        for fid, lid in ip.leaders.items():
            self._holding[fid].leader = lid
            changed.append(fid)
        unique = list(dict.fromkeys(changed))
        return [self._command(fid, t, label) for fid in unique if fid not in self._lost]

    def _command(self, fid: str, t: float, label: str) -> FormationCommand:
        h = self._holding[fid]
        return FormationCommand(t=t, follower=fid, l_d=h.l_d, alpha_d=h.alpha_d,
                                depth_offset=h.depth_offset, leader=h.leader, label=label)
