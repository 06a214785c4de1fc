"""Dead reckoning, position fixes and ranging: the pure navigation code against figures worked out
on paper (the budget in `auvform.navigation.navigator`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvform.navigation import (
    FixesSpec,
    GpsFixSpec,
    NavigationSpec,
    Navigator,
    PositionFilter,
    UsblFixSpec,
    measured_range,
)

DT = 0.1


def expected_drift_m2(spec: NavigationSpec, speed: float, duration_s: float, dt: float) -> float:
    """E|e|^2 (m^2) of the dead-reckoning error after a straight run without fixes (the budget in the
    docstring of `auvform.navigation.navigator`)."""
    distance = speed * duration_s
    return ((spec.dvl_scale_sigma ** 2 + spec.heading_bias_sigma ** 2) * distance ** 2
            + 2.0 * spec.dvl_noise_mps ** 2 * dt * duration_s
            + spec.heading_noise ** 2 * speed ** 2 * dt * duration_s
            + (0.5 * spec.heading_noise ** 2 * distance) ** 2)


def _state(x: float, y: float, z: float, psi: float) -> tuple[float, ...]:
    return (x, y, z, 0.0, 0.0, psi, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _straight(nav: Navigator, speed: float, duration_s: float, depth: float = 10.0,
              heading: float = 0.3) -> tuple[float, float]:
    """Run `nav` along a straight line; the final horizontal error (north, east)."""
    n = round(duration_s / DT)
    c, s = math.cos(heading), math.sin(heading)
    pose = None
    for k in range(n + 1):
        d = speed * k * DT
        pose = nav.step(k * DT, _state(c * d, s * d, depth, heading))
    return pose.x - c * speed * n * DT, pose.y - s * speed * n * DT


def test_with_every_error_zero_dead_reckoning_is_exactly_the_truth() -> None:
    spec = NavigationSpec(kind="dead_reckoning", fixes=FixesSpec(usbl=UsblFixSpec(interval_s=5.0)))
    # A fix with no dead-reckoning error has nothing to correct either (its noise moves nothing
    # while the filter's variance is 0).
    nav = Navigator(spec, seed=3, address=1, dt=DT)
    for k in range(2000):
        t = k * DT
        truth = _state(20 * math.sin(0.01 * t) + 0.37 * t, 5 * math.cos(0.02 * t), 3 + math.sin(t), 0.1 * t)
        pose = nav.step(t, truth)
        assert (pose.x, pose.y, pose.z, pose.psi) == (truth[0], truth[1], truth[2], truth[5])


@pytest.mark.parametrize("spec", [
    NavigationSpec(kind="dead_reckoning", dvl_scale_sigma=0.004, heading_bias_sigma=math.radians(0.3)),
    NavigationSpec(kind="dead_reckoning", dvl_noise_mps=0.05, heading_noise=math.radians(2.0)),
    NavigationSpec(kind="dead_reckoning", dvl_noise_mps=0.02, dvl_scale_sigma=0.002,
                   heading_bias_sigma=math.radians(0.1), heading_noise=math.radians(0.5)),
], ids=["constant-errors", "white-noise", "all"])
def test_the_error_of_a_long_straight_run_grows_as_the_budget_predicts(spec: NavigationSpec) -> None:
    speed, duration = 1.5, 300.0
    seeds = 120
    squared = []
    for seed in range(seeds):
        ex, ey = _straight(Navigator(spec, seed=seed, address=2, dt=DT), speed, duration)
        squared.append(ex * ex + ey * ey)
    expected = expected_drift_m2(spec, speed, duration, DT)
    mean = float(np.mean(squared))
    # |e|^2 is about sigma^2 times a chi-square with 2 degrees of freedom: the mean of 120 has a
    # relative standard deviation of about 1/sqrt(120) = 9 %; 3.5 of those is the tolerance.
    assert mean == pytest.approx(expected, rel=0.32)


def test_the_error_is_proportional_to_distance_with_constant_errors() -> None:
    spec = NavigationSpec(kind="dead_reckoning", dvl_scale_sigma=0.01)
    nav = Navigator(spec, seed=5, address=0, dt=DT)
    ex, ey = _straight(nav, 2.0, 100.0)
    # The scale-factor error alone: along track, exactly s * distance.
    assert math.hypot(ex, ey) == pytest.approx(abs(nav.scale_error) * 200.0, rel=1e-9)


def _final_errors(spec: NavigationSpec, depth: float, seeds: int = 30) -> np.ndarray:
    return np.array([math.hypot(*_straight(Navigator(spec, seed=s, address=1, dt=DT), 1.5, 600.0,
                                           depth=depth)) for s in range(seeds)])


DRIFTING = dict(kind="dead_reckoning", dvl_noise_mps=0.02, dvl_scale_sigma=0.01,
                heading_bias_sigma=math.radians(1.0), heading_noise=math.radians(0.5))


def test_usbl_fixes_from_a_station_bound_the_error() -> None:
    free = _final_errors(NavigationSpec(**DRIFTING), depth=20.0)
    usbl = UsblFixSpec(interval_s=10.0, range_fraction=0.005, floor_m=0.5, station=(0.0, 0.0, 0.0))
    fixed = _final_errors(NavigationSpec(**DRIFTING, fixes=FixesSpec(usbl=usbl)), depth=20.0)
    # Without fixes: about 2 % of 900 m. With them, about the fix error at the end of the run (900 m
    # from the station: 5 m per axis, 7 m horizontal), whatever the run's length.
    assert np.sqrt(np.mean(free ** 2)) > 12.0
    assert np.sqrt(np.mean(fixed ** 2)) < 8.0
    longer = UsblFixSpec(interval_s=10.0, range_fraction=0.0, floor_m=1.0)
    fixed_1m = _final_errors(NavigationSpec(**DRIFTING, fixes=FixesSpec(usbl=longer)), depth=20.0)
    assert np.sqrt(np.mean(fixed_1m ** 2)) < 2.0


def test_gps_fixes_apply_only_at_the_surface() -> None:
    spec = NavigationSpec(**DRIFTING, fixes=FixesSpec(gps=GpsFixSpec(interval_s=1.0, sigma_m=2.0)))
    submerged = _final_errors(spec, depth=20.0, seeds=10)
    surfaced = _final_errors(spec, depth=0.0, seeds=10)
    free = _final_errors(NavigationSpec(**DRIFTING), depth=20.0, seeds=10)
    assert np.array_equal(submerged, free)  # same streams, no fix taken
    # About one fix's error (2 m per axis, 2.8 m horizontal), against 12 m without fixes.
    assert np.sqrt(np.mean(surfaced ** 2)) < 4.0
    assert np.sqrt(np.mean(free ** 2)) > 3 * np.sqrt(np.mean(surfaced ** 2))


def test_the_filter_weighs_a_fix_by_the_variances() -> None:
    f = PositionFilter(p0=4.0)
    k = f.update(3.0, -1.0, sigma_m=2.0)  # equal variances: halfway
    assert k == pytest.approx(0.5)
    assert (f.ex, f.ey, f.p) == pytest.approx((1.5, -0.5, 2.0))
    f.predict(0.5, 0.5, q=1.0)
    assert (f.ex, f.ey, f.p) == pytest.approx((2.0, 0.0, 3.0))


def test_a_remote_fix_is_compared_with_the_estimate_of_its_own_time() -> None:
    spec = NavigationSpec(kind="dead_reckoning", dvl_scale_sigma=0.05)
    nav = Navigator(spec, seed=1, address=1, dt=DT)
    for k in range(101):
        nav.step(k * DT, _state(1.0 * k * DT, 0.0, 5.0, 0.0))
    before_x = nav.filter.ex
    error_at_50 = nav.error_at(50)
    assert error_at_50[0] == pytest.approx(nav.scale_error * 5.0, rel=1e-9)
    # A perfect source, no USBL error: the fix says where the vehicle was at tick 50 exactly, so the
    # error made up to then is corrected and what was added since stays.
    nav.apply_remote_fix(50, 0.0, 0.0, slant_range_m=10.0, range_fraction=0.0, floor_m=1e-9)
    assert nav.filter.ex == pytest.approx(before_x - error_at_50[0], abs=1e-6)


def test_each_vehicle_draws_its_own_errors_and_repeats_them() -> None:
    spec = NavigationSpec(**DRIFTING)
    a = _straight(Navigator(spec, seed=7, address=1, dt=DT), 1.0, 50.0)
    b = _straight(Navigator(spec, seed=7, address=1, dt=DT), 1.0, 50.0)
    c = _straight(Navigator(spec, seed=7, address=2, dt=DT), 1.0, 50.0)
    assert a == b
    assert a != c


@pytest.mark.parametrize("offset", [0.001, -0.004, 0.02])
def test_the_range_error_is_the_speed_of_sound_times_the_clock_offset(offset: float) -> None:
    c = 1500.0
    true_range = 345.0
    t_tx = 12.3
    arrival = t_tx + true_range / c
    sender = NavigationSpec()
    receiver = NavigationSpec(clock_offset_s=offset)
    assert measured_range(c, t_tx, arrival, sender, receiver) - true_range == pytest.approx(c * offset)
    # The sender's offset counts the other way, and equal offsets cancel (synchronised clocks).
    assert measured_range(c, t_tx, arrival, receiver, sender) - true_range == pytest.approx(-c * offset)
    assert measured_range(c, t_tx, arrival, receiver, receiver) == pytest.approx(true_range)


def test_clock_drift_adds_a_range_error_that_grows_with_time() -> None:
    receiver = NavigationSpec(clock_drift_ppm=10.0)  # 10 us per second
    c, t = 1500.0, 1000.0
    error = measured_range(c, t, t + 0.2, NavigationSpec(), receiver) - 300.0
    assert error == pytest.approx(c * 10e-6 * (t + 0.2))
