"""Unicycle FMU: kinematics against closed forms, limits, depth lag, numerics and state handling."""

from __future__ import annotations

import math
import re

import pytest

from auvform.errors import FmuError


def test_straight_run_matches_closed_form(unicycle, simulate):
    vehicle = unicycle(u0=1.0, psi0=math.pi / 4, x0=3.0, y0=-2.0)
    samples = simulate(vehicle, (1.0, 0.0, 0.0), 10.0)
    end = samples[-1].pose
    assert end.x == pytest.approx(3.0 + 10.0 * math.cos(math.pi / 4), abs=1e-9)
    assert end.y == pytest.approx(-2.0 + 10.0 * math.sin(math.pi / 4), abs=1e-9)
    assert end.psi == pytest.approx(math.pi / 4)


def test_speed_follows_a_first_order_lag(unicycle, simulate):
    samples = simulate(unicycle(tau_u=0.2), (2.0, 0.0, 0.0), 2.0)
    for s in samples:
        assert s.velocity.u == pytest.approx(2.0 * (1.0 - math.exp(-s.t / 0.2)), abs=1e-7)
    # Distance is the integral of the lag: 2 (t - tau (1 - exp(-t/tau))).
    t = samples[-1].t
    assert samples[-1].pose.x == pytest.approx(2.0 * (t - 0.2 * (1.0 - math.exp(-t / 0.2))), abs=1e-7)


def test_steady_turn_is_a_circle_of_radius_u_over_r(unicycle, simulate):
    samples = simulate(unicycle(u0=1.0), (1.0, 0.5, 0.0), 30.0)
    steady = [s for s in samples if s.t >= 5.0]
    # Centre of the steady circle: to the right (clockwise turn) of the velocity, at distance u/r = 2.
    s0 = steady[0]
    cx = s0.pose.x - 2.0 * math.sin(s0.pose.psi)
    cy = s0.pose.y + 2.0 * math.cos(s0.pose.psi)
    assert all(math.hypot(s.pose.x - cx, s.pose.y - cy) == pytest.approx(2.0, abs=1e-6) for s in steady)
    assert all(s.velocity.r == pytest.approx(0.5, abs=1e-9) for s in steady)


def test_references_are_saturated_to_the_limits(unicycle, simulate):
    vehicle = unicycle(u_max=2.5, r_max=0.4, w_max=0.3)
    samples = simulate(vehicle, (10.0, -5.0, 100.0), 20.0)
    assert max(s.velocity.u for s in samples) <= 2.5
    assert samples[-1].velocity.u == pytest.approx(2.5)
    assert min(s.velocity.r for s in samples) >= -0.4
    assert samples[-1].velocity.r == pytest.approx(-0.4)
    assert all(s.velocity.w == pytest.approx(0.3) for s in samples)
    assert samples[-1].pose.z == pytest.approx(0.3 * 20.0, abs=1e-9)

    slow = simulate(unicycle(u0=1.0, u_min=0.5), (-1.0, 0.0, 0.0), 5.0)
    assert slow[-1].velocity.u == pytest.approx(0.5, abs=1e-6)
    assert min(s.velocity.u for s in slow) >= 0.5


def test_depth_lags_and_heave_rate_has_direct_feedthrough(unicycle, simulate):
    vehicle = unicycle(z0=2.0, tau_z=1.0, w_max=0.5)
    vehicle.set_inputs(0.0, 0.0, 2.2)
    assert vehicle.velocity().w == pytest.approx(0.2)  # before any step: w follows z_ref at once
    samples = simulate(vehicle, (0.0, 0.0, 2.2), 3.0)
    for s in samples:
        assert s.pose.z == pytest.approx(2.2 - 0.2 * math.exp(-s.t), abs=1e-8)
    zeros = [(s.pose.phi, s.pose.theta, s.velocity.v, s.velocity.p, s.velocity.q) for s in samples]
    assert zeros == [(0.0,) * 5] * len(samples)


def test_heading_is_wrapped(unicycle, simulate):
    samples = simulate(unicycle(u0=1.0), (1.0, 1.0, 0.0), 20.0)
    headings = [s.pose.psi for s in samples]
    assert all(-math.pi < psi <= math.pi for psi in headings)
    assert max(headings) > 3.0 and min(headings) < -3.0


def test_communication_step_does_not_change_the_trajectory(unicycle, simulate):
    def inputs(t: float) -> tuple[float, float, float]:
        return (1.5, 0.3 if t >= 5.0 - 1e-9 else -0.2, 4.0)

    ends = [simulate(unicycle(u0=0.5), inputs, 20.0, dt)[-1].pose for dt in (0.01, 0.05, 0.1)]
    # Smooth dynamics between input changes: only RK4 truncation (h = 0.01 vs 0.1-step partials) differs.
    for pose in ends[:2]:
        assert math.dist((pose.x, pose.y, pose.z), (ends[2].x, ends[2].y, ends[2].z)) < 1e-6


def test_state_restore_and_reset(unicycle_fmu, raw_fmu, unicycle, actuators):
    fmu = raw_fmu(unicycle_fmu, u0=1.0)
    fmu.fly((1.2, 0.2, 1.0), 5.0)
    saved = fmu.save()
    first = fmu.fly((0.7, -0.3, 2.0), 5.0)
    fmu.restore(saved)
    assert fmu.fly((0.7, -0.3, 2.0), 5.0) == first
    fmu.slave.reset()
    fmu.initialize()
    out = fmu.outputs()
    assert out[6] == 1.0 and out[0] == 0.0  # u, x
    assert actuators(unicycle()) == (0.0, 0.0, 0.0)  # it has none


@pytest.mark.parametrize(
    ("parameters", "expected"),
    [
        ({"u_min": 2.0, "u_max": 1.0}, "u_min (2 m/s) must not exceed u_max"),
        ({"u0": 4.0}, "u0 (4 m/s) must lie in [u_min, u_max]"),
        ({"h_internal": 0.08}, "h_internal (0.08 s) must not exceed half the shortest time constant"),
        ({"tau_r": 0.0}, "tau_r = 0 is out of range"),
        ({"r_max": -1.0}, "r_max = -1 is out of range"),
    ],
)
def test_inconsistent_parameters_are_rejected(unicycle, parameters, expected):
    with pytest.raises(FmuError, match=re.escape(expected)):
        unicycle(**parameters)
