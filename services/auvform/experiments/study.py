"""`auvsim study`: a study file lists sweeps; run them all and write a Markdown report with figures.

    auvsim study mission/experiments/link_degradation.yaml --out studies/link [--jobs 2] [--seeds 4] \
        [--backend ray [--ray-address ADDR]]

A study file (YAML):

    name: link-degradation
    description: ...
    mission: base.yaml            # default mission of every sweep (paths relative to the study file)
    seeds: 4                      # per grid point (--seeds overrides)
    metric: mean.rms_position_error_m
    labels: {channel.tdma.cycle_s: TDMA cycle (s)}      # display names of parameter columns
    definitions: {...}            # free space for YAML anchors
    sweeps:
      - name: cycle
        title: ...
        mission: other.yaml       # optional
        set: {channel.loss.model: none}                  # overrides of this sweep
        grid: {channel.tdma.cycle_s: [1, 2, 4], method: {levels: {...}}}   # see experiments.grid
        figures: [{name: ..., x: ..., hue: ..., panel: ..., log_y: true, title: ..., metric: ...}]
        table: {rows: [...], columns: ..., also: [...], each: [...], metric: ...}

Every point of every sweep is validated first; then all runs go to one pool (so cores stay busy across
sweep boundaries). Output: `OUT/<sweep>/` (a sweep directory: runs/, results.csv, summary.csv),
`OUT/figures/<figure>.png` and `OUT/study.md`. Rerunning resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvform.config.loader import parse_yaml, read_mission_text
from auvform.errors import ConfigError
from auvform.experiments.cli_options import DEFAULT_METRIC
from auvform.experiments.execution import execute_runs
from auvform.experiments.figures import column_label, metric_label, metric_scale
from auvform.experiments.grid import axis_from_data, format_value
from auvform.experiments.results import Metric
from auvform.experiments.sweep import (
    PlannedRun,
    Sweep,
    SweepOutcome,
    check_backend,
    finish,
    format_metric,
    metric_cell,
    plan,
    prepare_fmus,
    raise_for,
    validate,
)
from auvform.output_paths import check_output_folder
from auvform.validation import shown

_TOP_KEYS = {"name", "description", "mission", "seeds", "metric", "labels", "definitions", "sweeps"}
_SWEEP_KEYS = {"name", "title", "mission", "set", "grid", "figures", "table"}
_FIGURE_KEYS = {"name", "x", "hue", "panel", "log_y", "title", "metric"}
_TABLE_KEYS = {"rows", "columns", "also", "each", "metric"}


@dataclass(frozen=True)
class FigureSpec:
    """A line figure of a sweep's summary: `metric` against `x`, a line per `hue`, a panel per `panel`."""

    name: str
    x: str
    hue: str | None = None
    panel: str | None = None
    log_y: bool = False
    title: str = ""
    metric: Metric | None = None


@dataclass(frozen=True)
class TableSpec:
    """A Markdown table: a row per combination of `rows` columns, a column per value of `columns`,
    cells "mean ± CI half-width"; `also` adds columns with the row's mean of other metrics (for one
    that does not depend on `columns`), `each` a column per value of `columns` for each other metric
    (for one that does)."""

    rows: tuple[str, ...]
    columns: str | None = None
    also: tuple[Metric, ...] = ()
    metric: Metric | None = None
    each: tuple[Metric, ...] = ()


@dataclass(frozen=True)
class StudySweep:
    """One sweep of a study and what to show of it."""

    name: str
    title: str
    sweep: Sweep
    figures: tuple[FigureSpec, ...]
    table: TableSpec | None


@dataclass(frozen=True)
class Study:
    """A study file, parsed."""

    name: str
    description: str
    path: Path
    seeds: int
    metric: Metric
    labels: dict[str, str]
    sweeps: tuple[StudySweep, ...]


def _mapping(raw: Any, where: str, allowed: set[str]) -> Mapping[str, Any]:
    if not isinstance(raw, Mapping):
        raise ConfigError(where, f"expected a mapping, got {shown(raw)}")
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}" if where else unknown[0],
                          f"unknown key (valid: {', '.join(sorted(allowed))})")
    return raw


def _str_or_none(raw: Any, where: str) -> str | None:
    if raw is None or isinstance(raw, str):
        return raw
    raise ConfigError(where, f"expected a column name, got {shown(raw)}")


def _metric_or_none(raw: Any, where: str) -> Metric | None:
    text = _str_or_none(raw, where)
    return None if text is None else Metric.parse(text, where)


def _figure(raw: Any, where: str, index: int, sweep_name: str) -> FigureSpec:
    raw = _mapping(raw, where, _FIGURE_KEYS)
    if "x" not in raw:
        raise ConfigError(f"{where}.x", "is required")
    return FigureSpec(name=str(raw.get("name", f"{sweep_name}_{index + 1}")), x=str(raw["x"]),
                      hue=_str_or_none(raw.get("hue"), f"{where}.hue"),
                      panel=_str_or_none(raw.get("panel"), f"{where}.panel"),
                      log_y=bool(raw.get("log_y", False)), title=str(raw.get("title", "")),
                      metric=_metric_or_none(raw.get("metric"), f"{where}.metric"))


def _table(raw: Any, where: str) -> TableSpec:
    raw = _mapping(raw, where, _TABLE_KEYS)
    rows = raw.get("rows")
    rows = [rows] if isinstance(rows, str) else rows
    if not isinstance(rows, list) or not rows:
        raise ConfigError(f"{where}.rows", f"expected a list of column names, got {shown(raw.get('rows'))}")
    lists: dict[str, tuple[Metric, ...]] = {}
    for key in ("also", "each"):
        value = raw.get(key, [])
        if not isinstance(value, list):
            raise ConfigError(f"{where}.{key}", f"expected a list of metrics, got {shown(value)}")
        lists[key] = tuple(Metric.parse(str(a), f"{where}.{key}[{i}]") for i, a in enumerate(value))
    columns = _str_or_none(raw.get("columns"), f"{where}.columns")
    if lists["each"] and columns is None:
        raise ConfigError(f"{where}.each", "needs `columns` (a column per value of it)")
    return TableSpec(tuple(str(r) for r in rows), columns, lists["also"],
                     _metric_or_none(raw.get("metric"), f"{where}.metric"), lists["each"])


def load_study(path: Path, seeds: int | None = None) -> Study:
    """Parse a study file (ConfigError naming the file and the key on any problem)."""
    try:
        return _load_study(path, seeds)
    except ConfigError as exc:
        raise ConfigError(exc.field, exc.detail, source=exc.source or str(path)) from None


def _load_study(path: Path, seeds: int | None) -> Study:
    raw = parse_yaml(read_mission_text(path, "study"), str(path))
    if isinstance(raw, Mapping) and "vehicles" in raw and "sweeps" not in raw:
        raise ConfigError("(file)", f"this is a mission file: use `auvsim run {path}` or "
                          f"`auvsim validate {path}`")
    if not isinstance(raw, Mapping):
        raise ConfigError("(top level)", "a study file must be a mapping")
    raw = _mapping(raw, "", _TOP_KEYS)
    n_seeds = seeds if seeds is not None else raw.get("seeds", 1)
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ConfigError("seeds", f"must be an integer >= 1 (got {shown(n_seeds)})")
    labels_raw = raw.get("labels") or {}
    labels = {str(k): str(v) for k, v in _mapping(labels_raw, "labels", set(labels_raw)).items()}
    metric = Metric.parse(str(raw.get("metric", DEFAULT_METRIC)), "metric")
    sweeps_raw = raw.get("sweeps")
    if not isinstance(sweeps_raw, list) or not sweeps_raw:
        raise ConfigError("sweeps", "a study needs a non-empty list of sweeps")
    sweeps = [_sweep_from_data(raw_sweep, f"sweeps[{i}]", i, raw.get("mission"), path, n_seeds, labels)
              for i, raw_sweep in enumerate(sweeps_raw)]
    names = [s.name for s in sweeps]
    if len(set(names)) != len(names):
        raise ConfigError("sweeps", f"sweep names must be unique (got {names})")
    return Study(str(raw.get("name", path.stem)), str(raw.get("description", "")).strip(), path, n_seeds,
                 metric, labels, tuple(sweeps))


def _sweep_from_data(raw: Any, where: str, index: int, default_mission: Any, path: Path, n_seeds: int,
                     labels: dict[str, str]) -> StudySweep:
    """One entry of `sweeps:` (mission paths relative to the study file)."""
    raw = _mapping(raw, where, _SWEEP_KEYS)
    name = str(raw.get("name", f"sweep{index + 1}"))
    if not name.replace("-", "").replace("_", "").isalnum():
        raise ConfigError(f"{where}.name", f"must be letters, digits, '-' or '_' (got {shown(name)})")
    mission = raw.get("mission", default_mission)
    if not isinstance(mission, str):
        raise ConfigError(f"{where}.mission", "give the sweep's mission file (or a study-level mission)")
    grid = _mapping(raw.get("grid"), f"{where}.grid", set(raw.get("grid") or {}))
    if not grid:
        raise ConfigError(f"{where}.grid", "a sweep needs at least one axis")
    axes = tuple(axis_from_data(str(k), v, f"{where}.grid.{k}") for k, v in grid.items())
    overrides = _mapping(raw.get("set", {}), f"{where}.set", set(raw.get("set") or {}))
    sweep = Sweep((path.parent / mission).resolve(), axes, n_seeds=n_seeds,
                  base_overrides=tuple(f"{k}={format_value(v)}" for k, v in overrides.items()),
                  name=name, labels=labels)
    figures = tuple(_figure(f, f"{where}.figures[{j}]", j, name)
                    for j, f in enumerate(raw.get("figures", [])))
    table = _table(raw["table"], f"{where}.table") if "table" in raw else None
    columns = set(sweep.param_columns)
    used = [(f"{where}.figures", c) for f in figures for c in (f.x, f.hue, f.panel)]
    used += [(f"{where}.table", c) for c in ((*table.rows, table.columns) if table else ())]
    for spec_where, col in used:
        if col is not None and col not in columns:
            raise ConfigError(spec_where, f"{shown(col)} is not a parameter column of the sweep "
                              f"(have {', '.join(sorted(columns))})")
    return StudySweep(name, str(raw.get("title", name)), sweep, figures, table)


def markdown_table(summary: Sequence[Mapping[str, Any]], spec: TableSpec, metric: Metric,
                   labels: Mapping[str, str]) -> str:
    """The table of a sweep's summary rows as GitHub Markdown."""
    metric = spec.metric or metric
    keys = list(dict.fromkeys(tuple(r.get(c) for c in spec.rows) for r in summary))
    columns = list(dict.fromkeys(r.get(spec.columns) for r in summary)) if spec.columns else [None]
    header = [column_label(c, labels) for c in spec.rows] + [metric_label(a) for a in spec.also]
    header += [str(c) for c in columns] if spec.columns else [metric_label(metric)]
    header += [f"{metric_label(e)}: {c}" for e in spec.each for c in columns]
    rule = "|" + "---|" * len(spec.rows) + "---:|" * (len(header) - len(spec.rows))
    lines = ["| " + " | ".join(header) + " |", rule]
    for key in keys:
        members = [r for r in summary if tuple(r.get(c) for c in spec.rows) == key]
        cells = [format_value(k) for k in key]
        for a in spec.also:
            values = [v for r in members if (v := r.get(f"{a}.mean")) is not None]
            cells.append(format_metric(math.fsum(values) / len(values), metric_scale(a)) if values else "-")
        entries = [next((r for r in members if spec.columns is None or r.get(spec.columns) == c), None)
                   for c in columns]
        cells += [metric_cell(entry, metric) for entry in entries]
        cells += [metric_cell(entry, e) for e in spec.each for entry in entries]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


@dataclass(frozen=True)
class StudyOutcome:
    """What `run_study` produced."""

    report: Path
    figures: list[Path]
    sweeps: dict[str, SweepOutcome]


def run_study(study: Study, out: Path, *, jobs: int | None, transport: str = "inproc",
              only: Sequence[str] = (), backend: str = "local",
              ray_address: str | None = None) -> StudyOutcome:
    """Validate every sweep, run all their runs in one pool, write tables, figures and study.md."""
    from auvform.experiments.figures import lines_figure

    unknown = sorted(set(only) - {s.name for s in study.sweeps})
    if unknown:
        raise ConfigError("--only", f"no sweep {shown(unknown[0])} in the study (have "
                          f"{', '.join(s.name for s in study.sweeps)})")
    chosen = [s for s in study.sweeps if not only or s.name in only]
    plans: dict[str, list[PlannedRun]] = {}
    for s in chosen:
        followers, base_seed = validate(s.sweep)
        for field, m in _metrics_named(study, s):
            try:
                m.check(followers, field)
            except ConfigError as exc:
                raise ConfigError(exc.field, exc.detail, source=str(study.path)) from None
        plans[s.name] = plan(s.sweep, base_seed, out / s.name)
    prepare_fmus(sorted({s.sweep.mission for s in chosen}), ())
    specs = [r.spec for s in chosen for r in plans[s.name]]
    execution = execute_runs(specs, jobs=jobs, transport=transport, label=f"study {study.name}",
                             backend=backend, ray_address=ray_address)
    outcomes: dict[str, SweepOutcome] = {}
    figures: list[Path] = []
    for s in chosen:
        outcomes[s.name] = finish(s.sweep, out / s.name, plans[s.name], execution, metric=study.metric,
                                  plots=False)
        if execution.interrupted:
            continue
        for f in s.figures:
            figures.append(lines_figure(outcomes[s.name].summary, out / "figures" / f"{f.name}.png", x=f.x,
                                        metric=f.metric or study.metric, hue=f.hue, panel=f.panel,
                                        labels=study.labels, title=f.title, log_y=f.log_y))
    report = out / "study.md"
    report.write_text(study_markdown(study, chosen, outcomes, figures, out))
    print(execution.summary(f"study {study.name}", len(specs)), file=sys.stderr)
    raise_for(execution, len(specs))
    return StudyOutcome(report, figures, outcomes)


def _metrics_named(study: Study, s: StudySweep) -> list[tuple[str, Metric]]:
    """(field of the study file, metric) of every metric shown for sweep `s`."""
    where = f"sweeps[{study.sweeps.index(s)}]"
    named = [("metric", study.metric)]
    named += [(f"{where}.figures[{j}].metric", f.metric) for j, f in enumerate(s.figures) if f.metric]
    if s.table is not None:
        t = f"{where}.table"
        named += [(f"{t}.metric", s.table.metric)] if s.table.metric else []
        named += [(f"{t}.also[{i}]", m) for i, m in enumerate(s.table.also)]
        named += [(f"{t}.each[{i}]", m) for i, m in enumerate(s.table.each)]
    return named


def study_markdown(study: Study, sweeps: Sequence[StudySweep], outcomes: Mapping[str, SweepOutcome],
                   figures: Sequence[Path], out: Path) -> str:
    """The study report: description, then per sweep its table and its figures."""
    n = study.seeds
    parts = [f"# Study: {study.name}", "", study.description, "",
             f"Cells: {metric_label(study.metric)}, mean ± half-width of the 95 % confidence interval "
             f"(Student t) over {n} seed{'s' if n > 1 else ''} per point.", ""]
    for s in sweeps:
        outcome = outcomes[s.name]
        runs = sum(r["runs"] for r in outcome.summary)
        parts += [f"## {s.title}", "", f"Sweep `{s.name}`: {len(outcome.summary)} points, {runs} runs "
                  f"(results: `{s.name}/results.csv`, `{s.name}/summary.csv`).", ""]
        if s.table is not None:
            parts += [markdown_table(outcome.summary, s.table, study.metric, study.labels), ""]
        for f in s.figures:
            path = out / "figures" / f"{f.name}.png"
            if path in figures:
                parts += [f"![{f.title or f.name}](figures/{f.name}.png)", ""]
    return "\n".join(parts)


def study_command(args: argparse.Namespace) -> int:
    """`auvsim study`."""
    check_output_folder(args.out, "--out")
    jobs = check_backend(args)
    study = load_study(args.study, args.seeds)
    if args.band is not None:
        sweeps = tuple(dataclasses.replace(s, sweep=dataclasses.replace(s.sweep, band_m=args.band))
                       for s in study.sweeps)
        study = dataclasses.replace(study, sweeps=sweeps)
    outcome = run_study(study, args.out, jobs=jobs, transport=args.transport, only=args.only,
                        backend=args.backend, ray_address=args.ray_address)
    for path in [*outcome.figures, outcome.report]:
        print(f"study: wrote {path}", file=sys.stderr)
    print(outcome.report.read_text())
    return 0
