"""The improved l-alpha controller: each equation, and each departure of the module docstring.

Closed-loop evidence for departures 1, 2, 3 and 5 is in test_closed_loop.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvform.control.estimators import PaperEstimator
from auvform.control.lalpha import (
    ControlOutput,
    FormationParams,
    Gains,
    LAlphaController,
    VehicleLimits,
    desired_point,
    heading_to,
    rate_correction,
    speed_correction,
)
from auvform.errors import ConfigError
from auvform.geometry import wrap_angle
from auvform.messages import CONTROLLER_DTYPE, ControllerMode
from auvform.state import Pose

SLOT = FormationParams(2.0, math.pi / 2)  # 2 m abeam to starboard


def leader(t: float, psi: float = 0.0, speed: float = 1.0, z: float = 0.0, dz: float = 0.0) -> Pose:
    """A leader through the origin at t = 0 on a straight line."""
    return Pose(t, speed * t * math.cos(psi), speed * t * math.sin(psi), z + dz * t, psi)


def make(memory: str = "driven", gains: Gains | None = None, formation: FormationParams = SLOT,
         limits: VehicleLimits | None = None) -> LAlphaController:
    return LAlphaController(formation, gains or Gains(), limits or VehicleLimits(), 0.1, PaperEstimator(),
                            memory=memory)


def tick(c: LAlphaController, own_prev: Pose, own: Pose,
         samples: tuple[Pose, ...] = (leader(-0.1), leader(0.0))) -> ControlOutput:
    """Feed leader samples and two own poses; return the output of the second step."""
    for s in samples:
        c.observe_leader(s)
    c.step(own_prev, own_prev.t)
    return c.step(own, own.t)


def moving_north(x: float, y: float, speed: float = 1.0, t: float = 0.1) -> tuple[Pose, Pose]:
    """Two own poses 0.1 s apart, moving north at `speed`, the second at (x, y) at time t."""
    return Pose(t - 0.1, x - 0.1 * speed, y, 0.0, 0.0), Pose(t, x, y, 0.0, 0.0)


# --------------------------------------------------------------------------------------------------
# The equations
# --------------------------------------------------------------------------------------------------


def _tr(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize(("psi", "alpha"), [(0.0, math.pi / 2), (1.0, -0.4), (-2.5, math.pi), (3.0, 2.0)])
def test_eq3_4_desired_point_is_the_rotated_offset(psi, alpha):
    expected = np.array([4.0, -1.0, 0.0]) + _tr(psi) @ _tr(alpha) @ np.array([3.0, 0.0, 0.0])
    got = desired_point(4.0, -1.0, psi, FormationParams(3.0, alpha))
    assert got == pytest.approx(tuple(expected[:2]))


@pytest.mark.parametrize(
    ("psi", "alpha", "offset"),
    [(0.0, math.pi / 2, (0.0, 2.0)),        # heading north, starboard is east
     (math.pi / 2, math.pi / 2, (-2.0, 0.0)),  # heading east, starboard is south
     (0.0, -math.pi / 2, (0.0, -2.0)),      # port is west
     (0.0, math.pi, (-2.0, 0.0))],          # astern
)
def test_eq3_alpha_is_from_the_bow_positive_to_starboard(psi, alpha, offset):
    assert desired_point(0.0, 0.0, psi, FormationParams(2.0, alpha)) == pytest.approx(offset)


def test_eq5_6_leader_estimate_and_driven_point_extrapolate_constant_velocity():
    own_prev, own = Pose(0.0, 0.0, 2.0, 0.0, 0.6), Pose(0.1, 0.08, 2.06, 0.0, 0.6)
    out = tick(make(), own_prev, own)
    i = out.internals
    # Leader at (t, 0): the estimate for the tick time 0.1 s from samples at -0.1 s and 0 s.
    assert (i.est_x, i.est_y, i.est_psi, i.est_age) == pytest.approx((0.1, 0.0, 0.0, 0.1))
    # Driven point: current position plus the last displacement scaled to one horizon (1 s).
    assert (i.drv_x, i.drv_y) == pytest.approx((0.08 + 0.8, 2.06 + 0.6))
    # Desired point: the slot of the leader predicted at t + H = 1.1 s.
    assert (i.des_x, i.des_y) == pytest.approx((1.1, 2.0))


def test_eq7_8_distances_from_the_current_position():
    own_prev, own = Pose(0.0, 0.0, 3.0, 0.0, 0.6), Pose(0.1, 0.08, 3.06, 0.0, 0.6)
    i = tick(make(), own_prev, own).internals
    assert i.d_driven == pytest.approx(1.0)  # 1 m/s for one horizon
    assert i.d_desired == pytest.approx(math.hypot(1.1 - 0.08, 2.0 - 3.06))


def test_eq10_11_headings_with_atan2_in_every_quadrant():
    # The follower is ahead of and to starboard of its slot: G lies behind it to port, where tan
    # alone would point the opposite way (departure 4).
    i = tick(make(), *moving_north(5.0, 3.0)).internals
    assert i.psi_desired == pytest.approx(math.atan2(2.0 - 3.0, 1.1 - 5.0))
    assert i.psi_desired < -math.pi / 2
    assert i.psi_driven == pytest.approx(0.0)
    for dx, dy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        d, psi = heading_to(0.0, 0.0, dx, dy, fallback=9.0)
        assert (d, psi) == pytest.approx((math.sqrt(2), math.atan2(dy, dx)))


def test_eq9_12_13_14_update_with_kv_1_reaches_the_desired_point_in_one_horizon():
    out = tick(make(), *moving_north(0.05, 2.01))
    i = out.internals
    delta = wrap_angle(i.psi_desired - i.psi_driven)
    assert delta == pytest.approx(math.atan2(-0.01, 1.05))
    # v(t) = v(t-1) + Kv (d_desired cos(delta) - d_driven) / H with v(t-1) = d_driven / H, Kv = 1.
    assert out.command.u_ref == pytest.approx(i.d_desired * math.cos(delta) / 1.0)
    # w(t) = 0 + Kw (psi_desired - psi_driven) / H.
    assert out.command.r_ref == pytest.approx(10.0 * delta / 1.0)
    assert (i.u_ref, i.r_ref) == (out.command.u_ref, out.command.r_ref)


# --------------------------------------------------------------------------------------------------
# Departures (numbered as in the module docstring)
# --------------------------------------------------------------------------------------------------


def test_departure_1_horizon_is_a_gain_parameter_and_at_least_one_period():
    out = tick(make(gains=Gains(horizon=2.0)), *moving_north(0.05, 2.0))
    assert out.internals.des_x == pytest.approx(2.1)  # the leader predicted 2 s ahead
    assert out.internals.d_driven == pytest.approx(2.0)
    with pytest.raises(ConfigError) as err:
        LAlphaController(SLOT, Gains(horizon=0.05), VehicleLimits(), 0.1, PaperEstimator())
    assert err.value.field == "horizon"


def test_departure_2_corrected_signs_speed_up_behind_and_turn_towards_the_slot():
    # Behind the slot and to port of it: G is farther than D and to starboard.
    out = tick(make(), *moving_north(-0.5, 1.9))
    i = out.internals
    assert i.d_desired > i.d_driven
    assert out.command.u_ref > 1.0
    assert out.command.r_ref > 0.0  # starboard = clockwise = positive
    # As printed, eq. 9 and eq. 12 would ask for the opposite.
    assert speed_correction(i.d_desired, i.d_driven, 1.0, 1.0) < 0.0  # (d_driven - d_desired)
    assert rate_correction(i.psi_desired, i.psi_driven, 10.0, 1.0) < 0.0  # (psi_driven - psi_desired)


def test_departure_3_slot_abeam_asks_for_no_speed_along_the_course():
    # The follower is level with G, 1 m to starboard of it: the plain distance (1 m) equals d_driven,
    # so eq. 9 would keep the speed; the along-course part is zero, so the follower slows right down.
    out = tick(make(), *moving_north(1.1, 3.0))
    assert out.internals.d_desired == pytest.approx(1.0)
    assert out.internals.psi_desired == pytest.approx(-math.pi / 2)
    assert out.command.u_ref == pytest.approx(0.0, abs=1e-12)


def test_departure_4_heading_difference_is_wrapped():
    assert rate_correction(3.1, -3.1, 10.0, 1.0) == pytest.approx(10.0 * (2 * math.pi - 6.2))
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-0.5) == pytest.approx(-0.5)
    assert wrap_angle(7.0) == pytest.approx(7.0 - 2 * math.pi)


def test_departure_5_driven_memory_does_not_depend_on_past_commands():
    fresh = tick(make(), *moving_north(0.3, 2.4))
    used = make()
    tick(used, *moving_north(-10.0, 40.0, t=-5.0))  # saturating commands long ago
    again = tick(used, *moving_north(0.3, 2.4))
    assert again.command == fresh.command


def test_departure_5_command_memory_accumulates_without_winding_up():
    c = make(memory="command")
    for s in (leader(-0.1), leader(0.0)):
        c.observe_leader(s)
    # Far behind the slot for 50 ticks: the accumulated speed sits at the limit, not above it.
    for k in range(50):
        out = c.step(Pose(0.1 * k, -20.0, 2.0, 0.0, 0.0), 0.1 * k)
    assert out.command.u_ref == 3.0
    first = c.step(Pose(5.0, -20.0, 2.0, 0.0, 0.0), 5.0).command.u_ref
    assert first == 3.0
    # Now far ahead of it: the very next tick comes off the limit (no wound-up excess to unwind).
    ahead = c.step(Pose(5.1, 30.0, 2.0, 0.0, 0.0), 5.1).command.u_ref
    assert ahead < 3.0


def test_departure_5_command_memory_adds_the_correction_to_the_previous_command():
    c = make(memory="command")
    own_prev, own = moving_north(0.05, 2.01)
    first = tick(c, own_prev, own)
    second = c.step(Pose(0.2, 0.15, 2.01, 0.0, 0.0), 0.2)
    i = second.internals
    delta = wrap_angle(i.psi_desired - i.psi_driven)
    dv = (i.d_desired * math.cos(delta) - i.d_driven) / 1.0
    assert second.command.u_ref == pytest.approx(min(3.0, max(0.0, first.command.u_ref + dv)))
    assert second.command.r_ref == pytest.approx(max(-1.0, min(1.0, first.command.r_ref + 10.0 * delta)))


def test_departure_6_commands_are_saturated():
    out = tick(make(), *moving_north(-30.0, 2.0))
    assert out.command.u_ref == 3.0
    out = tick(make(), *moving_north(1.0, 30.0))
    assert out.command.r_ref == -1.0
    out = tick(make(), *moving_north(30.0, 2.0))
    assert out.command.u_ref == 0.0


def test_departure_6_measured_speed_is_clamped_before_the_correction():
    # Moving at 5 m/s (faster than u_max = 3), G straight ahead 4 m away: 3 + (4 - 5) = 2, not 5 - 1.
    own_prev, own = moving_north(-2.9, 2.0, speed=5.0)
    out = tick(make(), own_prev, own)
    assert out.internals.d_driven == pytest.approx(5.0)
    assert out.internals.d_desired == pytest.approx(4.0)
    assert out.command.u_ref == pytest.approx(2.0)


def test_departure_7_driven_course_of_a_turning_follower_is_its_current_heading():
    rate, radius = 0.5, 2.0  # 1 m/s on a starboard circle centred at (0, 2 + radius)
    def on_circle(t: float) -> Pose:
        psi = rate * t
        return Pose(t, radius * math.sin(psi), 2.0 + radius * (1.0 - math.cos(psi)), 0.0, psi)
    out = tick(make(), on_circle(0.0), on_circle(0.1))
    assert out.internals.psi_driven == pytest.approx(0.05, abs=1e-12)
    # The plain chord of eq. 10 lags by half the turn over the interval.
    chord = math.atan2(on_circle(0.1).y - on_circle(0.0).y, on_circle(0.1).x - on_circle(0.0).x)
    assert chord == pytest.approx(0.025)


def test_departure_8_undefined_headings_fall_back_and_nothing_is_nan():
    # Not moving: psi_driven is the own heading.
    out = tick(make(), Pose(0.0, 3.0, 3.0, 0.0, 0.7), Pose(0.1, 3.0, 3.0, 0.0, 0.7))
    assert out.internals.psi_driven == pytest.approx(0.7)
    # Leader stopped, follower at rest on its slot: G = C, no heading to G.
    parked = (Pose(-0.1, 0.0, 0.0, 0.0, 0.0), Pose(0.0, 0.0, 0.0, 0.0, 0.0))
    out = tick(make(), Pose(0.0, 0.0, 2.0, 0.0, 0.3), Pose(0.1, 0.0, 2.0, 0.0, 0.3), parked)
    assert out.internals.d_desired == pytest.approx(0.0)
    assert out.internals.psi_desired == out.internals.psi_driven == pytest.approx(0.3)
    assert (out.command.u_ref, out.command.r_ref) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert not any(math.isnan(v) for v in out.internals.as_tuple(1))


def test_departure_9_irregular_samples_change_the_estimate_not_the_gains():
    own_prev, own = moving_north(0.05, 2.01)
    regular = tick(make(), own_prev, own)
    irregular = tick(make(), own_prev, own, (leader(-3.7), leader(-1.45)))
    assert irregular.command.u_ref == pytest.approx(regular.command.u_ref)
    assert irregular.command.r_ref == pytest.approx(regular.command.r_ref)
    assert irregular.internals.est_age == pytest.approx(1.55)
    # Own poses 0.25 s apart at 1 m/s: the driven speed divides by the real interval.
    slow = tick(make(), Pose(-0.15, -0.2, 2.0, 0.0, 0.0), Pose(0.1, 0.05, 2.0, 0.0, 0.0))
    assert slow.internals.d_driven == pytest.approx(1.0)


def test_departure_10_no_leader_data_holds_speed_heading_and_depth():
    c = make()
    out = c.step(Pose(0.0, 5.0, 5.0, 7.5, 1.0), 0.0)
    assert out.internals.mode == ControllerMode.NO_LEADER_DATA
    assert (out.command.u_ref, out.command.r_ref, out.command.z_ref) == (1.0, 0.0, 7.5)
    assert math.isnan(out.internals.des_x) and math.isnan(out.internals.est_age)
    # After tracking, losing the leader (a reset) holds the last speed and depth commands.
    c.observe_leader(leader(0.0, z=3.0))
    c.observe_leader(leader(0.1, z=3.0))
    tracked = c.step(Pose(0.2, -1.0, 2.0, 7.5, 0.0), 0.2)
    c.reset_leader()
    held = c.step(Pose(0.3, -0.9, 2.0, 7.4, 0.0), 0.3)
    assert held.internals.mode == ControllerMode.NO_LEADER_DATA
    assert (held.command.u_ref, held.command.r_ref) == (tracked.command.u_ref, 0.0)
    assert held.command.z_ref == tracked.command.z_ref == 3.0


def test_departure_10_one_sample_heads_for_the_held_pose_slot():
    c = make()
    c.observe_leader(Pose(0.0, 10.0, 0.0, 0.0, 0.0))
    out = c.step(Pose(0.5, 0.0, 0.0, 0.0, 0.0), 0.5)
    assert out.internals.mode == ControllerMode.ONE_SAMPLE
    assert (out.internals.des_x, out.internals.des_y) == pytest.approx((10.0, 2.0))
    # First own pose: the driven motion is the last speed command (u_cruise) along the heading.
    assert out.internals.d_driven == pytest.approx(1.0)
    assert (out.internals.drv_x, out.internals.drv_y) == pytest.approx((1.0, 0.0))
    c.observe_leader(Pose(1.0, 11.0, 0.0, 0.0, 0.0))
    assert c.step(Pose(1.0, 0.5, 0.0, 0.0, 0.0), 1.0).internals.mode == ControllerMode.TRACKING


def test_departure_11_depth_follows_the_leader_with_the_offset():
    formation = FormationParams(2.0, math.pi / 2, depth_offset=1.5)
    samples = (leader(-0.1, z=4.0, dz=0.1), leader(0.0, z=4.0, dz=0.1))
    out = tick(make(formation=formation), *moving_north(0.05, 2.0), samples)
    assert out.command.z_ref == pytest.approx(4.0 + 0.1 * 1.1 + 1.5)
    assert out.internals.des_z == out.command.z_ref


# --------------------------------------------------------------------------------------------------
# Interface, records and validation
# --------------------------------------------------------------------------------------------------


def test_internals_fill_a_controller_dtype_row_by_name():
    out = tick(make(), *moving_north(0.05, 2.01))
    row = np.array([out.internals.as_tuple(4)], dtype=CONTROLLER_DTYPE)[0]
    assert row["leader"] == 4
    fields = list(out.internals._fields)
    assert ["t", "leader", *fields[1:]] == list(CONTROLLER_DTYPE.names)
    for name in fields:
        assert row[name] == pytest.approx(getattr(out.internals, name))


def test_set_formation_moves_the_slot_and_reset_leader_forgets_samples():
    c = make()
    tick(c, *moving_north(0.05, 2.0))
    c.set_formation(FormationParams(3.0, math.pi))
    out = c.step(Pose(0.2, 0.15, 2.0, 0.0, 0.0), 0.2)
    assert (out.internals.des_x, out.internals.des_y) == pytest.approx((1.2 - 3.0, 0.0))
    assert (out.internals.l_d, out.internals.alpha_d) == (3.0, math.pi)
    c.reset_leader()  # a new leader, in a new slot: what the agent does
    c.set_formation(FormationParams(2.0, -math.pi / 2))
    out = c.step(Pose(0.3, 0.25, 2.0, 0.0, 0.0), 0.3)
    assert out.internals.mode == ControllerMode.NO_LEADER_DATA
    assert out.internals.alpha_d == -math.pi / 2


@pytest.mark.parametrize(
    ("make_bad", "field"),
    [
        (lambda: FormationParams(-2.0, 0.0), "l_d"),
        (lambda: FormationParams(0.0, 0.0), "l_d"),
        (lambda: FormationParams(2.0, math.nan), "alpha_d"),
        (lambda: FormationParams(2.0, 0.0, math.inf), "depth_offset"),
        (lambda: Gains(kv=math.nan), "kv"),
        (lambda: Gains(kw=-1.0), "kw"),
        (lambda: Gains(horizon=0.0), "horizon"),
        (lambda: VehicleLimits(u_max=0.0), "u_max"),
        (lambda: VehicleLimits(r_max=0.0), "r_max"),
        (lambda: VehicleLimits(u_cruise=5.0), "u_cruise"),
        (lambda: LAlphaController(SLOT, Gains(), VehicleLimits(), 0.0, PaperEstimator()), "dt"),
        (lambda: LAlphaController(SLOT, Gains(), VehicleLimits(), 0.1, PaperEstimator(), memory="x"),
         "memory"),
    ],
)
def test_bad_configuration_names_the_field(make_bad, field):
    with pytest.raises(ConfigError) as err:
        make_bad()
    assert err.value.field == field
