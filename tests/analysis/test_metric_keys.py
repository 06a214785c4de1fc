"""The metric keys are a public interface named in one place: the key classes spell exactly what
`run_metrics` produces, and the modules that read the metrics name no key it does not produce."""

from __future__ import annotations

import ast
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import auvform
from auvform.analysis.load import load_run
from auvform.analysis.metrics import METRIC_KEYS, MetricKey, run_metrics
from auvform.analysis.navigation import NAVIGATION_KEYS, NavigationKey
from auvform.analysis.path import LeaderKey
from auvform.config.loader import load_mission
from auvform.experiments.figures import metric_label
from auvform.experiments.results import RUN_ITEMS, Metric, flatten_metrics
from auvform.in_process import run_inproc

# A short run that has every part of the metrics: a physical channel (link quality), one follower with
# modelled navigation, a logged leader trajectory (cross-track error), three formation phases.
OVERRIDES = ["timing.duration_s=60", "inflection_points.0.at.t=20", "inflection_points.1.at.t=40",
             "channel.propagation.model=physical",
             "vehicles.f1.navigation={kind: dead_reckoning, dvl_noise_mps: 0.02, heading_noise: 0.5deg}"]

CONSUMERS = ("analysis/report.py", "analysis/tables.py", "experiments/paper.py", "experiments/results.py",
             "experiments/figures.py")
"""The modules that read `run_metrics` output by key."""
NOT_RUN_METRICS = {
    # bag_metrics' own additions (report and tables print them; tests/analysis/test_bag.py reads them)
    "source", "tracks", "unavailable", "topic", "type", "samples", "mean_rate_hz", "first_s", "last_s",
    "ticks", "gap_limit_s", "gaps",
    "t",  # paper: a column of the truth rows
    "metrics", "wall_s",  # results: the run record (metrics.json) around the metrics
    "runs",  # results: its own summary rows
}
"""Keys those modules read from dicts other than `run_metrics` output."""


def _values(keys: type) -> set[str]:
    return {v for k, v in vars(keys).items() if k.isupper()}


def _keys(obj: Any) -> Iterator[str]:
    """Every key of every mapping nested in a JSON-like value."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield k
            yield from _keys(v)
    elif isinstance(obj, list):
        for v in obj:
            yield from _keys(v)


def _literal_keys(path: Path) -> set[str]:
    """The string literals a module indexes with (`x["k"]`) or looks up (`x.get("k")`)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Subscript):
            key = node.slice
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get" \
                and node.args:
            key = node.args[0]
        else:
            continue
        if isinstance(key, ast.Constant) and isinstance(key.value, str):
            found.add(key.value)
    return found


@pytest.fixture(scope="module")
def metrics(tmp_path_factory: pytest.TempPathFactory, missions_dir: Path) -> dict[str, Any]:
    path = tmp_path_factory.mktemp("keys") / "run.mcap"
    run_inproc(load_mission(missions_dir / "formation_change_acoustic.yaml", OVERRIDES), path)
    return json.loads(json.dumps(run_metrics(load_run(path))))


def test_the_keys_are_the_public_names() -> None:
    # A rename breaks users' scripts, `auvsim analyze --json` readers and stored sweep results:
    # changing one of these must be deliberate.
    assert METRIC_KEYS == (
        "rms_position_error_m", "max_position_error_m", "final_position_error_m", "rms_range_error_m",
        "rms_bearing_error_rad", "settling_time_s", "overshoot_m", "min_separation_m", "control_effort",
        "packet_delivery_ratio", "mean_age_of_information_s")
    assert _values(MetricKey) == {*METRIC_KEYS, "frames_in_flight", "settling_band_m",
                                  "believed_rms_position_error_m"}
    assert NAVIGATION_KEYS == ("rms_error_m", "max_error_m", "final_error_m", "distance_m",
                               "error_per_distance")
    assert _values(NavigationKey) == {*NAVIGATION_KEYS, "modelled", "fixes"}
    assert _values(LeaderKey) == {"id", "rms_cross_track_error_m", "max_cross_track_error_m"}


def test_a_run_produces_exactly_the_keys_the_key_classes_name(metrics: dict[str, Any]) -> None:
    assert len(metrics["followers"]) == 3
    for entry in metrics["followers"].values():
        assert set(entry) - {"phases"} == _values(MetricKey)
        assert len(entry["phases"]) == 3
        for phase in entry["phases"]:
            assert set(phase) >= {*METRIC_KEYS, MetricKey.SETTLING_BAND_M, MetricKey.FRAMES_IN_FLIGHT}
    assert [set(entry) for entry in metrics["navigation"].values()] == [_values(NavigationKey)] * 4
    assert set(metrics["leader"]) == _values(LeaderKey)


def test_the_consumers_name_only_keys_the_metrics_produce(metrics: dict[str, Any]) -> None:
    produced = set(_keys(metrics))
    root = Path(auvform.__file__).parent
    unknown = {module: sorted(_literal_keys(root / module) - produced - NOT_RUN_METRICS)
               for module in CONSUMERS}
    assert unknown == {module: [] for module in CONSUMERS}


def test_every_run_item_of_the_results_has_a_value(metrics: dict[str, Any]) -> None:
    # A results lookup of a key the metrics lack gives an empty column instead of an error.
    flat = flatten_metrics({"metrics": metrics, "wall_s": 1.0})
    assert [c for c in flat if c.startswith("run.") and flat[c] is None] == []
    assert {c for c in flat if c.startswith("f1.")} == {f"f1.{k}" for k in METRIC_KEYS}


@pytest.mark.parametrize("column", [*(f"mean.{k}" for k in METRIC_KEYS), *(f"run.{k}" for k in RUN_ITEMS)])
def test_every_results_column_has_a_figure_label(column: str) -> None:
    metric = Metric.parse(column)
    assert metric.key not in metric_label(metric)  # the raw key is the label of an unknown one
