"""The Desai-Ostrowski-Kumar l-psi baseline: its linearisation, its equilibrium and its interface."""

from __future__ import annotations

import math

import pytest

from auvform.control.desai import DesaiController, DesaiGains
from auvform.control.estimators import LeaderEstimate, PaperEstimator
from auvform.control.lalpha import FormationParams, VehicleLimits
from auvform.errors import ConfigError
from auvform.messages import ControllerMode
from auvform.state import Pose

SLOT = FormationParams(2.0, math.pi / 2)
WIDE = VehicleLimits(u_min=-10.0, u_max=10.0, r_max=10.0, u_cruise=1.0)


class FixedEstimator:
    """An estimator that always returns the same leader state (for checking the control law)."""

    def __init__(self, estimate: LeaderEstimate):
        self._estimate = estimate

    def observe(self, sample: Pose) -> None:
        pass

    def estimate(self, t: float) -> LeaderEstimate:
        return self._estimate

    def reset(self) -> None:
        pass


def _separation_bearing(qx, qy, rx, ry, leader_psi):
    return math.hypot(qx - rx, qy - ry), math.atan2(qy - ry, qx - rx) - leader_psi


def test_commands_make_separation_and_bearing_converge_at_the_chosen_rates():
    d, k1, k2 = 0.5, 0.8, 1.3
    lead = LeaderEstimate(x=1.0, y=-2.0, z=0.0, psi=0.3, vx=1.1 * math.cos(0.3), vy=1.1 * math.sin(0.3),
                          r=0.08, age=0.0, n_samples=5)
    c = DesaiController(SLOT, DesaiGains(k1, k2), WIDE, 0.1, FixedEstimator(lead), d=d)
    own = Pose(0.0, 1.5, 1.0, 0.0, 0.2)
    cmd = c.step(own, 0.0).command

    def state(h: float) -> tuple[float, float]:
        # Leader and follower both move for h seconds with their velocities and yaw rates.
        lpsi = lead.psi + lead.r * h
        lx, ly = lead.x + lead.vx * h, lead.y + lead.vy * h
        rx, ry = lx + d * math.cos(lpsi), ly + d * math.sin(lpsi)
        fpsi = own.psi + cmd.r_ref * h
        fx = own.x + cmd.u_ref * math.cos(own.psi) * h
        fy = own.y + cmd.u_ref * math.sin(own.psi) * h
        return _separation_bearing(fx + d * math.cos(fpsi), fy + d * math.sin(fpsi), rx, ry, lpsi)

    h = 1e-6
    (l0, a0), (l1, a1) = state(0.0), state(h)
    assert (l1 - l0) / h == pytest.approx(k1 * (SLOT.l_d - l0), rel=1e-3)
    assert (a1 - a0) / h == pytest.approx(k2 * (SLOT.alpha_d - a0), rel=1e-3)


def _straight_leader(c: DesaiController) -> None:
    for t in (-0.1, 0.0):
        c.observe_leader(Pose(t, t, 0.0, 0.0, 0.0))


def test_on_the_slot_it_matches_the_leader():
    c = DesaiController(SLOT, DesaiGains(), VehicleLimits(), 0.1, PaperEstimator())
    _straight_leader(c)
    out = c.step(Pose(0.0, 0.0, 2.0, 0.0, 0.0), 0.0)
    assert out.command.u_ref == pytest.approx(1.0)
    assert out.command.r_ref == pytest.approx(0.0, abs=1e-12)
    assert out.internals.d_desired == pytest.approx(0.0, abs=1e-12)
    assert out.internals.mode == ControllerMode.TRACKING


def test_commands_are_saturated():
    c = DesaiController(SLOT, DesaiGains(), VehicleLimits(), 0.1, PaperEstimator())
    _straight_leader(c)
    out = c.step(Pose(0.0, -40.0, 2.0, 0.0, 0.0), 0.0)
    assert out.command.u_ref == 3.0
    out = c.step(Pose(0.1, 0.1, 30.0, 0.0, 0.0), 0.1)
    assert abs(out.command.r_ref) == 1.0


def test_internals_have_nan_where_there_is_no_analogue():
    c = DesaiController(SLOT, DesaiGains(), VehicleLimits(), 0.1, PaperEstimator())
    _straight_leader(c)
    i = c.step(Pose(0.0, -1.0, 3.0, 0.0, 0.0), 0.0).internals
    assert (i.des_x, i.des_y) == pytest.approx((0.0, 2.0))  # the slot of the follower's centre
    assert i.d_desired == pytest.approx(math.hypot(1.0, 1.0))
    assert all(math.isnan(v) for v in (i.drv_x, i.drv_y, i.d_driven, i.psi_driven, i.psi_desired))
    assert (i.est_x, i.est_age) == pytest.approx((0.0, 0.0))


def test_without_leader_data_it_holds_speed_heading_and_depth():
    c = DesaiController(SLOT, DesaiGains(), VehicleLimits(), 0.1, PaperEstimator())
    out = c.step(Pose(0.0, 0.0, 0.0, 4.0, 0.0), 0.0)
    assert out.internals.mode == ControllerMode.NO_LEADER_DATA
    assert (out.command.u_ref, out.command.r_ref, out.command.z_ref) == (1.0, 0.0, 4.0)
    _straight_leader(c)
    c.reset_leader()  # a new leader, in a new slot: what the agent does
    c.set_formation(FormationParams(3.0, math.pi))
    assert c.step(Pose(0.1, 0.0, 0.0, 4.0, 0.0), 0.1).internals.mode == ControllerMode.NO_LEADER_DATA
    assert c.formation.l_d == 3.0


@pytest.mark.parametrize(
    ("make_bad", "field"),
    [
        (lambda: DesaiGains(k1=math.nan), "k1"),
        (lambda: DesaiGains(k2=-1.0), "k2"),
        (lambda: DesaiController(SLOT, DesaiGains(), VehicleLimits(), 0.1, PaperEstimator(), d=0.0), "d"),
        (lambda: DesaiController(SLOT, DesaiGains(), VehicleLimits(), -0.1, PaperEstimator()), "dt"),
    ],
)
def test_bad_configuration_names_the_field(make_bad, field):
    with pytest.raises(ConfigError) as err:
        make_bad()
    assert err.value.field == field
