"""Leader estimators: eq. 5 generalised, the hold baseline and the CTRV Kalman filter."""

from __future__ import annotations

import math

import pytest

from auvform.control.estimators import (
    CtrvKalmanEstimator,
    HoldEstimator,
    PaperEstimator,
    ctrv_predict,
    make_estimator,
)
from auvform.errors import ConfigError
from auvform.state import Pose

NAMES = ("paper", "hold", "kalman")


def _straight(t: float) -> Pose:
    # 1.2 m/s on a heading of 30 degrees, descending at 0.05 m/s.
    psi = math.radians(30.0)
    return Pose(t, 3.0 + 1.2 * t * math.cos(psi), -2.0 + 1.2 * t * math.sin(psi), 5.0 + 0.05 * t, psi)


def _turning(t: float, speed: float = 1.5, rate: float = math.radians(3.0)) -> Pose:
    psi = rate * t
    return Pose(t, speed / rate * math.sin(psi), speed / rate * (1.0 - math.cos(psi)), 2.0, psi)


@pytest.mark.parametrize("name", NAMES)
def test_no_sample_no_estimate(name):
    assert make_estimator(name).estimate(3.0) is None


@pytest.mark.parametrize("name", NAMES)
def test_one_sample_is_held_with_zero_velocity(name):
    est = make_estimator(name)
    est.observe(Pose(2.0, 1.0, 2.0, 3.0, 0.5))
    e = est.estimate(7.0)
    assert (e.x, e.y, e.z, e.psi) == pytest.approx((1.0, 2.0, 3.0, 0.5))
    assert (e.vx, e.vy, e.r) == (0.0, 0.0, 0.0)
    assert (e.age, e.n_samples) == (5.0, 1)


def test_paper_is_exact_for_constant_velocity_with_irregular_delayed_samples():
    est = PaperEstimator()
    # Samples taken at irregular times and each used a few seconds after it was taken.
    for t_sample, t_query in ((0.0, 2.7), (0.37, 3.1), (1.9, 4.4), (6.25, 9.0), (6.3, 13.5)):
        est.observe(_straight(t_sample))
        e = est.estimate(t_query)
        if e.n_samples < 2:
            continue
        truth = _straight(t_query)
        assert (e.x, e.y, e.z, e.psi) == pytest.approx((truth.x, truth.y, truth.z, truth.psi), abs=1e-9)
        assert e.age == pytest.approx(t_query - t_sample)
        assert math.hypot(e.vx, e.vy) == pytest.approx(1.2)


def test_paper_extrapolates_the_heading_with_its_rate():
    # Eq. 5 acts on the whole pose vector, yaw included: psi(t+1) = 2 psi(t) - psi(t-1).
    est = PaperEstimator()
    est.observe(Pose(0.0, 0.0, 0.0, 0.0, 3.0))
    est.observe(Pose(1.0, 0.0, 0.0, 0.0, -3.1))  # turned +0.183 rad through +-pi
    e = est.estimate(2.0)
    step = 2 * math.pi - 6.1
    assert e.r == pytest.approx(step)
    assert e.psi == pytest.approx(-3.1 + step)


@pytest.mark.parametrize("name", NAMES)
def test_older_and_duplicate_samples_are_ignored(name):
    est = make_estimator(name)
    for t in (0.0, 1.0, 2.0):
        est.observe(_straight(t))
    before = est.estimate(3.0)
    est.observe(_straight(2.0))  # duplicate
    est.observe(Pose(1.5, 99.0, 99.0, 99.0, 1.0))  # delivered out of order
    est.observe(Pose(2.5, math.nan, 0.0, 0.0, 0.0))  # corrupt
    assert est.estimate(3.0) == before
    assert before.n_samples == 3


@pytest.mark.parametrize("name", NAMES)
def test_reset_forgets_everything(name):
    est = make_estimator(name)
    est.observe(_straight(0.0))
    est.observe(_straight(1.0))
    est.reset()
    assert est.estimate(2.0) is None
    est.observe(_straight(5.0))
    assert est.estimate(5.0).n_samples == 1


def test_hold_ignores_motion():
    est = HoldEstimator()
    est.observe(_straight(0.0))
    est.observe(_straight(1.0))
    e = est.estimate(10.0)
    truth = _straight(1.0)
    assert (e.x, e.y, e.vx, e.age) == (truth.x, truth.y, 0.0, 9.0)


def test_paper_uses_real_timestamps_across_missing_samples():
    est = PaperEstimator()
    est.observe(_straight(0.0))
    est.observe(_straight(40.0))  # everything between was lost
    truth = _straight(45.0)
    e = est.estimate(45.0)
    assert (e.x, e.y) == pytest.approx((truth.x, truth.y), abs=1e-9)


def _rms_error(name: str, **params: float) -> tuple[float, float]:
    """RMS and max position error on a turning leader seen through 4 s old samples every 4 s,
    one in three lost, estimated at 10 Hz over 100 s after a 20 s start."""
    est = make_estimator(name, **params)
    errors = []
    for k in range(1201):
        t = k * 0.1
        if k % 40 == 0 and k >= 40:
            taken = t - 4.0
            if round(taken / 4.0) % 3 != 2:
                est.observe(_turning(taken))
        if t >= 20.0:
            e = est.estimate(t)
            truth = _turning(t)
            errors.append(math.hypot(e.x - truth.x, e.y - truth.y))
    return math.sqrt(sum(x * x for x in errors) / len(errors)), max(errors)


def test_kalman_beats_hold_and_paper_on_a_turning_leader_with_old_sparse_samples():
    hold, _ = _rms_error("hold")
    paper, _ = _rms_error("paper")
    kalman, kalman_max = _rms_error("kalman")
    # Measured: hold 11.2 m, paper 4.0 m, kalman 0.04 m RMS.
    assert hold > 5.0
    assert paper < hold
    assert kalman < 0.1 * paper
    assert kalman_max < 0.5


def test_kalman_converges_on_a_straight_leader():
    est = CtrvKalmanEstimator()
    for k in range(10):
        est.observe(_straight(2.0 * k))
    e = est.estimate(21.0)
    truth = _straight(21.0)
    assert math.hypot(e.x - truth.x, e.y - truth.y) < 0.05
    assert math.hypot(e.vx, e.vy) == pytest.approx(1.2, abs=0.02)
    assert e.r == pytest.approx(0.0, abs=1e-3)
    assert e.z == _straight(18.0).z  # depth: the newest sample's


def test_kalman_survives_a_long_gap():
    est = CtrvKalmanEstimator()
    for t in (0.0, 4.0, 8.0, 300.0, 304.0):
        est.observe(_turning(t))
    e = est.estimate(306.0)
    truth = _turning(306.0)
    assert math.hypot(e.x - truth.x, e.y - truth.y) < 1.0


def test_ctrv_prediction_turns_and_tends_to_a_straight_line():
    # A quarter circle of radius 10 to starboard from heading north.
    x, y, psi = ctrv_predict(0.0, 0.0, 0.0, 1.0, 0.1, 5 * math.pi)
    assert (x, y, psi) == pytest.approx((10.0, 10.0, math.pi / 2))
    a = ctrv_predict(1.0, 2.0, 0.4, 2.0, 1e-7, 3.0)
    b = ctrv_predict(1.0, 2.0, 0.4, 2.0, 0.0, 3.0)
    assert a == pytest.approx(b, abs=1e-6)


def test_unknown_estimator_lists_the_valid_names():
    with pytest.raises(ConfigError) as err:
        make_estimator("oracle")
    assert err.value.field == "estimator"
    assert "hold, kalman, paper" in str(err.value)


def test_unknown_parameter_is_named():
    with pytest.raises(ConfigError) as err:
        make_estimator("kalman", sigma_velocity=1.0)
    assert err.value.field == "sigma_velocity"
    with pytest.raises(ConfigError) as err:
        make_estimator("paper", process_noise=1.0)
    assert err.value.field == "process_noise"


def test_bad_kalman_parameter_is_named():
    with pytest.raises(ConfigError) as err:
        make_estimator("kalman", measurement_noise=-1.0)
    assert err.value.field == "measurement_noise"
