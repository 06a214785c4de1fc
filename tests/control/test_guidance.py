"""Leader guidance: the ideal trajectory follower and line-of-sight path following."""

from __future__ import annotations

import math

import pytest

from auvform.control.guidance import IdealTrajectoryFollower, LineOfSightGuidance
from auvform.control.lalpha import VehicleLimits
from auvform.control.trajectory import BlendedPath, curve, line
from auvform.errors import ConfigError
from auvform.state import Pose

PATH = BlendedPath(0.0, 0.0, 0.0, 1.0, [line(20.0), curve(10.0, math.pi / 2), line(20.0)], depth=6.0)
LIMITS = VehicleLimits(0.0, 2.5, math.radians(5.0), 1.5)


def _on(t: float, dx: float = 0.0, dy: float = 0.0, dpsi: float = 0.0) -> Pose:
    s = PATH.sample(t)
    return Pose(t, s.x + dx, s.y + dy, s.z, s.psi + dpsi)


def test_ideal_follower_on_schedule_is_pure_feed_forward():
    g = IdealTrajectoryFollower(PATH)
    for t in (5.0, 25.0):
        s = PATH.sample(t)
        cmd = g.command(_on(t), t)
        assert (cmd.u_ref, cmd.r_ref, cmd.z_ref) == pytest.approx((s.speed, s.yaw_rate, 6.0))
    assert g.command(_on(25.0), 25.0).r_ref == pytest.approx(0.1, rel=0.01)  # 1 m/s on a 10 m radius


def test_ideal_follower_corrections_pull_towards_the_scheduled_point():
    g = IdealTrajectoryFollower(PATH)
    behind = g.command(_on(5.0, dx=-1.0), 5.0)
    assert behind.u_ref == pytest.approx(1.0 + 0.2 * 1.0)
    starboard = g.command(_on(5.0, dy=1.0), 5.0)
    assert starboard.r_ref == pytest.approx(-0.1 * 1.0)
    yawed = g.command(_on(5.0, dpsi=0.2), 5.0)
    assert yawed.r_ref == pytest.approx(-0.5 * 0.2)
    off = IdealTrajectoryFollower(PATH, k_along=0.0, k_heading=0.0, k_cross=0.0)
    assert off.command(_on(5.0, dx=-1.0, dy=1.0, dpsi=0.2), 5.0).u_ref == pytest.approx(1.0)


def test_los_on_the_path_follows_its_curvature_and_speed():
    g = LineOfSightGuidance(PATH, lookahead=5.0, k_psi=0.5, limits=LIMITS)
    cmd = g.command(_on(25.0), 25.0)
    assert cmd.u_ref == pytest.approx(1.0, rel=1e-3)
    # No along-track correction: it found the path point of t = 25 s.
    assert cmd.u_ref == pytest.approx(PATH.sample(25.0).speed, abs=1e-7)
    assert cmd.r_ref == pytest.approx(LIMITS.r_max)  # 0.1 rad/s of curvature, saturated at 5 deg/s
    assert cmd.z_ref == 6.0


def test_los_turns_back_towards_the_path_and_catches_up_with_the_schedule():
    g = LineOfSightGuidance(PATH, lookahead=5.0, k_psi=0.5, limits=LIMITS)
    cmd = g.command(_on(5.0, dy=1.0), 5.0)  # 1 m to starboard on the straight
    assert cmd.r_ref == pytest.approx(max(-LIMITS.r_max, 0.5 * -math.atan2(1.0, 5.0)))
    assert cmd.r_ref < 0.0
    g.reset()
    cmd = g.command(_on(5.0, dx=-2.0), 5.0)  # 2 m (2 s) behind schedule
    assert cmd.u_ref == pytest.approx(1.0 + 0.1 * 2.0 * 1.0, abs=1e-7)  # the path point of t = 3 s


@pytest.mark.parametrize(
    ("make_bad", "field"),
    [
        (lambda: LineOfSightGuidance(PATH, 0.0, 0.5, LIMITS), "lookahead"),
        (lambda: LineOfSightGuidance(PATH, 5.0, -0.5, LIMITS), "k_psi"),
        (lambda: LineOfSightGuidance(PATH, 5.0, 0.5, LIMITS, k_along=math.nan), "k_along"),
        (lambda: IdealTrajectoryFollower(PATH, k_cross=-1.0), "k_cross"),
    ],
)
def test_bad_parameters_name_the_field(make_bad, field):
    with pytest.raises(ConfigError) as err:
        make_bad()
    assert err.value.field == field
