"""`auvsim tune` and its bounded Nelder-Mead optimiser."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from auvform.config.loader import load_mission, resolved_config
from auvform.errors import ConfigError
from auvform.experiments.optimize import nelder_mead
from auvform.experiments.tune import parse_param, resolved_value


def _quadratic(center: tuple[float, float]):
    calls: list[list[tuple[float, ...]]] = []

    def f(points: list[tuple[float, ...]]) -> list[float]:
        calls.append(points)
        return [(x - center[0]) ** 2 + 3.0 * (y - center[1]) ** 2 + 0.5 * (x - center[0]) * (y - center[1])
                for x, y in points]

    return f, calls


def test_finds_the_minimum_of_a_shifted_quadratic() -> None:
    f, _ = _quadratic((1.3, -0.7))
    r = nelder_mead(f, (0.0, 0.0), (-5.0, -5.0), (5.0, 5.0), budget=200, xtol=1e-5)
    assert r.converged
    assert r.x == pytest.approx((1.3, -0.7), abs=1e-3)
    assert r.fx == pytest.approx(0.0, abs=1e-6)


def test_respects_the_bounds_when_the_minimum_is_outside() -> None:
    f, calls = _quadratic((3.0, -2.0))
    r = nelder_mead(f, (1.0, 0.0), (0.0, -1.0), (2.0, 1.0), budget=100)
    assert r.x == pytest.approx((2.0, -1.0), abs=1e-3)  # the corner nearest the minimum
    for batch in calls:
        for x, y in batch:
            assert 0.0 <= x <= 2.0 and -1.0 <= y <= 1.0


def test_respects_the_budget_evaluates_the_simplex_as_one_batch_and_caches() -> None:
    f, calls = _quadratic((0.4, 0.6))
    r = nelder_mead(f, (0.0, 0.0), (-1.0, -1.0), (1.0, 1.0), budget=12, xtol=0.0)
    assert r.evaluations == 12 and not r.converged
    assert len(calls[0]) == 3  # the initial simplex at once (parallel evaluation)
    points = [p for batch in calls for p in batch]
    assert len(points) == len(set(points)) == 12  # no point evaluated twice
    assert r.fx == min(v for _, v in r.history)
    with pytest.raises(ValueError):
        nelder_mead(f, (0.0, 0.0), (-1.0, -1.0), (1.0, 1.0), budget=2)


def test_a_start_on_the_upper_bound_steps_inwards() -> None:
    f, calls = _quadratic((0.0, 0.0))
    nelder_mead(f, (1.0, 1.0), (-1.0, -1.0), (1.0, 1.0), budget=5)
    assert all(-1.0 <= c <= 1.0 for p in calls[0] for c in p)
    assert len(set(calls[0])) == 3


def test_param_shorthand_and_bounds() -> None:
    p = parse_param("controller.kv=0.2:5")
    assert (p.path, p.lower, p.upper) == ("vehicles.*.controller.kv", 0.2, 5.0)
    assert parse_param("vehicles.f1.controller.kw=1:40").path == "vehicles.f1.controller.kw"
    for bad in ("controller.kv=5:1", "controller.kv=1", "controller.kv=a:b"):
        with pytest.raises(ConfigError):
            parse_param(bad)


def test_reference_values_come_from_the_mission(missions_dir: Path) -> None:
    data = resolved_config(load_mission(missions_dir / "formation_change_acoustic.yaml"))
    assert resolved_value(data, "vehicles.*.controller.kv") == 1.0
    assert resolved_value(data, "vehicles.*.controller.horizon_s") == 5.0
    assert resolved_value(data, "vehicles.f3.formation.l_d") == 20.0
    assert resolved_value(data, "vehicles.*.controller.nothing") is None


def test_tune_end_to_end_on_a_short_mission(missions_dir: Path, tmp_path: Path) -> None:
    argv = [sys.executable, "-m", "auvform.cli", "tune", str(missions_dir / "paper" / "straight_1m.yaml"),
            "--param", "controller.kv=0.5:3", "--param", "controller.kw=2:30", "--budget", "5",
            "--set", "timing.duration_s=10", "--jobs", "2", "--out", str(tmp_path / "tune"), "--json"]
    res = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert [p["reference"] for p in d["params"]] == [1.0, 10.0]  # the paper's gains, from the file
    assert d["evaluations"] <= 5 and d["runs_failed"] == 0
    for p in d["params"]:
        assert p["lower"] <= p["optimum"] <= p["upper"]
    # The reference is inside the bounds and evaluated first, so the optimum cannot be worse.
    assert d["optimum_metric"] <= d["reference_metric"]
    ref, opt = d["reference_metric"], d["optimum_metric"]
    assert d["relative_gain"] == pytest.approx((ref - opt) / ref)
    assert (tmp_path / "tune" / "evaluations.csv").read_text().count("\n") == d["evaluations"] + 1
    # A second call finds every run in the cache.
    again = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    d2 = json.loads(again.stdout)
    assert d2["runs_started"] == 0 and d2["optimum_metric"] == d["optimum_metric"]
    assert math.isfinite(d2["reference_metric"])
