"""Remus100 FMU: open-loop figures of Fossen's model, the onboard autopilot, numerics and robustness."""

from __future__ import annotations

import math

import numpy as np
import pytest

ACTUATORS = ("rudder_cmd", "stern_cmd", "rpm_cmd")
FIN_MAX = math.radians(15.0)


def circle_radius(xs: list[float], ys: list[float]) -> float:
    """Least-squares (Kasa) circle fit through the points; returns the radius."""
    x, y = np.asarray(xs), np.asarray(ys)
    a = np.column_stack([x, y, np.ones_like(x)])
    (cx2, cy2, c), *_ = np.linalg.lstsq(a, x**2 + y**2, rcond=None)
    cx, cy = cx2 / 2.0, cy2 / 2.0
    return float(math.sqrt(c + cx**2 + cy**2))


# --- actuator mode: the published open-loop figures (from rest at the surface, no current) ----------


@pytest.mark.parametrize(("rpm", "speed"), [(1525.0, 2.55), (1000.0, 1.67)])
def test_steady_surge_speed_at_fixed_rpm(remus, simulate, rpm, speed):
    vehicle = remus(ACTUATORS, control_mode=0)
    samples = simulate(vehicle, (0.0, 0.0, rpm), 60.0)
    final = samples[-1].velocity.u
    assert final == pytest.approx(speed, rel=0.05)
    assert samples[-100].velocity.u == pytest.approx(final, rel=0.005)  # settled, not still accelerating
    assert samples[-1].actuators.rpm == pytest.approx(rpm)


def test_full_rudder_turn_at_1200_rpm(remus, simulate):
    vehicle = remus(ACTUATORS, control_mode=0)
    samples = simulate(vehicle, (FIN_MAX, 0.0, 1200.0), 150.0)
    steady = samples[-600:]  # the last 60 s, about one full circle
    yaw_rate = float(np.mean([s.velocity.r for s in steady]))
    radius = circle_radius([s.pose.x for s in steady], [s.pose.y for s in steady])
    assert math.degrees(yaw_rate) == pytest.approx(5.8, rel=0.15)
    assert radius == pytest.approx(19.4, rel=0.15)
    assert all(abs(s.actuators.rudder) <= FIN_MAX for s in samples)


def test_starting_at_u0_is_trimmed(remus, simulate, actuators):
    vehicle = remus(u0=1.5)
    rpm0 = actuators(vehicle).rpm
    samples = simulate(vehicle, (1.5, 0.0, 0.0), 30.0)
    assert max(abs(s.velocity.u - 1.5) for s in samples) < 0.005
    assert max(abs(s.actuators.rpm - rpm0) for s in samples) < 0.005 * rpm0
    assert max(abs(s.pose.z) for s in samples) < 0.05


# --- autopilot mode ----------------------------------------------------------------------------------


def test_speed_step_settles_without_overshoot(remus, simulate):
    vehicle = remus(u0=1.0)
    samples = simulate(vehicle, (2.0, 0.0, 0.0), 40.0)
    speeds = [s.velocity.u for s in samples]
    assert (max(speeds) - 2.0) / 1.0 < 0.10
    settled = [s for s in samples if s.t >= 15.0]
    assert all(abs(s.velocity.u - 2.0) <= 0.02 * 1.0 for s in settled)


def test_feasible_yaw_rate_is_tracked(remus, simulate):
    vehicle = remus(u0=1.5)
    samples = simulate(vehicle, (1.5, 0.05, 0.0), 60.0)
    steady = [s.velocity.r for s in samples if s.t >= 40.0]
    assert float(np.mean(steady)) == pytest.approx(0.05, rel=0.05)
    assert max(abs(r - 0.05) for r in steady) < 0.05 * 0.05


def test_depth_step_reaches_reference(remus, simulate):
    vehicle = remus(u0=1.5)
    samples = simulate(vehicle, (1.5, 0.0, 5.0), 120.0)
    assert all(abs(s.pose.z - 5.0) < 0.2 for s in samples if s.t >= 40.0)
    assert max(s.pose.z for s in samples) < 5.2
    assert all(abs(s.actuators.stern) <= FIN_MAX for s in samples)


def test_depth_is_held_in_a_turn(remus, simulate):
    vehicle = remus(u0=2.0, z0=3.0)
    samples = simulate(vehicle, (2.0, 0.07, 3.0), 120.0)
    assert all(abs(s.pose.z - 3.0) < 0.1 for s in samples)


def test_infeasible_yaw_rate_saturates_gracefully(remus, simulate):
    vehicle = remus(u0=1.5)
    samples = simulate(vehicle, (1.5, 1.0, 2.0), 120.0)
    assert all(math.isfinite(s.pose.x) and math.isfinite(s.velocity.r) for s in samples)
    assert all(abs(s.actuators.rudder) <= FIN_MAX and abs(s.actuators.stern) <= FIN_MAX for s in samples)
    # The reference is capped at u_r / turn_radius_min (22 m): a steady turn at the cap, not a spin.
    steady = [s for s in samples if s.t >= 60.0]
    assert all(s.velocity.r == pytest.approx(s.velocity.u / 22.0, rel=0.05) for s in steady)
    assert all(abs(s.pose.z - 2.0) < 0.2 and s.velocity.u > 1.4 for s in steady)


def test_yaw_rate_cap_is_tunable(remus, simulate):
    vehicle = remus(u0=2.0, r_max=0.03)
    samples = simulate(vehicle, (2.0, 0.08, 0.0), 40.0)
    assert samples[-1].velocity.r == pytest.approx(0.03, rel=0.02)


# --- numerics and robustness -------------------------------------------------------------------------


def test_communication_step_does_not_change_the_trajectory(remus, simulate):
    def inputs(t: float) -> tuple[float, float, float]:
        return (1.8, 0.05 if t >= 10.0 - 1e-9 else 0.0, 4.0 if t >= 20.0 - 1e-9 else 0.0)

    tracks = {}
    for dt in (0.01, 0.05, 0.1):
        samples = simulate(remus(u0=1.0), inputs, 60.0, dt)
        tracks[dt] = {round(s.t, 6): s.pose for s in samples if abs(s.t - round(s.t)) < 1e-6}
    # The autopilot is continuous-time inside the ODE, so the master's step only changes where RK4 puts
    # its sub-steps (0.01 s steps give h = 0.01 instead of 0.02).  Over 60 s and ~100 m of track that
    # moves the vehicle by about 6e-5 m (saturation and anti-windup switches make RK4 locally first
    # order); 1 mm and 0.1 mrad leave room while still catching a controller sampled at the step.
    for dt in (0.01, 0.05):
        assert tracks[dt].keys() == tracks[0.1].keys()
        for t, ref in tracks[0.1].items():
            pose = tracks[dt][t]
            assert math.dist((pose.x, pose.y, pose.z), (ref.x, ref.y, ref.z)) < 1e-3
            assert abs(pose.psi - ref.psi) < 1e-4


def test_one_hour_at_maximum_inputs_stays_finite(remus, simulate, actuators):
    read_actuators = actuators
    autopilot = remus(u0=0.0)
    actuators = remus(ACTUATORS, control_mode=0)
    for vehicle, inputs in ((autopilot, (5.0, 2.0, 100.0)), (actuators, (1.0, 1.0, 1e4))):
        for _ in range(36000):
            vehicle.set_inputs(*inputs)
            vehicle.step(0.1)
        pose, velocity, act = vehicle.pose(), vehicle.velocity(), read_actuators(vehicle)
        assert vehicle.time == pytest.approx(3600.0)
        assert all(math.isfinite(v) for v in (pose.x, pose.y, pose.z, pose.phi, pose.theta, pose.psi))
        assert all(math.isfinite(v) for v in (velocity.u, velocity.v, velocity.w, velocity.p, velocity.q))
        assert abs(act.rudder) <= FIN_MAX and abs(act.stern) <= FIN_MAX and 0.0 <= act.rpm <= 1525.0
        assert velocity.u < 2.7
    assert autopilot.pose().z == pytest.approx(100.0, abs=0.2)


def test_heading_is_wrapped_to_half_open_interval(remus, simulate):
    samples = simulate(remus(u0=2.0, psi0=3.0), (2.0, 0.08, 0.0), 120.0)
    headings = [s.pose.psi for s in samples]
    assert all(-math.pi < psi <= math.pi for psi in headings)
    assert max(headings) > 3.0 and min(headings) < -3.0  # it did cross the cut


def test_current_carries_a_vehicle_at_rest(remus, simulate):
    vehicle = remus(ACTUATORS, control_mode=0, current_speed=0.5, current_direction=math.pi / 2)
    samples = simulate(vehicle, (0.0, 0.0, 0.0), 120.0)
    late = [s for s in samples if s.t >= 100.0]
    east_speed = (late[-1].pose.y - late[0].pose.y) / (late[-1].t - late[0].t)
    north_speed = (late[-1].pose.x - late[0].pose.x) / (late[-1].t - late[0].t)
    assert east_speed == pytest.approx(0.5, rel=0.05)
    assert abs(north_speed) < 0.02


def test_speed_over_ground_is_held_against_a_head_current(remus, simulate):
    vehicle = remus(u0=1.5, current_speed=0.3, current_direction=math.pi)
    samples = simulate(vehicle, (1.5, 0.0, 0.0), 60.0)
    assert samples[-1].velocity.u == pytest.approx(1.5, rel=0.01)
    assert samples[-1].actuators.rpm > 1000.0  # it needs the water speed of 1.8 m/s


# --- state, reset ------------------------------------------------------------------------------------


def test_restored_state_reproduces_outputs_exactly(remus_fmu, raw_fmu):
    fmu = raw_fmu(remus_fmu, u0=1.2)
    fmu.fly((1.6, 0.03, 2.0), 20.0)
    saved = fmu.save()
    first = fmu.fly((1.6, -0.02, 3.0), 10.0)
    fmu.restore(saved)
    assert fmu.t == pytest.approx(20.0)
    assert fmu.fly((1.6, -0.02, 3.0), 10.0) == first

    other = raw_fmu(remus_fmu, u0=0.3)  # a fresh instance with other parameters takes the whole state
    other.restore(saved)
    assert other.fly((1.6, -0.02, 3.0), 10.0) == first
    assert len(other.save()) == len(saved)


def test_reset_returns_to_the_initial_state(remus_fmu, raw_fmu):
    fmu = raw_fmu(remus_fmu, u0=1.0, x0=5.0, psi0=0.5)
    start = fmu.outputs()
    first = fmu.fly((1.5, 0.04, 3.0), 15.0)
    fmu.slave.reset()
    fmu.initialize()
    assert fmu.outputs() == start
    assert start[0] == 5.0 and start[5] == pytest.approx(0.5)
    assert fmu.fly((1.5, 0.04, 3.0), 15.0) == first
