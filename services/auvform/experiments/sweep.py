"""`auvsim sweep`: a mission over a grid of parameters and seeds, in parallel, resumably.

    auvsim sweep mission.yaml --grid channel.tdma.cycle_s=1,2,4 --grid channel.loss.p=0,0.1 \\
        --seeds 4 --jobs 2 --out sweeps/cycle-loss

The grid is the Cartesian product of the `--grid` axes; each point runs with N seeds: the mission's
seed (after `--set` overrides) plus 0 .. N-1. Each run is its own `auvsim run` subprocess writing
`OUT/runs/<run id>/run.mcap` (see `runner`), on this machine or, with `--backend ray`, as a Ray
task anywhere on a cluster (see `ray_backend`); the run id names the parameters and the seed, e.g.
`cycle_s=2,p=0.1,seed=3`. Every point is validated before anything starts. Output:

* `OUT/results.csv`: one row per finished run (parameters, seed, run id, every metric);
* `OUT/summary.csv`: one row per grid point (mean, 95 % CI half-width and count of each metric);
* `OUT/lines.png` (metric against the first parameter, a line per value of the second, a panel per
  value of the third) and, with two or three parameters, `OUT/heatmap.png`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.cluster import available_cores
from auvform.config.loader import load_mission, load_mission_data, mission_from_data
from auvform.errors import AuvsimError, ConfigError
from auvform.experiments.execution import execute_runs
from auvform.experiments.figures import metric_scale
from auvform.experiments.grid import Axis, GridPoint, format_value, grid_points, parse_grid_option, run_id
from auvform.experiments.results import (
    Metric,
    flatten_metrics,
    metric_columns,
    summarize,
    summary_columns,
    write_csv_atomic,
)
from auvform.experiments.runner import Execution, RunSpec
from auvform.output_paths import check_output_folder


@dataclass(frozen=True)
class Sweep:
    """A grid of missions: `mission` with `base_overrides`, every point of `axes`, `n_seeds` seeds each."""

    mission: Path
    axes: tuple[Axis, ...]
    n_seeds: int = 1
    base_overrides: tuple[str, ...] = ()
    band_m: float | None = None
    name: str = "sweep"
    labels: dict[str, str] = field(default_factory=dict)
    """Display labels of parameter columns (for figures and tables)."""

    def __post_init__(self) -> None:
        if self.n_seeds < 1:
            raise ConfigError("--seeds", f"must be >= 1 (got {self.n_seeds})")
        if self.band_m is not None and not self.band_m > 0:
            raise ConfigError("--band", f"must be a positive number of metres (got {self.band_m})")

    @property
    def param_columns(self) -> list[str]:
        """Result columns that hold parameters (one per axis, plus extra level coordinates)."""
        return [c for a in self.axes for c in a.columns]


@dataclass(frozen=True)
class PlannedRun:
    """A run of the sweep: its grid point, seed and spec."""

    point: GridPoint
    seed: int
    spec: RunSpec


def _describe(point: GridPoint) -> str:
    return ", ".join(f"{k}={v}" for k, v in point.coords.items()) or "(no parameters)"


def validate(sweep: Sweep) -> tuple[list[str], int]:
    """Load the mission at every grid point (ConfigError naming the point on the first bad one).

    Returns the follower ids and the base seed (the mission's, after the base overrides).
    """
    base = load_mission(sweep.mission, sweep.base_overrides)
    raw = load_mission_data(sweep.mission.read_text(), str(sweep.mission))  # parse the YAML once
    for point in grid_points(sweep.axes):
        try:
            mission_from_data(raw, [*sweep.base_overrides, *point.overrides], source=str(sweep.mission))
        except ConfigError as exc:
            raise ConfigError(exc.field, f"{exc.detail} [grid point {_describe(point)}]",
                              source=exc.source) from None
    return [v.id for v in base.followers], base.seed


def plan(sweep: Sweep, base_seed: int, out: Path) -> list[PlannedRun]:
    """Every run of the sweep in a stable order (points as the grid orders them, then seeds), each in
    `out/runs/<run id>`."""
    runs = []
    for point in grid_points(sweep.axes):
        for k in range(sweep.n_seeds):
            seed = base_seed + k
            rid = run_id(point, sweep.axes, seed)
            spec = RunSpec(rid, out / "runs" / rid, sweep.mission,
                           (*sweep.base_overrides, *point.overrides), seed, tuple(point.coords.items()))
            runs.append(PlannedRun(point, seed, spec))
    return runs


def result_rows(sweep: Sweep, runs: Sequence[PlannedRun], execution: Execution) -> list[dict[str, Any]]:
    """One row per finished run of the plan, in plan order."""
    rows = []
    for r in runs:
        record = execution.finished.get(r.spec.run_dir)
        if record is None:
            continue
        rows.append({**r.point.coords, "seed": r.seed, "run_id": r.spec.run_id, **flatten_metrics(record)})
    return rows


@dataclass(frozen=True)
class SweepOutcome:
    """What a sweep wrote: its finished rows, the per-point summary and the files."""

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    files: list[Path]


def write_tables(sweep: Sweep, out: Path,
                 rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], list[Path]]:
    """results.csv and summary.csv from the finished rows."""
    params = sweep.param_columns
    metrics = metric_columns(rows, params)
    results = write_csv_atomic(out / "results.csv", [*params, "seed", "run_id", *metrics], rows)
    summary = summarize(rows, params, metrics)
    summary_file = write_csv_atomic(out / "summary.csv", summary_columns(params, metrics), summary)
    return summary, [results, summary_file]


def write_plots(sweep: Sweep, out: Path, summary: list[dict[str, Any]], metric: Metric,
                log_y: bool = False) -> list[Path]:
    """lines.png (and heatmap.png with 2-3 parameters) of `metric`; nothing for other shapes."""
    from auvform.experiments.figures import heatmap_figure, lines_figure

    axes = [a.name for a in sweep.axes]
    if not summary or not 1 <= len(axes) <= 3 or f"{metric}.mean" not in summary[0]:
        return []
    hue = axes[1] if len(axes) > 1 else None
    panel = axes[2] if len(axes) > 2 else None
    files = [lines_figure(summary, out / "lines.png", x=axes[0], metric=metric, hue=hue, panel=panel,
                          labels=sweep.labels, log_y=log_y)]
    if len(axes) >= 2:
        files.append(heatmap_figure(summary, out / "heatmap.png", x=axes[0], y=axes[1], metric=metric,
                                    panel=panel, labels=sweep.labels))
    return files


def finish(sweep: Sweep, out: Path, runs: Sequence[PlannedRun], execution: Execution, *, metric: Metric,
           plots: bool = True, log_y: bool = False) -> SweepOutcome:
    """Tables from every finished run (also after an interrupt), and plots unless interrupted."""
    out.mkdir(parents=True, exist_ok=True)
    rows = result_rows(sweep, runs, execution)
    summary, files = write_tables(sweep, out, rows)
    if plots and not execution.interrupted:
        files += write_plots(sweep, out, summary, metric, log_y)
    return SweepOutcome(rows, summary, files)


def format_metric(value: float | None, scale: float = 1.0) -> str:
    """A metric value for a table: three significant digits for large and small ones, else two
    decimals; "-" for none."""
    if value is None or not math.isfinite(value):
        return "-"
    v = value * scale
    return f"{v:.3g}" if abs(v) >= 1000 or (abs(v) < 0.01 and v != 0) else f"{v:.2f}"


def metric_cell(entry: Mapping[str, Any] | None, metric: Metric) -> str:
    """A summary row's mean of `metric`, with its 95 % CI half-width where there is one."""
    if entry is None:
        return "-"
    scale = metric_scale(metric)
    mean, ci = entry.get(f"{metric}.mean"), entry.get(f"{metric}.ci95")
    if mean is None:
        return "-"
    # The interval to two significant digits: its own precision, whatever the mean's magnitude.
    return format_metric(mean, scale) if ci is None else f"{format_metric(mean, scale)} ± {ci * scale:.2g}"


def summary_table(sweep: Sweep, summary: Sequence[Mapping[str, Any]], metric: Metric) -> str:
    """What a sweep found, as a plain table: one line per grid point (its parameters, the runs that
    finished, `metric` with its 95 % CI over seeds), then the point where `metric` is lowest."""
    params = sweep.param_columns
    unit = " (deg)" if metric.in_radians else ""
    header = [*params, "runs", f"{metric}{unit}"]
    rows = [[format_value(r.get(c)) for c in params] + [str(r.get("runs", 0)), metric_cell(r, metric)]
            for r in summary]
    widths = [max(len(line[i]) for line in [header, *rows]) for i in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i < len(params) else c.rjust(w)
                         for i, (c, w) in enumerate(zip(cells, widths, strict=True))).rstrip()

    out = [line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)]
    scored = [r for r in summary if r.get(f"{metric}.mean") is not None]
    if scored:
        best = min(scored, key=lambda r: r[f"{metric}.mean"])
        at = ", ".join(f"{c}={format_value(best.get(c))}" for c in params)
        out.append(f"lowest {metric}: {format_metric(best[f'{metric}.mean'], metric_scale(metric))}{unit} "
                   f"at {at}")
    else:
        out.append(f"no finished run has a value of {metric}")
    return "\n".join(out)


def prepare_fmus(missions: Sequence[Path], overrides: Sequence[str] = ()) -> None:
    """Build the missions' FMUs once, here (parallel runs would otherwise all build them at once), and
    check that every vehicle can start (`onboard.factory.check_vehicles`)."""
    from auvform.onboard.factory import check_vehicles

    for m in missions:
        check_vehicles(load_mission(m, overrides))


def raise_for(execution: Execution, total: int) -> None:
    """KeyboardInterrupt if interrupted (exit 130), AuvsimError (exit 1) if runs failed."""
    if execution.interrupted:
        raise KeyboardInterrupt
    if execution.failed:
        run_dir, why = next(iter(execution.failed.items()))
        raise AuvsimError(f"{len(execution.failed)} of {total} runs failed; first {run_dir.name}: {why} "
                          f"(log: {run_dir / 'run.log'}); repeat the command to retry them")


def check_backend(args: argparse.Namespace) -> int | None:
    """The `--jobs` to use (None: as many as the Ray cluster takes); ConfigError on bad options."""
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError("--jobs", f"must be >= 1 (got {args.jobs})")
    if args.ray_address is not None and args.backend != "ray":
        raise ConfigError("--ray-address", "needs --backend ray")
    if args.backend == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:
            raise ConfigError("--backend", "ray is not installed: pip install 'auvform[cluster]'")
        return args.jobs
    return args.jobs or available_cores()


def sweep_command(args: argparse.Namespace) -> int:
    """`auvsim sweep`: validate every point, run, write tables and plots, print a summary line."""
    if not args.grid:
        raise ConfigError("--grid", "give at least one --grid PATH=V1,V2,...")
    check_output_folder(args.out, "--out")
    jobs = check_backend(args)
    axes = tuple(parse_grid_option(g) for g in args.grid)
    sweep = Sweep(args.mission, axes, n_seeds=args.seeds, base_overrides=tuple(args.overrides),
                  band_m=args.band)
    followers, base_seed = validate(sweep)
    metric = Metric.parse(args.metric)
    metric.check(followers)
    runs = plan(sweep, base_seed, args.out)
    prepare_fmus([sweep.mission], sweep.base_overrides)
    execution = execute_runs([r.spec for r in runs], jobs=jobs, transport=args.transport,
                             band_m=sweep.band_m, label="sweep", backend=args.backend,
                             ray_address=args.ray_address)
    outcome = finish(sweep, args.out, runs, execution, metric=metric, log_y=args.log_y)
    print(summary_table(sweep, outcome.summary, metric))
    print(execution.summary("sweep", len(runs)), file=sys.stderr)
    for path in outcome.files:
        print(f"sweep: wrote {path}", file=sys.stderr)
    raise_for(execution, len(runs))
    return 0
