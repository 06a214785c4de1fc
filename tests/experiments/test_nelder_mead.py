"""The budgeted Nelder-Mead of `auvsim tune --sampler nelder-mead`, on functions whose minimum is known."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvform.experiments.nelder_mead import Point, nelder_mead

LOWER, UPPER = (0.2, 1.0), (20.0, 200.0)


class Recorder:
    """A batch objective that records every call."""

    def __init__(self, f) -> None:
        self.f, self.calls = f, []

    def __call__(self, points: list[Point]) -> list[float]:
        self.calls.append(list(points))
        return [self.f(p) for p in points]

    @property
    def points(self) -> list[Point]:
        return [p for call in self.calls for p in call]


def bowl(p: Point) -> float:
    return (p[0] - 11.0) ** 2 + 0.01 * (p[1] - 45.0) ** 2


def test_it_walks_from_the_start_to_the_minimum_of_a_bowl() -> None:
    rec = Recorder(bowl)
    res = nelder_mead(rec, (1.0, 10.0), LOWER, UPPER, budget=80)
    # The start and its simplex (0.2 of each range away) first, as one batch.
    assert rec.calls[0] == [(1.0, 10.0), (4.96, 10.0), (1.0, 49.8)]
    assert all(len(call) == 1 for call in rec.calls[1:])
    assert res.x == pytest.approx((11.0, 45.0), abs=0.05)
    assert res.fx == min(bowl(p) for p in rec.points) and res.points == len(rec.points)


def test_the_budget_counts_distinct_points_and_is_never_exceeded() -> None:
    for budget in (1, 2, 3, 7, 30):
        rec = Recorder(bowl)
        res = nelder_mead(rec, (1.0, 10.0), LOWER, UPPER, budget=budget)
        assert len(rec.points) == len(set(rec.points)) == res.points == budget


def test_a_search_given_what_it_has_met_goes_on_exactly_where_it_stopped() -> None:
    whole = Recorder(bowl)
    nelder_mead(whole, (2.0, 20.0), LOWER, UPPER, budget=25)
    first = Recorder(bowl)
    nelder_mead(first, (2.0, 20.0), LOWER, UPPER, budget=10)
    rest = Recorder(bowl)
    res = nelder_mead(rest, (2.0, 20.0), LOWER, UPPER, budget=25, known={p: bowl(p) for p in first.points})
    assert not set(rest.points) & set(first.points)  # nothing evaluated twice
    assert first.points + rest.points == whole.points
    assert res.points == 25


def test_a_minimum_beyond_the_box_is_found_on_its_bound() -> None:
    rec = Recorder(lambda p: -p[0] + 0.001 * (p[1] - 100.0) ** 2)
    res = nelder_mead(rec, (1.0, 10.0), LOWER, UPPER, budget=60)
    assert res.x[0] == UPPER[0]
    assert all(LOWER[i] <= p[i] <= UPPER[i] for p in rec.points for i in range(2))


def test_a_log_scale_steps_by_factors() -> None:
    rec = Recorder(lambda p: (math.log(p[0]) - math.log(3.0)) ** 2)
    res = nelder_mead(rec, (0.01,), (0.001,), (1000.0,), (True,), budget=40, digits=6)
    # 0.2 of six decades from 0.01 is a factor of 10 ** 1.2.
    assert rec.calls[0] == [(0.01,), (round(0.01 * 10 ** 1.2, 6),)]
    assert res.x[0] == pytest.approx(3.0, rel=0.02)


def test_a_start_at_the_upper_bound_steps_inwards() -> None:
    rec = Recorder(bowl)
    nelder_mead(rec, (20.0, 200.0), LOWER, UPPER, budget=5)
    assert rec.calls[0] == [(20.0, 200.0), (16.04, 200.0), (20.0, 160.2)]


def test_a_failed_point_counts_as_the_worst_and_the_search_turns_away_from_it() -> None:
    rec = Recorder(lambda p: math.nan if p[0] > 15.0 else bowl(p))  # as a tune point whose runs failed
    res = nelder_mead(rec, (14.0, 100.0), LOWER, UPPER, budget=60)
    assert any(p[0] > 15.0 for p in rec.points)
    assert res.x == pytest.approx((11.0, 45.0), abs=0.1)


@settings(max_examples=60, deadline=None)
@given(start=st.tuples(st.floats(-5, 30), st.floats(-10, 300)),
       centre=st.tuples(st.floats(-5, 30), st.floats(-10, 300)),
       budget=st.integers(1, 40), step=st.floats(0.01, 1.0))
def test_every_point_lies_in_the_box_and_the_best_is_the_best_met(start, centre, budget, step) -> None:
    rec = Recorder(lambda p: abs(p[0] - centre[0]) + abs(p[1] - centre[1]) / 10)
    res = nelder_mead(rec, start, LOWER, UPPER, budget=budget, initial_step=step)
    assert 1 <= len(rec.points) == len(set(rec.points)) <= budget
    assert all(LOWER[i] <= p[i] <= UPPER[i] for p in rec.points for i in range(2))
    assert res.fx == min(rec.f(p) for p in rec.points)


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="same, non-zero length"):
        nelder_mead(bowl, (1.0,), LOWER, UPPER, budget=5)
    with pytest.raises(ValueError, match="lower bound"):
        nelder_mead(bowl, (1.0, 1.0), (1.0, 1.0), (1.0, 2.0), budget=5)
    with pytest.raises(ValueError, match="log scale"):
        nelder_mead(bowl, (1.0, 1.0), (0.0, 1.0), (1.0, 2.0), (True, False), budget=5)
    with pytest.raises(ValueError, match="budget"):
        nelder_mead(bowl, (1.0, 10.0), LOWER, UPPER, budget=0)
