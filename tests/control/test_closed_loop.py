"""Closed-loop checks of the follower controllers on a kinematic unicycle (the Unicycle FMU's model).

The vehicle: x' = u cos psi, y' = u sin psi, psi' = r, with first-order lags on u (0.2 s) and r
(0.1 s), u in [0, 3] m/s and |r| <= 1 rad/s, integrated at 0.01 s; control at 10 Hz. The leader's pose
reaches the follower every control step stamped with the previous tick's time (the perfect link).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from auvform.control import lalpha
from auvform.control.base import FollowerController
from auvform.control.desai import DesaiController, DesaiGains
from auvform.control.estimators import make_estimator
from auvform.control.guidance import IdealTrajectoryFollower, LineOfSightGuidance
from auvform.control.lalpha import FormationParams, Gains, LAlphaController, VehicleLimits, desired_point
from auvform.control.trajectory import (
    BlendedPath,
    QuinticPoint,
    QuinticTrajectory,
    Trajectory,
    curve,
    line,
    turn,
)
from auvform.state import AutopilotCommand, Pose

DT = 0.1
SLOT = FormationParams(2.0, math.pi / 2)


@dataclass
class Unicycle:
    """A kinematic unicycle with first-order speed and yaw-rate lags and saturated commands."""

    x: float
    y: float
    psi: float
    u: float = 1.0
    r: float = 0.0
    tau_u: float = 0.2
    tau_r: float = 0.1
    u_max: float = 3.0
    r_max: float = 1.0

    def pose(self, t: float) -> Pose:
        return Pose(t, self.x, self.y, 0.0, self.psi)

    def advance(self, command: AutopilotCommand, duration: float = DT, h: float = 0.01) -> None:
        u_c = min(self.u_max, max(0.0, command.u_ref))
        r_c = min(self.r_max, max(-self.r_max, command.r_ref))
        for _ in range(round(duration / h)):
            self.u += (u_c - self.u) / self.tau_u * h
            self.r += (r_c - self.r) / self.tau_r * h
            self.x += self.u * math.cos(self.psi) * h
            self.y += self.u * math.sin(self.psi) * h
            self.psi += self.r * h


@dataclass
class Run:
    """Slot position error and commands per control tick."""

    t: list[float]
    error: list[float]
    r_ref: list[float]

    def settling_time(self, band: float = 0.05) -> float | None:
        """First time from which the error stays inside the band to the end."""
        for i in range(len(self.error)):
            if max(self.error[i:]) < band:
                return self.t[i]
        return None

    def window(self, t0: float, t1: float = math.inf) -> list[float]:
        return [e for t, e in zip(self.t, self.error, strict=True) if t0 <= t < t1]

    def peak_time(self, t0: float, t1: float) -> float:
        pairs = [(e, t) for t, e in zip(self.t, self.error, strict=True) if t0 <= t < t1]
        return max(pairs)[1]


def leader_of(trajectory: Trajectory) -> Callable[[float], Pose]:
    def pose(t: float) -> Pose:
        s = trajectory.sample(t)
        return Pose(t, s.x, s.y, s.z, s.psi)
    return pose


def fly(controller: FollowerController, leader: Callable[[float], Pose], follower: Unicycle,
        duration: float, formation: FormationParams = SLOT,
        deliver: Callable[[int], list[Pose]] | None = None) -> Run:
    """Run the loop; `deliver(k)` gives the leader samples arriving at tick k (default: the pose of
    the previous tick)."""
    run = Run([], [], [])
    for k in range(round(duration / DT) + 1):
        t = k * DT
        for sample in (deliver(k) if deliver else [leader(t - DT)]):
            controller.observe_leader(sample)
        out = controller.step(follower.pose(t), t)
        lp = leader(t)
        sx, sy = desired_point(lp.x, lp.y, lp.psi, formation)
        run.t.append(t)
        run.error.append(math.hypot(follower.x - sx, follower.y - sy))
        run.r_ref.append(out.command.r_ref)
        follower.advance(out.command)
    return run


def lalpha_controller(estimator: str = "paper", **kwargs) -> LAlphaController:
    gains = kwargs.pop("gains", Gains(kv=1.0, kw=10.0))
    return LAlphaController(SLOT, gains, VehicleLimits(), DT, make_estimator(estimator), **kwargs)


STRAIGHT = BlendedPath(0.0, 0.0, 0.0, 1.0, [line(300.0)])
ANGLES = [k * math.pi / 4 for k in range(8)]


def straight_from(error: float, angle: float, controller: FollowerController | None = None,
                  duration: float = 20.0) -> Run:
    follower = Unicycle(error * math.cos(angle), 2.0 + error * math.sin(angle), 0.0)
    return fly(controller or lalpha_controller(), leader_of(STRAIGHT), follower, duration)


# --------------------------------------------------------------------------------------------------
# The paper's scenarios (section 5)
# --------------------------------------------------------------------------------------------------


def test_straight_line_converges_from_1_and_2_m_errors_and_2_m_settles_later():
    # Measured settling times (5 cm band), by angle 0, 45, ..., 315 degrees:
    # 1 m: 2.4 3.0 3.2 2.8 2.6 2.8 3.2 3.0 s; 2 m: 3.6 3.7 3.9 3.4 3.0 3.4 3.9 3.7 s.
    for angle in ANGLES:
        one, two = straight_from(1.0, angle), straight_from(2.0, angle)
        s1, s2 = one.settling_time(), two.settling_time()
        assert s1 is not None and s2 is not None
        assert s1 < 5.0 and s2 < 6.0
        assert s2 > s1
        assert max(one.window(15.0)) < 1e-3 and max(two.window(15.0)) < 1e-3


CURVED = QuinticTrajectory([
    QuinticPoint(0.0, 0.0, 0.0, 1.0, 0.0),
    QuinticPoint(25.0, 23.0, 7.0, 0.85, 0.5),
    QuinticPoint(50.0, 36.0, 25.0, 0.3, 0.95),
])


@pytest.mark.parametrize("yaw_error", [math.pi / 12, math.pi / 4, math.pi / 2, -math.pi / 2])
def test_curved_leader_converges_despite_initial_yaw_error(yaw_error):
    follower = Unicycle(0.0, 2.0, yaw_error)
    run = fly(lalpha_controller(), leader_of(CURVED), follower, 50.0)
    settle = run.settling_time()
    assert settle is not None and settle < 10.0
    assert max(run.window(20.0)) < 0.03


@pytest.mark.parametrize("direction", ["port", "starboard"])
def test_blended_path_error_stays_bounded_with_peaks_at_the_changeovers(direction):
    path = BlendedPath(0.0, 0.0, 0.0, 1.0, [line(20.0), turn(8.0, direction), line(20.0)])
    run = fly(lalpha_controller(), leader_of(path), Unicycle(0.0, 2.0, 0.0), path.t_end + 10.0)
    _, turn_in, turn_out, end = path.changeover_times
    assert max(run.window(5.0)) < 0.15  # measured peak: 0.079 m (port), 0.085 m (starboard)
    # Between changeovers the error settles below 5 cm; its peaks come within 2 s after each.
    for t0, t1 in ((turn_in, turn_out), (turn_out, end)):
        assert run.peak_time(t0, t1) - t0 < 2.0
        assert max(run.window(t0 + 8.0, t1)) < 0.05
        assert max(run.window(t0, t0 + 2.0)) > 1.5 * max(run.window(t0 + 8.0, t1))


# --------------------------------------------------------------------------------------------------
# Departures that need a closed loop (numbers as in auvform.control.lalpha)
# --------------------------------------------------------------------------------------------------


def test_departure_1_literal_horizon_of_one_tick_limit_cycles():
    literal = straight_from(1.0, math.pi / 2, lalpha_controller(gains=Gains(kv=1.0, kw=10.0, horizon=DT)))
    assert literal.settling_time() is None
    assert max(literal.window(15.0)) > 0.2  # measured: about 0.5 m, chattering at the rate limit
    assert straight_from(1.0, math.pi / 2).settling_time() is not None


def test_departure_2_printed_signs_diverge_corrected_converge(monkeypatch):
    assert straight_from(1.0, math.pi / 4).settling_time() is not None
    monkeypatch.setattr(lalpha, "speed_correction", lambda d_drv, d_des, kv, h: kv * (d_drv - d_des) / h)
    monkeypatch.setattr(lalpha, "rate_correction",
                        lambda p_drv, p_des, kw, h: kw * lalpha.wrap_angle(p_drv - p_des) / h)
    printed = straight_from(1.0, math.pi / 4)
    assert printed.error[-1] > 10.0  # it turns away and stops while the leader goes on


def test_departure_3_plain_distance_overshoots_a_slot_astern(monkeypatch):
    # Starting 2 m ahead of the slot: along the course the follower must slow down and let it come.
    along = straight_from(2.0, 0.0)
    assert max(along.error) <= 2.0 + 1e-9
    monkeypatch.setattr(lalpha, "along_course_distance", lambda d, psi_des, psi_drv: d)
    plain = straight_from(2.0, 0.0)
    assert max(plain.error) > 4.0  # measured: about 7 m, it circles back


def test_departure_5_remembering_commands_or_the_measured_rate_limit_cycles():
    driven = straight_from(1.0, math.pi / 2)
    command = straight_from(1.0, math.pi / 2, lalpha_controller(memory="command"))
    measured = straight_from(1.0, math.pi / 2, lalpha_controller(memory="measured"))
    tail = slice(len(driven.r_ref) // 2, None)
    # The driven reading settles to rest: no error, no rate command.
    assert max(driven.window(10.0)) < 1e-4
    assert max(abs(r) for r in driven.r_ref[tail]) < 1e-3
    # The other two hold the position to a few cm only by banging the rate between its limits.
    for other in (command, measured):
        assert max(abs(r) for r in other.r_ref[tail]) == 1.0
        assert max(other.window(10.0)) > 0.01  # measured: 0.03 m


# --------------------------------------------------------------------------------------------------
# Estimators, the Desai baseline and leader guidance in the loop
# --------------------------------------------------------------------------------------------------


def test_kalman_keeps_a_follower_closer_than_paper_or_hold_with_old_sparse_samples():
    rate = math.radians(3.0)
    leader = leader_of(BlendedPath(0.0, 0.0, 0.0, 1.5, [line(30.0), curve(1.5 / rate, 6.0)]))

    def deliver(k: int) -> list[Pose]:
        # A sample taken every 4 s arrives 4 s later; one in three is lost.
        if k % 40 or k < 40 or (k // 40) % 3 == 2:
            return []
        return [leader(k * DT - 4.0)]

    rms = {}
    for name in ("hold", "paper", "kalman"):
        run = fly(lalpha_controller(name), leader, Unicycle(0.0, 2.0, 0.0, u=1.5), 120.0, deliver=deliver)
        tail = run.window(40.0)
        rms[name] = math.sqrt(sum(e * e for e in tail) / len(tail))
    # Measured RMS after 40 s: hold 12.8 m, paper 5.4 m, kalman 0.08 m.
    assert rms["paper"] < 0.5 * rms["hold"]
    assert rms["kalman"] < 0.1 * rms["paper"]


@pytest.mark.parametrize("angle", [0.0, math.pi / 2, math.pi, 3 * math.pi / 2])
def test_desai_converges_on_a_straight_line(angle):
    desai = DesaiController(SLOT, DesaiGains(1.0, 1.0), VehicleLimits(), DT, make_estimator("paper"))
    run = straight_from(1.0, angle, desai)
    settle = run.settling_time()
    assert settle is not None and settle < 6.0  # measured 2.4-3.8 s


def test_desai_follows_the_blended_path():
    path = BlendedPath(0.0, 0.0, 0.0, 1.0, [line(20.0), turn(8.0, "port"), line(20.0)])
    desai = DesaiController(SLOT, DesaiGains(1.0, 1.0), VehicleLimits(), DT, make_estimator("paper"))
    run = fly(desai, leader_of(path), Unicycle(0.0, 2.0, 0.0), path.t_end + 10.0)
    assert max(run.window(5.0)) < 0.15


def _fly_leader(guidance, path: Trajectory, vehicle: Unicycle) -> list[float]:
    errors = []
    for k in range(round(path.t_end / DT)):
        t = k * DT
        vehicle.advance(guidance.command(vehicle.pose(t), t))
        s = path.sample(t + DT)
        errors.append(math.hypot(vehicle.x - s.x, vehicle.y - s.y))
    return errors


BLENDED = BlendedPath(0.0, 0.0, 0.0, 1.0, [line(20.0), curve(15.0, math.pi / 3), line(10.0),
                                           turn(8.0, "port"), line(20.0)])


def test_ideal_leader_needs_its_weak_correction_on_a_lagging_vehicle():
    plain = _fly_leader(IdealTrajectoryFollower(BLENDED, k_along=0.0, k_heading=0.0, k_cross=0.0),
                        BLENDED, Unicycle(0.0, 0.0, 0.0))
    corrected = _fly_leader(IdealTrajectoryFollower(BLENDED), BLENDED, Unicycle(0.0, 0.0, 0.0))
    assert max(plain) > 0.3  # measured 0.48 m: the lags leave a growing offset behind every turn
    assert max(corrected) < 0.05  # measured 0.034 m


def test_line_of_sight_brings_a_slow_turning_vehicle_onto_the_path():
    lim = VehicleLimits(0.0, 2.5, math.radians(5.0), 1.5)
    path = BlendedPath(0.0, 0.0, 0.0, 1.5, [line(60.0), curve(30.0, math.pi / 2), line(60.0)])
    vehicle = Unicycle(0.0, 5.0, 0.3, u=1.5, tau_u=2.3, tau_r=1.0, u_max=2.5, r_max=lim.r_max)
    guidance = LineOfSightGuidance(path, lookahead=10.0, k_psi=0.5, limits=lim)
    # The path every 1.5 cm: the nearest of these points is the closest path point to within 1 cm.
    points = [path.sample(k * 0.01) for k in range(round(path.t_end / 0.01) + 1)]
    px, py = np.array([p.x for p in points]), np.array([p.y for p in points])
    cross = []
    for k in range(round(path.t_end / DT)):
        t = k * DT
        command = guidance.command(vehicle.pose(t), t)
        cross.append(float(np.hypot(px - vehicle.x, py - vehicle.y).min()))
        vehicle.advance(command)
    assert cross[0] > 4.5
    assert max(cross[400:]) < 0.3  # measured: 0.14 m peak in the curve once on the path
