"""Parameter grids of a sweep: axes, their levels, the Cartesian product and stable run ids.

An axis is a list of levels; a level is what one value of the axis does to the mission (a set of
`--set` overrides) and the coordinates it stands for in the results (one column each):

* `--grid channel.tdma.cycle_s=1,2,4` is a *path axis*: level "2" sets `channel.tdma.cycle_s=2` and
  has the coordinate `channel.tdma.cycle_s = 2`.
* a *labelled axis* (study files) names its levels and lets one level set several fields, e.g. the
  axis `method` with a level `desai` that sets both the estimator and the controller kind; its
  coordinate column is the axis name (the level label), plus any extra coordinates the level declares
  (e.g. `mean_loss: 0.1` for a Gilbert-Elliott level), so that figures can use them as numbers.

Pure code: no I/O, no mission loading.
"""

from __future__ import annotations

import hashlib
import itertools
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml

from auvform.config.loader import path_text, split_override
from auvform.errors import ConfigError
from auvform.validation import safe_yaml, shown

_UNSAFE = re.compile(r"[^A-Za-z0-9._+=,-]+")
MAX_RUN_ID = 150


def parse_value(text: str) -> Any:
    """A grid or override value as YAML reads it (2 -> int, 2.5 -> float, paper -> str)."""
    try:
        value = safe_yaml(text) if text.strip() else ""
    except yaml.YAMLError:
        return text
    return value


def format_value(value: Any) -> str:
    """A value as text for an override and a run id (floats without trailing zeros)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return format(value, ".12g")
    return str(value)


@dataclass(frozen=True)
class Level:
    """One value of an axis: its label, the overrides it applies and the coordinates it stands for."""

    label: str
    overrides: tuple[str, ...]
    coords: tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Axis:
    """A sweep dimension: a name (a mission path for path axes), a display label and its levels."""

    name: str
    levels: tuple[Level, ...]
    label: str = ""

    def __post_init__(self) -> None:
        if not self.levels:
            raise ConfigError(self.name, "an axis needs at least one level")
        labels = [lv.label for lv in self.levels]
        if len(set(labels)) != len(labels):
            raise ConfigError(self.name, f"levels repeat a value (got {labels})")

    @property
    def columns(self) -> tuple[str, ...]:
        """The coordinate columns of this axis (the axis itself first)."""
        return tuple(dict.fromkeys(k for lv in self.levels for k, _ in lv.coords))


def path_axis(path: str, values: Sequence[Any], label: str = "") -> Axis:
    """An axis that sets one mission field (`path`) to each of `values`."""
    path = path.strip()
    if not path or any(not part for part in path.split(".")):
        raise ConfigError("--grid", f"not a field path: {shown(path)}")
    levels = tuple(Level(format_value(v), (f"{path}={format_value(v)}",), ((path, v),)) for v in values)
    return Axis(path, levels, label)


def parse_grid_option(text: str) -> Axis:
    """An axis from `--grid PATH=V1,V2,...` (values as YAML scalars; no commas inside a value)."""
    if "=" not in text:
        raise ConfigError("--grid", f"expected PATH=V1,V2,..., got {shown(text)}")
    parts, values = split_override(text, "--grid")
    path = path_text(parts)
    items = [v.strip() for v in values.split(",")]
    if not values.strip() or any(not v for v in items):
        raise ConfigError("--grid", f"empty value in {shown(text)}")
    return path_axis(path, [parse_value(v) for v in items])


def _overrides_of(mapping: Any, where: str) -> tuple[str, ...]:
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, f"expected a mapping of field paths to values, got {shown(mapping)}")
    return tuple(f"{path}={format_value(value)}" for path, value in mapping.items())


def axis_from_data(name: str, raw: Any, where: str) -> Axis:
    """An axis from study-file data.

    `PATH: [v1, v2]` or `PATH: {values: [...], label: ...}` is a path axis; `NAME: {levels: ...,
    label: ...}` a labelled one, with `levels` a mapping of label -> overrides or a list of
    `{label, set, coords}`.
    """
    if isinstance(raw, list):
        return path_axis(name, raw)
    if not isinstance(raw, Mapping):
        raise ConfigError(where, f"expected a list of values or a mapping, got {shown(raw)}")
    unknown = sorted(set(raw) - {"values", "levels", "label"})
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}", "unknown key (valid: values, levels, label)")
    label = str(raw.get("label", ""))
    if ("values" in raw) == ("levels" in raw):
        raise ConfigError(where, "give either values (a field path axis) or levels (a labelled axis)")
    if "values" in raw:
        if not isinstance(raw["values"], list):
            raise ConfigError(f"{where}.values", f"expected a list, got {shown(raw['values'])}")
        return path_axis(name, raw["values"], label)
    levels_raw = raw["levels"]
    levels: list[Level] = []
    if isinstance(levels_raw, Mapping):
        for lab, over in levels_raw.items():
            levels.append(Level(str(lab), _overrides_of(over, f"{where}.levels.{lab}"), ((name, str(lab)),)))
    elif isinstance(levels_raw, list):
        for i, item in enumerate(levels_raw):
            w = f"{where}.levels[{i}]"
            if not isinstance(item, Mapping) or "label" not in item:
                raise ConfigError(w, f"expected a mapping with label, set and coords, got {shown(item)}")
            bad = sorted(set(item) - {"label", "set", "coords"})
            if bad:
                raise ConfigError(f"{w}.{bad[0]}", "unknown key (valid: label, set, coords)")
            coords = item.get("coords", {})
            if not isinstance(coords, Mapping):
                raise ConfigError(f"{w}.coords", f"expected a mapping, got {shown(coords)}")
            lab = str(item["label"])
            levels.append(Level(lab, _overrides_of(item.get("set", {}), f"{w}.set"),
                                ((name, lab), *((str(k), v) for k, v in coords.items()))))
    else:
        raise ConfigError(f"{where}.levels", f"expected a mapping or a list, got {shown(levels_raw)}")
    return Axis(name, tuple(levels), label)


@dataclass(frozen=True)
class GridPoint:
    """One combination of levels (one per axis)."""

    levels: tuple[Level, ...]

    @property
    def overrides(self) -> tuple[str, ...]:
        """Every override of the point, in axis order."""
        return tuple(o for lv in self.levels for o in lv.overrides)

    @property
    def coords(self) -> dict[str, Any]:
        """Coordinate column -> value."""
        return {k: v for lv in self.levels for k, v in lv.coords}


def grid_points(axes: Sequence[Axis]) -> list[GridPoint]:
    """The Cartesian product of the axes (the first axis varies slowest); one empty point for none."""
    check_columns(axes)
    return [GridPoint(combo) for combo in itertools.product(*(a.levels for a in axes))]


def check_columns(axes: Sequence[Axis]) -> None:
    """Axes must not share names or coordinate columns (a results column would be ambiguous)."""
    seen: dict[str, str] = {}
    for a in axes:
        for col in a.columns:
            if col in seen:
                raise ConfigError(a.name, f"column {shown(col)} is also given by axis {shown(seen[col])}")
            seen[col] = a.name


def short_names(names: Sequence[str]) -> dict[str, str]:
    """Short forms of dotted names for run ids: the last part, or as many parts as keep them distinct."""
    for depth in range(1, 1 + max((len(n.split(".")) for n in names), default=1)):
        candidate = {n: ".".join(n.split(".")[-depth:]) for n in names}
        if len(set(candidate.values())) == len(candidate):
            return candidate
    return {n: n for n in names}


def run_id(point: GridPoint, axes: Sequence[Axis], seed: int, prefix: str = "") -> str:
    """A readable, stable, file-safe run id, e.g. `cycle_s=2,method=paper,seed=101`.

    Stable: it depends only on the axis names, level labels and seed. Ids too long for a file name
    are cut and made unique again with a hash of the full text.
    """
    short = short_names([a.name for a in axes])
    return safe_run_id([prefix] if prefix else [], [(short[a.name], lv.label) for a, lv in
                                                     zip(axes, point.levels, strict=True)], seed)


def safe_run_id(head: Sequence[str], pairs: Sequence[tuple[str, str]], seed: int) -> str:
    """`head,name=value,...,seed=N` made file-safe (unsafe characters -> '-', plus a hash if changed)."""
    text = ",".join([*head, *(f"{k}={v}" for k, v in pairs), f"seed={seed}"])
    safe = _UNSAFE.sub("-", text)
    if safe != text or len(safe) > MAX_RUN_ID:
        digest = hashlib.sha256(text.encode()).hexdigest()[:8]
        safe = f"{safe[: MAX_RUN_ID - 9]}~{digest}" if len(safe) > MAX_RUN_ID else f"{safe}~{digest}"
    return safe
