"""Load a mission YAML into typed objects: parse, apply `--set` overrides, build, cross-check.

Building goes on past a bad field: every problem is collected as a `Problem` with its field path
(e.g. `vehicles[f1].formation.l_d`) and the offending value, so that `validate` can list them all
(checks made across the fields of one schema object, in its `__post_init__`, stop at that object's
first). `load_mission` raises a ConfigError that names the file and the first problem.

The mission's sections are built from the annotations of `auvform.config.schema.Mission`: a new
section there needs no code here, unless it needs something a type annotation cannot say (as the
channel's presets do, see `_channel`).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import re
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from auvform.comms.params import ChannelParams, TdmaParams, preset
from auvform.config import schema
from auvform.errors import ConfigError
from auvform.ros.install import require_rclpy
from auvform.validation import YamlTooLarge, safe_yaml, shown
from auvform.vehicle.model_spec import ModelMapping, Ros2Model


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a mission: the field path and what is wrong with it."""

    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}"


class _Invalid(Exception):
    """Building a value failed; its problems are already in the collector."""


class _Problems:
    """The problems found so far while building one mission."""

    def __init__(self) -> None:
        self.found: list[Problem] = []

    def add(self, path: str, message: str) -> None:
        self.found.append(Problem(path, message))

    def collect(self, build: typing.Callable[[], Any]) -> tuple[bool, Any]:
        """Run `build`; (True, value), or (False, None) with its problem recorded."""
        try:
            return True, build()
        except ConfigError as exc:
            self.add(exc.field, exc.detail)
        except _Invalid:
            pass
        return False, None

# Fields whose values are angles (radians, or strings like "pi/2" or "90deg").
_ANGLE_FIELDS = {"psi", "alpha_d", "heading", "angle", "heading_bias_sigma", "heading_noise",
                 "direction", "phase", "axis"}  # the last three: environment.current
_ANGLE_RE = re.compile(
    r"^\s*(?P<sign>[-+])?\s*(?:(?P<num>\d+(?:\.\d*)?)\s*\*?\s*)?pi\s*(?:/\s*(?P<den>\d+(?:\.\d*)?))?\s*$"
)


def parse_angle(value: Any, path: str) -> float:
    """A finite angle in radians from a number, "pi/2"-style text or "90deg".

    A bare number beyond one turn (2 pi) is refused: it is degrees written without their unit far
    more often than a multi-turn angle in radians (`alpha_d: 90` would fly at 5156.62 degrees);
    "3*pi" or "540deg" say a larger angle plainly."""
    angle = _angle(value, path)
    if not math.isfinite(angle):
        raise ConfigError(path, f"expected a finite angle, got {shown(value)}")
    return angle


def _angle(value: Any, path: str) -> float:
    if isinstance(value, bool):
        raise ConfigError(path, f"expected an angle, got {shown(value)}")
    if isinstance(value, int | float):
        return _radians(float(value), value, path)
    if isinstance(value, str):
        text = value.strip()
        if text.endswith("deg"):
            try:
                return math.radians(float(text[:-3]))
            except ValueError:
                pass
        m = _ANGLE_RE.match(text)
        if m:
            num = float(m["num"]) if m["num"] else 1.0
            den = float(m["den"]) if m["den"] else 1.0
            sign = -1.0 if m["sign"] == "-" else 1.0
            if den != 0.0:
                return sign * num * math.pi / den
        try:
            number = float(text)
        except ValueError:
            pass
        else:
            return _radians(number, text, path)
    raise ConfigError(path, f"expected an angle (radians, 'pi/2' or '90deg'), got {shown(value)}")


def _radians(number: float, written: Any, path: str) -> float:
    if math.isfinite(number) and abs(number) > 2.0 * math.pi:
        raise ConfigError(path, f"{written} without a unit is radians, more than a full turn (2 pi): "
                          f"for degrees write {written}deg")
    return number


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _build(tp: Any, raw: Any, path: str, field_name: str, problems: _Problems) -> Any:
    """Build a value of type `tp` from YAML data, with errors naming `path`.

    The problems inside containers and schema objects are recorded in `problems` (and _Invalid
    raised once the value is known to be bad); a problem of the value itself is raised as a
    ConfigError.
    """
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if raw is None and type(None) in args:
            return None
        non_none = [a for a in args if a is not type(None)]
        # A mapping builds the union's dataclass member (`model: Remus100` or `model: {fmu: ...}`):
        # of several, the first that has a field of every key given (`model: {ros2: ...}`).
        mapped = [a for a in non_none if dataclasses.is_dataclass(a)]
        if isinstance(raw, Mapping) and mapped:
            fitting = [a for a in mapped if {str(k) for k in raw} <= {f.name for f in dataclasses.fields(a)}]
            return _build((fitting or mapped)[0], raw, path, field_name, problems)
        return _build(non_none[0], raw, path, field_name, problems)
    if origin is typing.Literal:
        if raw not in args:
            raise ConfigError(path, f"must be one of {', '.join(map(str, args))} (got {shown(raw)})")
        return raw
    if dataclasses.is_dataclass(tp):
        return _build_dataclass(tp, raw, path, problems)
    if origin is tuple:
        if not isinstance(raw, list | tuple):
            raise ConfigError(path, f"expected a list, got {shown(raw)}")
        if len(args) == 2 and args[1] is Ellipsis:
            item_types = [args[0]] * len(raw)
        elif len(raw) != len(args):
            raise ConfigError(path, f"expected {len(args)} values, got {len(raw)}")
        else:
            item_types = list(args)
        return _all_or_invalid(problems, [
            functools.partial(_build, a, item, f"{path}[{i}]", field_name, problems)
            for i, (a, item) in enumerate(zip(item_types, raw, strict=True))], tuple)
    if origin is dict:
        if not isinstance(raw, Mapping):
            raise ConfigError(path, f"expected a mapping, got {shown(raw)}")
        keys = [str(k) for k in raw]
        values = _all_or_invalid(problems, [
            functools.partial(_build, args[1], v, f"{path}.{k}", field_name, problems)
            for k, v in raw.items()], list)
        return dict(zip(keys, values, strict=True))
    if tp is float:
        if field_name in _ANGLE_FIELDS:
            return parse_angle(raw, path)
        if isinstance(raw, str) and _EXPONENT_FLOAT.fullmatch(raw):
            value = float(raw)
            if not math.isfinite(value):
                raise ConfigError(path, f"must be a finite number (got {shown(raw)})")
            return value
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise ConfigError(path, f"expected a number, got {shown(raw)}")
        return float(raw)
    if tp is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ConfigError(path, f"expected an integer, got {shown(raw)}")
        return raw
    if tp is str:
        if not isinstance(raw, str):
            raise ConfigError(path, f"expected a string, got {shown(raw)}")
        return raw
    if tp is bool:
        if not isinstance(raw, bool):
            raise ConfigError(path, f"expected true or false, got {shown(raw)}")
        return raw
    raise TypeError(f"unsupported schema type {_type_name(tp)} at {path}")


# A number with an exponent and no dot (1e-3, 4E0): YAML 1.2 reads it as a float, PyYAML (YAML 1.1) as
# a string, which a number field would otherwise refuse with a baffling "expected a number, got '1e-3'".
_EXPONENT_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)[eE][-+]?[0-9]+")


def _all_or_invalid(problems: _Problems, builds: list[typing.Callable[[], Any]], container: Any) -> Any:
    """Every build's value in `container`, or _Invalid after recording every failing build's problems."""
    results = [problems.collect(build) for build in builds]
    if not all(ok for ok, _ in results):
        raise _Invalid
    return container(value for _, value in results)


# Keys that the loader turns into fields before building (see `_channel`): valid where they are
# accepted, so an unknown key's message lists them with the fields.
_DERIVED_KEYS: dict[type, tuple[str, ...]] = {ChannelParams: ("preset",), TdmaParams: ("cycle_s",)}


def _build_dataclass(cls: Any, raw: Any, path: str, problems: _Problems) -> Any:
    if not isinstance(raw, Mapping):
        raise ConfigError(path or cls.__name__, f"expected a mapping, got {shown(raw)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    valid = ", ".join([*fields, *_DERIVED_KEYS.get(cls, ())])
    ok = True
    for name in sorted(set(raw) - set(fields), key=str):
        problems.add(f"{path}.{name}" if path else str(name), f"unknown field (valid: {valid})")
        ok = False
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        sub = f"{path}.{name}" if path else name
        if name in raw:
            built, value = problems.collect(
                functools.partial(_build, hints[name], raw[name], sub, name, problems))
            ok = ok and built
            kwargs[name] = value
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            problems.add(sub, "is required")
            ok = False
    if not ok:
        raise _Invalid
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        sub = f"{path}.{exc.field}" if path else exc.field
        raise ConfigError(sub, exc.detail) from None


def _vehicle_path(raw_vehicles: Any, index: int) -> str:
    try:
        return f"vehicles[{raw_vehicles[index]['id']}]"
    except (KeyError, TypeError, IndexError):
        return f"vehicles[{index}]"


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, Mapping) and isinstance(out.get(k), dict) else v
    return out


def _channel(raw: Any, n_vehicles: int, problems: _Problems) -> ChannelParams:
    if raw is None:
        return ChannelParams.perfect()
    where = "channel.preset"
    if isinstance(raw, str):
        raw, where = {"preset": raw}, "channel"
    if not isinstance(raw, Mapping):
        raise ConfigError("channel", f"expected a mapping or a preset name, got {shown(raw)}")
    raw = dict(raw)
    name = raw.pop("preset", None)
    if name is not None:
        if not isinstance(name, str):
            raise ConfigError(where, f"expected a preset name, got {shown(name)}")
        try:
            base = preset(name)
        except ConfigError as exc:
            raise ConfigError(where, exc.detail) from None
        as_dict = dataclasses.asdict(base)
        if as_dict.get("tdma") is not None and isinstance(raw.get("tdma"), Mapping):
            raw["tdma"] = _deep_merge(as_dict["tdma"], raw["tdma"])
        raw = _deep_merge({k: v for k, v in as_dict.items()}, raw)
    tdma = raw.get("tdma")
    if isinstance(tdma, Mapping) and "cycle_s" in tdma:
        # A TDMA cycle may be given instead of a slot length: the cycle is shared by every sender.
        tdma = dict(tdma)
        cycle = tdma.pop("cycle_s")
        if isinstance(cycle, str) and _EXPONENT_FLOAT.fullmatch(cycle):
            cycle = float(cycle)
        if isinstance(cycle, bool) or not isinstance(cycle, int | float) or not cycle > 0:
            raise ConfigError("channel.tdma.cycle_s", f"must be a positive number (got {shown(cycle)})")
        senders = len(tdma["order"]) if isinstance(tdma.get("order"), list) else n_vehicles
        tdma["slot_s"] = float(cycle) / max(senders, 1)
        raw["tdma"] = tdma
    return _build_dataclass(ChannelParams, raw, "channel", problems)


def channel_from_data(raw: Any, overrides: Iterable[str] = (), n_vehicles: int = 0) -> ChannelParams:
    """A validated channel from a mission's `channel:` value (a preset name or a mapping) and
    `channel.`-prefixed overrides (e.g. `channel.propagation.noise.shipping=1`), without a mission.
    Raises ConfigError with the first problem found."""
    unknown = [o for o in overrides if not o.strip().startswith("channel.")]
    if unknown:
        raise ConfigError("--set", "only channel.* fields apply to a channel alone "
                          f"(got {shown(unknown[0])})")
    data = apply_overrides({"channel": raw}, overrides)
    problems = _Problems()
    ok, channel = problems.collect(lambda: _channel(data["channel"], n_vehicles, problems))
    if problems.found or not ok:
        first = problems.found[0] if problems.found else Problem("channel", "invalid")
        raise ConfigError(first.path, first.message)
    return channel


def _build_mission(raw: Mapping[str, Any], problems: _Problems) -> schema.Mission | None:
    """The mission, or None with every problem found in `problems`."""
    raw = dict(raw)
    vehicles_raw = raw.get("vehicles")
    n_vehicles = len(vehicles_raw) if isinstance(vehicles_raw, list) else 0
    if isinstance(vehicles_raw, list) and vehicles_raw:
        # A mission-level fact, checked first: a vehicle turned follower by mistake also lacks a
        # leader and a formation, and those problems would hide why.
        leaders = [str(v.get("id")) for v in vehicles_raw
                   if isinstance(v, Mapping) and v.get("role") == "leader"]
        if len(leaders) != 1:
            problems.add("vehicles", f"exactly one vehicle must have role leader (got {leaders or 'none'})")
    ok_channel, channel = problems.collect(lambda: _channel(raw.pop("channel", None), n_vehicles, problems))
    vehicles = []
    if not isinstance(vehicles_raw, list) or not vehicles_raw:
        problems.add("vehicles", "a mission needs a non-empty list of vehicles")
    else:
        for i, v in enumerate(vehicles_raw):
            path = _vehicle_path(vehicles_raw, i)
            vehicles.append(problems.collect(functools.partial(_build, schema.VehicleSpec, v, path, "",
                                                               problems)))
    # The vehicles are built above, with id-based paths.
    ok_mission, mission = problems.collect(
        lambda: _build_dataclass(schema.Mission, {**raw, "vehicles": []}, "", problems))
    if not (ok_channel and ok_mission and vehicles and all(ok for ok, _ in vehicles)):
        return None
    mission = dataclasses.replace(mission, vehicles=tuple(v for _, v in vehicles), channel=channel)
    _cross_check(mission, problems)
    return None if problems.found else mission


def _cross_check(m: schema.Mission, problems: _Problems) -> None:
    before = len(problems.found)
    for check in (_check_vehicles, _check_inflection_points, _check_channel_and_timing):
        check(m, problems)
    if len(problems.found) > before:
        return
    leader_of = {v.id: v.leader for v in m.followers}
    if not _check_no_cycles(leader_of, "vehicles", problems):
        return
    for v in m.followers:  # a follower whose leader is lost follows its fallback leader
        if v.fallback_leader is not None:
            _check_no_cycles({**leader_of, v.id: v.fallback_leader}, f"vehicles[{v.id}].fallback_leader",
                             problems)
    _check_no_cycles_over_time(m, leader_of, problems)


def _check_no_cycles_over_time(m: schema.Mission, leader_of: dict[str, str | None],
                               problems: _Problems) -> None:
    """The leader chains as the inflection points change them (cumulatively, as the mission plan
    applies them): in the order their times fire, place triggers where they are listed."""
    points = list(enumerate(m.inflection_points))
    if all(ip.at.t is not None for _, ip in points):
        points.sort(key=lambda item: (item[1].at.t, item[0]))
    leader_of = dict(leader_of)
    fleet_leader = next((v.id for v in m.vehicles if v.role == "leader"), None)
    for i, ip in points:
        if ip.shape is not None:  # every follower back behind the fleet's leader
            leader_of = dict.fromkeys(leader_of, fleet_leader)
        leader_of.update(ip.leaders)
        if ip.leaders and not _check_no_cycles(leader_of, f"inflection_points[{i}].leaders", problems):
            return


def _check_vehicles(m: schema.Mission, problems: _Problems) -> None:
    ids = m.ids
    seen: set[str] = set()
    for v in m.vehicles:
        if v.id in seen:
            problems.add(f"vehicles[{v.id}].id", f"duplicate vehicle id {v.id!r}")
        seen.add(v.id)
    if len(ids) > 255:
        problems.add("vehicles", f"at most 255 vehicles fit the modem address space (got {len(ids)})")
    for v in m.vehicles:
        for name in ("leader", "fallback_leader"):
            target = getattr(v, name)
            if target is not None and target not in ids:
                problems.add(f"vehicles[{v.id}].{name}", f"no vehicle {target!r} (have {', '.join(ids)})")
            if target == v.id:
                problems.add(f"vehicles[{v.id}].{name}", "a vehicle cannot follow itself")


def _check_inflection_points(m: schema.Mission, problems: _Problems) -> None:
    ids = m.ids
    follower_ids = {v.id for v in m.followers}
    for i, ip in enumerate(m.inflection_points):
        where = f"inflection_points[{i}]"
        for fid in (*ip.formations, *ip.leaders):
            if fid not in follower_ids:
                problems.add(where, f"{fid!r} is not a follower (followers: {', '.join(follower_ids)})")
        for fid, lid in ip.leaders.items():
            if lid not in ids or lid == fid:
                problems.add(f"{where}.leaders.{fid}", f"invalid leader {lid!r}")
        if ip.at.t is not None and ip.at.t > m.timing.duration_s:
            problems.add(f"{where}.at.t", f"{ip.at.t} s is after the end of the mission "
                         f"({m.timing.duration_s} s)")


def _check_channel_and_timing(m: schema.Mission, problems: _Problems) -> None:
    ids = m.ids
    if m.channel.tdma is not None and m.channel.tdma.order is not None:
        for vid in m.channel.tdma.order:
            if vid not in ids:
                problems.add("channel.tdma.order", f"no vehicle {vid!r} (have {', '.join(ids)})")
    _check_navigation(m, problems)
    for v in m.followers:
        if v.controller.kind == "lalpha" and v.controller.horizon_s < m.timing.control_dt_s:
            problems.add(f"vehicles[{v.id}].controller.horizon_s", "must be at least the control period "
                         f"timing.control_dt_s = {m.timing.control_dt_s} s (got {v.controller.horizon_s})")
    ticks = m.timing.duration_s / m.timing.control_dt_s
    if abs(ticks - round(ticks)) > 1e-6:
        problems.add("timing.duration_s", "must be a whole number of control steps "
                     f"({m.timing.duration_s} / {m.timing.control_dt_s})")


def _check_navigation(m: schema.Mission, problems: _Problems) -> None:
    for v in m.vehicles:
        if v.estimator.fuse_range and m.channel.sound_speed is None:
            problems.add(f"vehicles[{v.id}].estimator.fuse_range",
                         "needs a channel with a sound speed (ranges are travel times)")
        if v.estimator.fuse_range and v.controller.kind == "ros2":
            problems.add(f"vehicles[{v.id}].estimator.fuse_range",
                         "not with controller kind ros2 (its node estimates the leader, not our estimator)")
        usbl = v.navigation.fixes.usbl
        if usbl is None or usbl.from_station:
            continue
        where = f"vehicles[{v.id}].navigation.fixes.usbl.source"
        if usbl.source not in m.ids:
            problems.add(where, f"no vehicle {usbl.source!r} (have {', '.join(m.ids)}, or 'station')")
        elif usbl.source == v.id:
            problems.add(where, "a vehicle cannot fix its own position")


def _check_no_cycles(leader_of: Mapping[str, str | None], where: str, problems: _Problems) -> bool:
    """False, with the problem added, if following the leaders from some vehicle comes back to it."""
    for start in leader_of:
        seen = [start]
        cur = leader_of.get(start)
        while cur is not None and cur in leader_of:
            if cur in seen:
                problems.add(where, f"leader chain has a cycle: {' -> '.join([*seen, cur])}")
                return False
            seen.append(cur)
            cur = leader_of.get(cur)
    return True


# A path part that selects list items by a field's value (`role=follower`); never the first part,
# so that `name=a.b=c` sets `name`.
_SELECTOR = re.compile(r"(?P<field>[A-Za-z_]\w*)=(?P<value>[\w-]+)\.(?=.*=)")
Part = str | tuple[str, str]


def path_text(parts: list[Part]) -> str:
    """Override path parts as the user writes them (`vehicles.role=follower.estimator`)."""
    return ".".join(p if isinstance(p, str) else f"{p[0]}={p[1]}" for p in parts)


def split_override(text: str, flag: str = "--set") -> tuple[list[Part], str]:
    """`PATH=VALUE` as path parts (keys, and (field, value) selectors such as `role=follower`) and
    the value's text: the `=` that ends the path is the first one not inside a selector."""
    parts: list[Part] = []
    pos = 0
    while True:
        dot, eq = text.find(".", pos), text.find("=", pos)
        if eq < 0:
            raise ConfigError(flag, f"expected PATH=VALUE, got {shown(text)}")
        if 0 <= dot < eq:
            parts.append(text[pos:dot].strip())
            pos = dot + 1
            continue
        selector = _SELECTOR.match(text, pos) if parts else None
        if selector:
            parts.append((selector["field"], selector["value"]))
            pos = selector.end()
            continue
        parts.append(text[pos:eq].strip())
        if parts == [""]:
            raise ConfigError(flag, f"empty path in {shown(text)}")
        if "" in parts:
            raise ConfigError(flag, f"empty part in the path of {shown(text)} (two dots, or one at an end)")
        return parts, text[eq + 1:]


def _parse_override(text: str) -> tuple[list[Part], Any]:
    """`PATH=VALUE` as path parts and the value as YAML reads it."""
    parts, value = split_override(text)
    try:
        parsed = safe_yaml(value) if value.strip() else ""
    except YamlTooLarge as exc:
        raise ConfigError(f"--set {path_text(parts)}", str(exc.problem)) from None
    except yaml.YAMLError:
        parsed = value
    except RecursionError:  # PyYAML's parser recurses once per level of nesting
        raise ConfigError(f"--set {path_text(parts)}", "the value is nested too deeply") from None
    return parts, parsed


def apply_overrides(raw: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply `path=value` overrides to raw mission data (a copy is returned).

    Path parts are mapping keys; list items are selected by index, by id (for lists of mappings
    with an `id`: `vehicles.f1.formation.l_d=3`), by a field's value (`vehicles.role=follower.
    estimator.kind=hold`: every follower) or all at once with `*` (`vehicles.*.navigation.kind=
    dead_reckoning`: every vehicle, the leader too). `*` over the vehicles may not set a field that
    only one role uses (schema.ROLE_FIELDS): that is an error that names the vehicle and the role
    selector. Intermediate mappings are created as needed.
    """
    out = copy.deepcopy(raw)
    for text in overrides:
        parts, value = _parse_override(text)
        _set_path(out, parts, value, parts)
    return out


def _set_path(node: Any, parts: list[Part], value: Any, full: list[Part]) -> None:
    key, rest = parts[0], parts[1:]
    where = path_text(full[: len(full) - len(rest)])
    if isinstance(node, list):
        if key == "*":
            targets = list(range(len(node)))
            if full[0] == "vehicles" and len(full) - len(rest) == 2 and rest:
                _check_roles(node, rest, full)
        elif isinstance(key, tuple):
            targets = [i for i, item in enumerate(node) if isinstance(item, Mapping)
                       and str(item.get(key[0])) == key[1]]
            if not targets:
                raise ConfigError(f"--set {where}", f"no list item with {key[0]} {key[1]}")
        else:
            targets = [_list_index(node, key, where)]
        for idx in targets:
            if rest:
                _set_path(node[idx], rest, value, full)
            else:
                node[idx] = copy.deepcopy(value)
        return
    if isinstance(key, tuple):
        raise ConfigError(f"--set {where}", f"{key[0]}={key[1]} selects items of a list, and this is not one")
    if not isinstance(node, dict):
        raise ConfigError(f"--set {where}", f"cannot descend into {shown(node)}")
    if not rest:
        node[key] = copy.deepcopy(value)  # `*` sets it in several places: each gets its own copy
        return
    if key == "channel" and isinstance(node.get(key), str):
        node[key] = {"preset": node[key]}
    if not isinstance(node.get(key), dict | list):
        node[key] = {}
    _set_path(node[key], rest, value, full)


def _check_roles(vehicles: list[Any], rest: list[Part], full: list[Part]) -> None:
    """`vehicles.*.FIELD` with a field that only one role uses: an error naming a vehicle of the
    other role and the selector that reaches the right ones."""
    role = schema.ROLE_FIELDS.get(rest[0]) if isinstance(rest[0], str) else None
    if role is None:
        return
    for i, item in enumerate(vehicles):
        other = item.get("role") if isinstance(item, Mapping) else None
        if other is not None and other != role:
            article = "the" if other == "leader" else "a"
            raise ConfigError(f"--set {path_text(full)}",
                              f"{_vehicle_path(vehicles, i)} is {article} {other}, which has no {rest[0]}: "
                              f"select the {role}{'s' if role == 'follower' else ''} with "
                              f"vehicles.role={role}.{path_text(rest)}")


def _list_index(items: list[Any], key: str, where: str) -> int:
    if key.isdigit() and int(key) < len(items):
        return int(key)
    for i, item in enumerate(items):
        if isinstance(item, Mapping) and item.get("id") == key:
            return i
    raise ConfigError(f"--set {where}", f"no list item with index or id {shown(key)}")


def read_mission_text(path: Path | str, what: str = "mission") -> str:
    """The text of a mission file (or of another YAML file of `what` kind); ConfigError naming the
    file if it cannot be read or is not UTF-8."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError("(file)", f"cannot read {what} file: {exc.strerror}", source=str(path)) from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError("(file)", f"not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}): "
                          f"a {what} file is YAML text", source=str(path)) from None


def parse_yaml(text: str, source: str) -> Any:
    """YAML text as raw data, bounded (`safe_yaml`); ConfigError naming the line of a YAML error."""
    try:
        return safe_yaml(text)
    except YamlTooLarge as exc:
        mark = exc.problem_mark  # always set by safe_yaml; PyYAML's types allow None
        raise ConfigError(f"line {mark.line + 1}" if mark else "YAML", str(exc.problem),
                          source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark else "YAML"
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ConfigError(where, f"not valid YAML: {problem}", source=source) from None
    except RecursionError:
        raise ConfigError("YAML", "not valid YAML: nested too deeply", source=source) from None


def load_mission_data(text: str, source: str = "<mission>") -> dict[str, Any]:
    """Parse mission YAML text into raw data (ConfigError on a YAML error)."""
    raw = parse_yaml(text, source)
    if not isinstance(raw, dict):
        raise ConfigError("(top level)", "a mission file must be a mapping", source=source)
    if "sweeps" in raw and "vehicles" not in raw:
        raise ConfigError("(file)", f"this is a study file: use `auvsim study {source}`", source=source)
    return raw


def mission_problems(raw: Mapping[str, Any], overrides: Iterable[str] = (),
                     seed: int | None = None) -> tuple[schema.Mission | None, list[Problem]]:
    """Build a Mission from raw data plus overrides: (the mission, []) or (None, every problem found)."""
    try:
        data = apply_overrides(dict(raw), overrides)
    except ConfigError as exc:
        return None, [Problem(exc.field, exc.detail)]
    if seed is not None:
        data["seed"] = seed
    problems = _Problems()
    mission = _build_mission(data, problems)
    return mission, problems.found


def _first(problems: list[Problem], source: str) -> ConfigError:
    more = len(problems) - 1
    also = f" (and {more} more problem(s): auvsim validate lists them)" if more else ""
    return ConfigError(problems[0].path, problems[0].message + also, source=source)


def mission_from_data(raw: Mapping[str, Any], overrides: Iterable[str] = (), seed: int | None = None,
                      source: str = "<mission>") -> schema.Mission:
    """Build a validated Mission from raw data plus overrides (and a seed that overrides the file's);
    ConfigError naming the first problem."""
    mission, problems = mission_problems(raw, overrides, seed)
    if mission is None:
        raise _first(problems, source)
    return mission


def load_mission_text(text: str, base_dir: Path, overrides: Iterable[str] = (), seed: int | None = None, *,
                      source: str) -> schema.Mission:
    """Parse, override and validate mission text that is not a file of its own (the mission recorded
    in a run's log); FMU paths are relative to `base_dir`, and a ConfigError names `source`."""
    mission = mission_from_data(load_mission_data(text, source), overrides, seed, source=source)
    try:
        return _check_vehicle_models(mission, base_dir / "mission.yaml")
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.detail, source=source) from None


def load_mission(path: Path | str, overrides: Iterable[str] = (), seed: int | None = None) -> schema.Mission:
    """Read, override and validate a mission file (ConfigError naming the file and its first problem)."""
    path = Path(path)
    mission = mission_from_data(load_mission_data(read_mission_text(path), str(path)), overrides, seed,
                                source=str(path))
    return _check_environment(_check_vehicle_models(mission, path), path)


def validate(path: Path | str, overrides: Iterable[str] = ()) -> list[Problem]:
    """Every problem of a mission file (with the overrides applied), each with its field path; none
    for a valid mission. A file that cannot be read, or is not YAML, is one problem."""
    path = Path(path)
    try:
        raw = load_mission_data(read_mission_text(path), str(path))
    except ConfigError as exc:
        return [Problem(exc.field, exc.detail)]
    mission, problems = mission_problems(raw, overrides)
    if mission is None:
        return problems
    try:
        _check_environment(_check_vehicle_models(mission, path), path)
    except ConfigError as exc:
        return [Problem(exc.field, exc.detail)]
    return []


def _resolve_replays(mission: schema.Mission, path: Path) -> schema.Mission:
    """Replay logs, relative to the mission file, become absolute; each must exist."""
    vehicles = []
    for spec in mission.vehicles:
        if spec.replay is not None:
            log = Path(spec.replay.log)
            log = (log if log.is_absolute() else path.parent / log).resolve()
            if not log.exists():
                raise ConfigError(f"vehicles[{spec.id}].replay.log", f"no such log: {log}", source=str(path))
            spec = dataclasses.replace(spec, replay=dataclasses.replace(spec.replay, log=str(log)))
        vehicles.append(spec)
    return dataclasses.replace(mission, vehicles=tuple(vehicles))
def _check_environment(mission: schema.Mission, path: Path) -> schema.Mission:
    """The environment checked against the vehicles and its files (a gridded file's path, relative to
    the mission file, becomes absolute)."""
    from auvform.config.environment import resolve_environment

    try:
        return resolve_environment(mission, path.parent)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.detail, source=str(path)) from None


def _check_vehicle_models(mission: schema.Mission, path: Path) -> schema.Mission:
    """Check every vehicle's model mapping against its FMU (and that a ROS 2 vehicle has rclpy); FMU
    paths, relative to the mission file, become absolute (and so do replay logs)."""
    if any(v.replay is not None for v in mission.vehicles):
        mission = _resolve_replays(mission, path)
    for spec in mission.vehicles:
        if spec.role == "follower" and spec.controller.kind == "ros2":
            try:
                require_rclpy(f"vehicles[{spec.id}].controller.kind")
            except ConfigError as exc:
                raise ConfigError(exc.field, exc.detail, source=str(path)) from None
    if all(isinstance(v.model, str) for v in mission.vehicles):
        return mission
    from auvform.vehicle.mapping import fmu_file, resolve_model  # deferred: reads FMUs with fmpy

    vehicles = []
    for spec in mission.vehicles:
        if isinstance(spec.model, Ros2Model):
            try:
                require_rclpy(f"vehicles[{spec.id}].model.ros2")
            except ConfigError as exc:
                raise ConfigError(exc.field, exc.detail, source=str(path)) from None
        if isinstance(spec.model, ModelMapping):
            try:
                resolve_model(spec.model, path.parent, spec.parameters)
            except ConfigError as exc:
                raise ConfigError(f"vehicles[{spec.id}].{exc.field}", exc.detail, source=str(path)) from None
            if spec.model.fmu is not None:
                absolute = str(fmu_file(spec.model, path.parent).resolve())
                spec = dataclasses.replace(spec, model=dataclasses.replace(spec.model, fmu=absolute))
        vehicles.append(spec)
    return dataclasses.replace(mission, vehicles=tuple(vehicles))


def file_overrides(mission: schema.Mission) -> list[str]:
    """`--set` overrides naming each file a loaded mission refers to by the absolute path the loader
    made of it: a mapped vehicle's `model.fmu`, a replayed vehicle's `replay.log`, a gridded current's
    `environment.current.file`. With them, a copy of the mission text written elsewhere (a sweep run's
    folder) flies what the original file does."""
    out = []
    for v in mission.vehicles:
        if isinstance(v.model, ModelMapping) and v.model.fmu is not None:
            out.append(f"vehicles.{v.id}.model.fmu={v.model.fmu}")
        if v.replay is not None:
            out.append(f"vehicles.{v.id}.replay.log={v.replay.log}")
    current = mission.environment.current
    if current is not None and current.file is not None:
        out.append(f"environment.current.file={current.file}")
    return out


def resolved_config(mission: schema.Mission) -> dict[str, Any]:
    """The fully resolved mission (defaults filled in) as plain data, for logs and reruns."""
    data = dataclasses.asdict(mission)
    if data["channel"].get("propagation", 0) is None:
        del data["channel"]["propagation"]  # the statistical default: a run that does not use it logs no key
    if data["environment"]["current"] is None:
        del data["environment"]  # still water: likewise, no environment key
    return data


def spec_from_data(cls: Any, raw: Any, path: str) -> Any:
    """One schema object (e.g. a logged `leader_trajectory`) from plain data, validated like a mission's
    field at `path`; ConfigError naming the first problem."""
    problems = _Problems()
    ok, value = problems.collect(lambda: _build_dataclass(cls, raw, path, problems))
    if problems.found or not ok:
        first = problems.found[0] if problems.found else Problem(path, "invalid")
        raise ConfigError(first.path, first.message)
    return value
