"""One AUV as the co-simulation runs it: its vehicle model, its trajectory planner and its modem.

The agent knows nothing of processes or Zenoh: a transport hands it the frames heard on the medium
and the formation commands, asks it to advance through a range of control ticks, and collects the
frames it transmits and its telemetry. The in-process runner and the Zenoh agent process drive the
same class, which is what makes their results identical.

Order of one control tick at time t_k (documented because results depend on it):
1. read the vehicle's pose at t_k;
2. the modem resolves frames due by t_k (sent strictly before t_k); frames from the current leader
   go to the follower controller;
3. guidance (leader) or the formation controller (follower) computes the autopilot command;
4. if the modem's TDMA slot (or, without TDMA, every tick) is due, it broadcasts the pose of t_k;
5. the command is applied and the vehicle is stepped to t_k+1; the truth row for t_k is recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Protocol

import numpy as np

from auvform.comms.modem import Modem
from auvform.comms.tdma import TdmaSchedule
from auvform.config.schema import Mission
from auvform.messages import (
    CONTROLLER_DTYPE,
    TRUTH_DTYPE,
    BatchKind,
    FormationCommand,
    WindowReport,
)
from auvform.onboard import factory
from auvform.state import Pose

REALTIME_LATE_BOUND_S = 2.0


class Vehicle(Protocol):
    """What the agent needs of a vehicle model (auvform.vehicle.FmuVehicle provides it)."""

    def set_inputs(self, *values: float) -> None: ...
    def step(self, dt: float) -> None: ...
    def state_tuple(self) -> tuple[float, ...]: ...
    def pose(self) -> Pose: ...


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

    def hear(self, frames: Iterable[bytes]) -> None:
        """Frames heard on the medium since the last call, in a deterministic order (sender, seq).

        Malformed frames are counted in `rejected_frames` and dropped.
        """
        from auvform.messages import MessageError

        p = self._last_pose
        now = self.tick * self.dt
        for data in frames:
            try:
                self.modem.ingest(data, now, p.x, p.y, p.z)
            except MessageError:
                self.rejected_frames += 1

    # -- stepping ----------------------------------------------------------------------------------

    def advance(self, tick_end: int, send: Callable[[bytes], None]) -> None:
        """Run control ticks from the current tick up to (not including) `tick_end`."""
        dt = self.dt
        vehicle = self.vehicle
        modem = self.modem
        controller = self.controller
        truth = self._truth
        rows = self._controller_rows
        for k in range(self.tick, tick_end):
            t = k * dt
            st = vehicle.state_tuple()  # x y z phi theta psi u v w p q r rudder stern rpm
            pose = Pose(t, st[0], st[1], st[2], st[5], st[3], st[4])
            for delivery in modem.deliver_due(t):
                if controller is not None and delivery.frame.sender == self.leader_address:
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
            truth.append((t, *st, cmd.u_ref, cmd.r_ref, cmd.z_ref))
            vehicle.set_inputs(cmd.u_ref, cmd.r_ref, cmd.z_ref)
            vehicle.step(dt)
        self.tick = max(self.tick, tick_end)
        self._last_pose = vehicle.pose()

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

