"""The mission edge, fed anything (Hypothesis): a shipped mission with one field mutated, `--set PATH=VALUE`
strings and mangled YAML text each give a typed Mission whose every vehicle can start, or problems that
name a field; never another exception. Below the properties, one test per defect they found."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvform.config.loader import load_mission_data, mission_from_data, mission_problems
from auvform.errors import ConfigError
from auvform.onboard.factory import make_trajectory, vehicle_problems

ROOT = Path(__file__).resolve().parents[2]
MISSIONS = sorted(p for p in (ROOT / "mission").rglob("*.yaml")
                  if "sweeps" not in (yaml.safe_load(p.read_text()) or {}))
RAW = {p.relative_to(ROOT).as_posix(): load_mission_data(p.read_text(), str(p)) for p in MISSIONS}

# Deterministic in CI: the same examples every run; few enough that the file takes some 10 s.
FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

_SPECIAL_TEXT = ["", " ", "nan", ".nan", "inf", "-.inf", "1e400", "1e-3", "1e400deg", "nandeg", "pi/0",
                 "0*pi", "90deg", "pi/2", "leader", "f1", "station", "/", "/a b", "é", "\x00", "x" * 300,
                 "role=follower"]
scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, -1, 1, 2, 255, 256, 2**63, 2**64, 10**30]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 1e-300, -0.0, 1e12, 1e-9]),
    st.sampled_from(_SPECIAL_TEXT), st.text(max_size=8),
)
keys = st.sampled_from(["id", "x", "t", "model", "kind", "a"]) | st.text(max_size=4)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(keys, inner, max_size=3)), max_leaves=6)


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a value inside raw mission data (keys and list indexes), the data itself excepted."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += _paths(v, (*prefix, i))
    return out


PATHS = {name: _paths(raw) for name, raw in RAW.items()}


def _parent(raw: Any, path: tuple[Any, ...]) -> Any:
    for key in path[:-1]:
        raw = raw[key]
    return raw


def _mutate(raw: dict[str, Any], path: tuple[Any, ...], how: str, value: Any) -> None:
    parent, key = _parent(raw, path), path[-1]
    if how == "replace":
        parent[key] = value
    elif how == "delete":
        del parent[key]
    elif how == "unknown" and isinstance(parent[key], dict):
        parent[key]["zz_unknown"] = value
    elif how == "wrap_list":
        parent[key] = [parent[key]]
    elif how == "wrap_map":
        parent[key] = {"value": parent[key]}


def _assert_edge(raw: dict[str, Any], overrides: list[str] = ()) -> tuple[Any, list[Any]]:
    """The edge's property: a mission whose every vehicle can start, or ConfigErrors; problems name a field.
    Anything else (a traceback) fails the test."""
    mission, problems = mission_problems(raw, overrides)
    if mission is None:
        assert problems, "refused without a problem"
        for problem in problems:
            assert isinstance(problem.path, str) and problem.path.strip(), problem
            assert problem.message.strip(), problem
        return None, problems
    assert problems == []
    starts = vehicle_problems(mission)  # what `validate` and `run` check before anything starts
    for cannot in starts:
        assert isinstance(cannot, ConfigError)
        sections = ("vehicles[", "leader_trajectory", "channel", "timing", "environment")
        assert cannot.field.startswith(sections), cannot
    return mission, starts


def _written(path: tuple[Any, ...], raw: dict[str, Any]) -> str:
    """A raw-data path as the loader writes field paths: vehicles by id, other list items by index."""
    out = str(path[0])
    node: Any = raw.get(path[0])
    for key in path[1:]:
        if isinstance(key, int):
            item = node[key] if isinstance(node, list) and key < len(node) else None
            vid = item.get("id") if out == "vehicles" and isinstance(item, dict) else None
            out += f"[{vid}]" if isinstance(vid, str) else f"[{key}]"
            node = item
        else:
            out += f".{key}"
            node = node.get(key) if isinstance(node, dict) else None
    return out


@FUZZ
@given(st.data())
def test_a_mutated_shipped_mission_loads_or_names_a_field(data: st.DataObject) -> None:
    name = data.draw(st.sampled_from(sorted(RAW)), label="mission")
    path = data.draw(st.sampled_from(PATHS[name]), label="path")
    how = data.draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown", "wrap_list",
                                     "wrap_map"]), label="how")
    value = data.draw(values, label="value") if how in ("replace", "unknown") else None
    raw = copy.deepcopy(RAW[name])
    where = _written(path, raw)  # before the mutation: a vehicle's path names the id it had
    _mutate(raw, path, how, value)
    mission, problems = _assert_edge(raw)
    if mission is None:
        # One of the problems is about the mutated field's section: its top-level key, or a field
        # that a check across sections compares it with (a vehicle id with the inflection points', the
        # duration with the inflection points' times).
        related = {where.split(".")[0].split("[")[0], "vehicles"} | (
            {"inflection_points", "channel"} if where.startswith(("vehicles", "timing")) else set())
        tops = {p.path.split(".")[0].split("[")[0] for p in problems}
        assert tops & related, (where, problems)


override_keys = st.sampled_from([
    "vehicles", "channel", "timing", "loss", "p", "tdma", "slot_s", "cycle_s", "order", "f1", "leader", "0",
    "3", "99", "-1", "*", "role=follower", "role=leader", "id=f1", "id=nobody", "formation", "l_d", "alpha_d",
    "initial", "x", "inflection_points", "at", "t", "spacing", "propagation", "noise", "model", "preset",
    "name", "seed", "leader_trajectory", "speed", "segments", "environment", "current", "kind", "estimator",
    "navigation", "controller", "horizon_s", "duration_s", "control_dt_s", " ", "", "[0]", "vehicles[f1]"])
override_values = st.one_of(
    st.sampled_from(["1", "-1", "0", ".nan", ".inf", "1e999", "1e-3", "[]", "{}", "[1, 2]", "{a: 1}", "null",
                     "true", "''", "'", "[", "{", "x: y: z", "*a", "&a 1", "!!python/object:os.system", "- a",
                     "a=b", "pi/2", "90deg", "fsk_600", "bernoulli", "{model: bernoulli, p: 0.1}", "", " ",
                     "=", "é", "[" * 2000, "[" * 30 + "]" * 30, "1" * 400]),
    st.text(max_size=10))


@FUZZ
@given(st.lists(override_keys, min_size=1, max_size=5), st.sampled_from(["=", "=", "=", "==", "", " = "]),
       override_values, st.sampled_from(sorted(RAW)))
def test_any_set_override_loads_or_names_a_field(keys: list[str], sep: str, value: str, name: str) -> None:
    text = ".".join(keys) + sep + value
    mission, problems = _assert_edge(copy.deepcopy(RAW[name]), [text])
    assert mission is not None or problems


@FUZZ
@given(st.sampled_from(sorted(RAW)), st.data())
def test_mangled_mission_text_loads_or_names_a_field(name: str, data: st.DataObject) -> None:
    text = (ROOT / name).read_text()
    for _ in range(data.draw(st.integers(1, 3), label="edits")):
        at = data.draw(st.integers(0, len(text)), label="at")
        cut = data.draw(st.integers(0, 8), label="cut")
        insert = data.draw(st.sampled_from(["", ":", "- ", "[", "]", "{", "}", "&a ", "*a", "\n", "  ", "\t",
                                            "'", '"', "#", "!!", "<<: ", "? ", ".nan", "1e400", "\x00"])
                           | st.text(max_size=4), label="insert")
        text = text[:at] + insert + text[at + cut:]
    try:
        raw = load_mission_data(text, name)
    except ConfigError as exc:
        assert exc.source == name and exc.field and exc.detail
        return
    _assert_edge(raw)


# The defects the properties found, each as the case that showed it.

def _raw(name: str) -> dict[str, Any]:
    return copy.deepcopy(RAW[name])


def _refused(name: str, overrides: list[str], field: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        mission_from_data(_raw(name), overrides)
    assert info.value.field == field


def test_a_deeply_nested_set_value_is_refused_not_a_recursion_error() -> None:
    _refused("mission/formation_change.yaml", ["vehicles.f1.initial.x=" + "[" * 2000],
             "--set vehicles.f1.initial.x", "nested too deeply")


@pytest.mark.parametrize(("duration", "message"), [
    ("1e308", "at most 4294967.295 s"),  # was OverflowError (duration / control_dt_s is inf)
    ("5000000", "at most 4294967.295 s"),  # frames' 32-bit ms time: failed after 49.7 days of a run
    ("1e-300", "at least one control step"),  # was a run of no step, "no truth recorded", exit 0
    ("0.05", "at least one control step"),
])
def test_a_duration_outside_what_a_run_can_fly_is_refused(duration: str, message: str) -> None:
    _refused("mission/paper/straight_1m.yaml", [f"timing.duration_s={duration}"], "timing.duration_s",
             message)


def test_an_infinite_shape_spacing_is_refused_at_load() -> None:
    # Was accepted, and the run failed when the inflection point fired, naming only `spacing`.
    _refused("mission/formation_change.yaml", ["inflection_points.0.spacing=.inf"],
             "inflection_points[0].spacing", "finite")


def test_a_horizon_shorter_than_the_control_period_names_the_vehicle_s_field() -> None:
    # Was `horizon: must be at least ...` from the controller, naming neither vehicle nor field.
    _refused("mission/formation_change.yaml", ["vehicles.f1.controller.horizon_s=0.01"],
             "vehicles[f1].controller.horizon_s", "at least the control period timing.control_dt_s = 0.1 s")


@pytest.mark.parametrize("name", ["process_noise", "measurement_noise", "range_noise"])
def test_an_estimator_noise_too_large_to_square_is_refused(name: str) -> None:
    # Was OverflowError in the Kalman filter when a vehicle started (measurement_noise**2).
    _refused("mission/formation_change.yaml",
             ["vehicles.f1.estimator.kind=kalman", f"vehicles.f1.estimator.{name}=1e308"],
             f"vehicles[f1].estimator.{name}", "at most 1e\\+06")


@pytest.mark.parametrize(("mission", "overrides", "field"), [
    # ZeroDivisionError (a piece of 1e-302 s) and OverflowError (1e306 s) in the quintic's solve
    ("mission/paper/blended.yaml", ["leader_trajectory.speed=1e308"], "leader_trajectory.segments"),
    ("mission/paper/blended.yaml", ["leader_trajectory.speed=1e-300"], "leader_trajectory.segments"),
    ("mission/formation_change.yaml", ["leader_trajectory.speed=1e308"], "leader_trajectory.speed"),
    ("mission/formation_change.yaml", ["leader_trajectory.speed=1e-300"], "leader_trajectory.speed"),
    # numpy's LinAlgError: times 1e30 s apart from the next
    ("mission/paper/curve_yaw_error.yaml", ["leader_trajectory.points.0.t=-1e30"],
     "leader_trajectory.points"),
    # were named leader_trajectory.times[1], .positions[1], .x and .y: no such fields
    ("mission/formation_change.yaml", ["leader_trajectory.speed=5e-324"], "leader_trajectory.speed"),
    ("mission/formation_change.yaml", ["leader_trajectory.start=[1e308, 0]"], "leader_trajectory.start"),
    ("mission/formation_change.yaml", ["leader_trajectory.start=[.inf, 0]"], "leader_trajectory.start[0]"),
    ("mission/formation_change.yaml", ["leader_trajectory.start=[0, .nan]"], "leader_trajectory.start[1]"),
])
def test_a_leader_trajectory_floating_point_cannot_hold_names_its_field(mission: str, overrides: list[str],
                                                                        field: str) -> None:
    loaded = mission_from_data(_raw(mission), overrides)
    with pytest.raises(ConfigError) as info:
        make_trajectory(loaded.leader_trajectory)
    assert info.value.field == field
    assert [p.field for p in vehicle_problems(loaded) if p.field.startswith("leader_trajectory")] == [field]


def test_the_cli_refuses_a_found_case_in_one_line_before_writing_anything(tmp_path: Path) -> None:
    mission = str(ROOT / "mission" / "formation_change.yaml")
    for verb, extra in (("validate", []), ("run", ["--out", str(tmp_path / "run"), "--transport", "inproc"])):
        res = subprocess.run([sys.executable, "-m", "auvform.cli", verb, mission, *extra,
                              "--set", "inflection_points.0.spacing=.inf"],
                             capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert res.returncode == 2, res.stderr
        assert res.stderr.splitlines() == [f"auvsim {verb}: error: {mission}: inflection_points[0].spacing: "
                                           "must be a finite number (got inf)"]
    assert not (tmp_path / "run").exists()


def test_the_properties_start_from_missions_that_load() -> None:
    for name, raw in RAW.items():
        mission, starts = _assert_edge(copy.deepcopy(raw))
        assert mission is not None and starts == [], name
        assert math.isfinite(mission.timing.duration_s)
