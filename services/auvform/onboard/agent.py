"""One AUV as the co-simulation runs it: its vehicle model, its trajectory planner and its receiver.

The agent knows nothing of processes or Zenoh: a transport hands it a medium to take frames from and
the formation commands, asks it to advance through a range of control ticks, and collects the frames
it transmits and its telemetry. The in-process runner and the Zenoh agent process drive the same
class, which is what makes their results identical. Which frames it takes, and when, is its
receiver's business (`auvform.comms.receiver`).

Order of one control tick at time t_k (documented because results depend on it):
1. read the vehicle's state at t_k;
2. ask the receiver for this tick's leader frames (it may say to come back later: the medium does
   not hold a frame the tick needs yet); they go to the follower controller;
3. guidance (leader) or the formation controller (follower) computes the autopilot command;
   (with modelled navigation, the receiver has also handed the vehicle's navigation every frame it
   heard and every delivery, for ranges and USBL fixes, and the pose used from here on is the
   believed one: `auvform.onboard.navigation`);
4. if the modem's TDMA slot (or, without TDMA, every tick) is due, it broadcasts the pose of t_k;
5. the command is applied and the vehicle is stepped to t_k+1; the truth row for t_k is recorded.
   In a current (`environment.current`), the vehicle's FMU is first given the current at its true
   position and depth at t_k, held over the step (a row of the current telemetry records it).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Protocol

import numpy as np

from auvform.comms.lookahead import schedule_predictable
from auvform.comms.modem import Modem
from auvform.comms.receiver import (
    ArrivalHearing,
    GrantedHearing,
    Hearing,
    LiveMedium,
    Medium,
    Receiver,
    ScheduledHearing,
)
from auvform.config.schema import Mission
from auvform.control.estimators import CtrvKalmanEstimator
from auvform.environment.current import make_current
from auvform.errors import ConfigError
from auvform.messages import (
    CONTROLLER_DTYPE,
    CURRENT_DTYPE,
    TRUTH_DTYPE,
    AcousticFrame,
    BatchKind,
    FormationCommand,
    WindowReport,
)
from auvform.onboard import factory
from auvform.onboard.water_frame import WaterFrame
from auvform.state import Pose

REALTIME_LATE_BOUND_S = 2.0


class Vehicle(Protocol):
    """What the agent needs of a vehicle model (auvform.vehicle.FmuVehicle provides it)."""

    def set_inputs(self, *values: float) -> None: ...
    def step(self, dt: float) -> None: ...
    def state_tuple(self) -> tuple[float, ...]: ...
    def pose(self) -> Pose: ...


def make_receiver(mission: Mission, vehicle_id: str) -> Receiver:
    """The receiver of a vehicle: its modem and the frame-taking policy the mission's timing needs.

    In realtime, frames can reach the process after they were due: the modem delivers them late, or
    drops them as LATE when they are too stale to be worth using.
    """
    address = mission.address(vehicle_id)
    dt = mission.timing.control_dt_s
    tdma = mission.tdma_schedule()
    realtime = mission.timing.mode == "realtime"
    modem = Modem(address, list(range(len(mission.vehicles))), mission.channel, seed=mission.seed,
                  tdma=tdma, late_bound_s=REALTIME_LATE_BOUND_S if realtime else None)
    senders = [mission.address(v) for v in mission.ids if v != vehicle_id]
    hearing: Hearing
    if realtime:
        hearing = ArrivalHearing(dt)
    elif schedule_predictable(mission.channel, tdma, dt):
        hearing = ScheduledHearing(senders, dt, tdma)
    else:
        hearing = GrantedHearing(dt)
    return Receiver(modem, senders, dt, hearing)


class Agent:
    """One vehicle's onboard software, advanced tick by tick in simulation time, with the receiver
    the mission's timing needs (`make_receiver`)."""

    def __init__(self, mission: Mission, vehicle_id: str, vehicle: Vehicle,
                 start: factory.VehicleStart | None = None) -> None:
        """`start`: the vehicle's checked pieces (`factory.vehicle_start`, built here if not given)."""
        start = start if start is not None else factory.vehicle_start(mission, vehicle_id)
        self.mission = mission
        self.spec = mission.vehicle(vehicle_id)
        self.id = vehicle_id
        self.address = mission.address(vehicle_id)
        self.vehicle = vehicle
        self.dt = mission.timing.control_dt_s
        self.receiver = make_receiver(mission, vehicle_id)
        self.modem = self.receiver.modem
        self.tick = 0
        self.frames_sent = 0
        self._truth: list[tuple[float, ...]] = []
        self._controller_rows: list[tuple[float, ...]] = []
        self.guidance = start.guidance
        self.controller = start.controller
        if self.controller is not None:
            assert self.spec.leader is not None  # every follower has one (the schema)
            self.receiver.follow(mission.address(self.spec.leader))
        # What the vehicle believes of its own pose (None: it knows it exactly): the controller,
        # guidance and transmitted frames use that; the truth goes to telemetry only. It hears every
        # frame the receiver takes and every delivery (ranges, USBL fixes from another vehicle).
        self.nav = start.navigation
        if self.nav is not None:
            self.receiver.observe(self.nav, self.nav.fix_source)
        est = self.spec.estimator
        self._range_noise = est.range_noise if est.fuse_range else None
        # The ocean current (None in still water: the loop then runs the still-water code). A vehicle
        # that is not an FMU of ours or a mapped one (replayed, ROS 2) moves as it moves.
        self.current = make_current(mission.environment)
        self._current_rows: list[tuple[float, ...]] = []
        self._felt: tuple[float, float] | None = None  # the current over the step now ending
        # A vehicle that compensates the current plans in the frame moving with the water.
        self.water: WaterFrame | None = None
        compensation = self.spec.current_compensation
        if self.current is not None and compensation == "known":
            self.water = WaterFrame(self.dt, known=self.current.velocity(0.0, 0.0, 0.0, 0.0))
        elif self.current is not None and compensation == "estimated":
            self.water = WaterFrame(self.dt, tau_s=self.spec.current_tau_s)
        if self.current is not None and not getattr(vehicle, "feels_current", True):
            raise ConfigError(f"vehicles[{vehicle_id}].model.current",
                              "the mission has an environment.current but no variable of this vehicle's "
                              "FMU takes it: map current_north/current_east or current_speed/"
                              "current_direction")
        self._last_pose = vehicle.pose()
        self.receiver.record_position(0, vehicle.state_tuple())

    @property
    def rejected_frames(self) -> int:
        """Frames the receiver refused (from a sender the mission does not have)."""
        return self.receiver.rejected_frames

    # -- inputs from the transport ---------------------------------------------------------------

    def apply(self, command: FormationCommand) -> None:
        """Take a formation change addressed to this vehicle (others are ignored)."""
        if command.follower != self.id or self.controller is None:
            return
        self.controller.set_formation(factory.formation_params(command.l_d, command.alpha_d,
                                                               command.depth_offset))
        if command.leader is not None:
            address = self.mission.address(command.leader)
            if address != self.receiver.leader:
                self.receiver.follow(address)
                self.controller.reset_leader()
                self.controller.set_leader(command.leader)

    def begin_window(self, tick_start: int, frames_sent: Mapping[int, int], medium: Medium) -> bool:
        """At the start of a lockstep window: take the frames that must be in by now (`frames_sent`:
        the coordinator's count per address). False if the medium does not hold them all yet."""
        return self.receiver.begin_window(tick_start, frames_sent, medium)

    def finish(self, frames_sent: Mapping[int, int], medium: Medium) -> None:
        """At the end of a lockstep run: resolve the frames still in flight that were due (their
        events belong in the log)."""
        self.receiver.finish(frames_sent, medium)

    # -- stepping ----------------------------------------------------------------------------------

    def advance(self, tick_end: int, send: Callable[[bytes], None], medium: Medium | LiveMedium) -> bool:
        """Run control ticks from the current tick up to (not including) `tick_end`.

        If the receiver says to come back (the medium lacks a frame a tick needs), stepping stops
        before that tick and False is returned. True once `tick_end` is reached.
        """
        dt = self.dt
        vehicle = self.vehicle
        receiver = self.receiver
        modem = self.modem
        controller = self.controller
        truth = self._truth
        rows = self._controller_rows
        nav = self.nav
        fuse_range = self._range_noise is not None
        current = self.current
        set_current = getattr(vehicle, "set_current", None) if current is not None else None
        current_rows = self._current_rows
        water = self.water
        for k in range(self.tick, tick_end):
            t = k * dt
            st = vehicle.state_tuple()  # x y z phi theta psi u v w p q r rudder stern rpm
            self.tick = k
            deliveries = receiver.deliveries(k, st, medium)
            if deliveries is None:
                self._last_pose = vehicle.pose()
                return False
            if nav is None:
                pose = Pose(t, st[0], st[1], st[2], st[5], st[3], st[4])
            else:
                pose = nav.pose(t, st, self._felt)
            plan_pose = pose
            if water is not None:
                water.advance(t, self._felt)
                plan_pose = water.own(pose)
            if controller is not None:
                for delivery in deliveries:
                    sample = delivery.frame.pose()
                    controller.observe_leader(sample if water is None else water.sample(sample, t))
                    if fuse_range:
                        self._fuse_range(delivery.frame)
                out = controller.step(plan_pose, t)
                cmd = out.command
                rows.append(out.internals.as_tuple(receiver.leader))
            else:
                assert self.guidance is not None  # the leader's
                cmd = self.guidance.command(plan_pose, t)
            if modem.tx_due(t - dt, t):
                origin = None if nav is None else (st[0], st[1], st[2])  # where the sound leaves from
                send(modem.transmit(pose, t, origin))
                self.frames_sent += 1
            if nav is not None:
                nav.recent_ranges.clear()
            truth.append((t, *st, *cmd))  # cmd is (u_ref, r_ref, z_ref)
            if current is not None:
                cn, ce = current.velocity(t, st[0], st[1], st[2])
                if set_current is not None:
                    set_current(cn, ce)
                current_rows.append((t, st[0], st[1], st[2], cn, ce))
                self._felt = (cn, ce)
            vehicle.set_inputs(*cmd)
            vehicle.step(dt)
        self.tick = max(self.tick, tick_end)
        self._last_pose = vehicle.pose()
        receiver.record_position(self.tick, vehicle.state_tuple())
        return True

    def _fuse_range(self, frame: AcousticFrame) -> None:
        """Give the leader estimator the range measured from this leader frame, with where the
        vehicle believed it was when the frame arrived."""
        nav, noise = self.nav, self._range_noise
        assert nav is not None and self.controller is not None and noise is not None  # a fusing follower's
        estimator = self.controller.estimator
        if not isinstance(estimator, CtrvKalmanEstimator):  # the mission loader refuses any other
            raise TypeError(f"{self.id}: range fusion needs the kalman leader estimator "
                            f"(the controller has {type(estimator).__name__})")
        rng = nav.recent_ranges.get(nav.key(frame))
        if rng is not None:
            x, y, z = nav.believed_at_arrival(frame)
            estimator.observe_range(frame.t_tx, rng, x, y, z, noise)

    def report(self, window: int) -> WindowReport:
        """This agent's end-of-window report for the lockstep coordinator."""
        p = self._last_pose
        return WindowReport(window=window, vehicle=self.id, tick=self.tick, frames_sent=self.frames_sent,
                            x=p.x, y=p.y, z=p.z, psi=p.psi)

    def close(self) -> None:
        """Free what the controller holds (a ROS 2 controller's node; the others hold nothing)."""
        close = getattr(self.controller, "close", None)
        if close is not None:
            close()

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
        if self._current_rows:
            out.append((BatchKind.CURRENT, np.array(self._current_rows, dtype=CURRENT_DTYPE)))
            self._current_rows.clear()
        events = self.modem.drain_events()
        if len(events):
            out.append((BatchKind.MODEM, events))
        link = self.modem.drain_link_quality()  # physical channels only
        if len(link):
            out.append((BatchKind.LINK, link))
        if self.nav is not None:
            out.extend(self.nav.take_telemetry())
        return out
