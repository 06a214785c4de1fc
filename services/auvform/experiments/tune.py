"""`auvsim tune`: controller gains that minimise a formation metric, by bounded Nelder-Mead.

    auvsim tune mission/paper/remus/blended.yaml --scenario mission/paper/remus/curve_yaw_error.yaml \\
        --param controller.kv=0.2:5 --param controller.kw=1:40 --budget 30 --jobs 2

The objective of a candidate point is the metric (default `mean.rms_position_error_m`) averaged over
every scenario (the mission and each `--scenario`) and seed (mission seed + 0..N-1); each of those
runs is a sweep-style run (`auvsim run` subprocess, `OUT/runs/<run id>/`), so evaluations are run in
parallel, cached on disk and reused by a later call with the same `--out`. A failed run or a missing
metric makes the point infinitely bad.

`controller.X` and `estimator.X` are shorthand for every follower's `vehicles.*.controller.X`; full
paths are accepted. The reference is the first scenario's own value of each parameter (the file's,
or the schema default: the paper's Kv = 1, Kw = 10); the search starts there (clipped onto the
bounds), and the report compares the optimum with it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.config.loader import load_mission, resolved_config
from auvform.errors import AuvsimError, ConfigError
from auvform.experiments.grid import format_value, parse_value, safe_run_id, short_names
from auvform.experiments.optimize import OptimResult, Point, nelder_mead
from auvform.experiments.results import flatten_metrics, write_csv_atomic
from auvform.experiments.runner import CpuMeter, CpuUsage, RunSpec, available_cores, execute_runs
from auvform.experiments.sweep import check_metric, prepare_fmus

_SHORTHAND = ("controller.", "estimator.")
DIGITS = 4
"""Decimals kept of each parameter value (the cache and the run ids use the rounded values)."""


@dataclass(frozen=True)
class TuneParam:
    """A tuned mission field (`path`, as overrides spell it), as the user named it, and its bounds."""

    name: str
    path: str
    lower: float
    upper: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise ConfigError(f"--param {self.name}",
                              f"needs finite bounds LO < HI (got {self.lower}:{self.upper})")


def parse_param(text: str) -> TuneParam:
    """`controller.kv=0.2:5` -> TuneParam("controller.kv", "vehicles.*.controller.kv", 0.2, 5.0)."""
    if "=" not in text or ":" not in text.split("=", 1)[1]:
        raise ConfigError("--param", f"expected PATH=LO:HI, got {text!r}")
    name, bounds = (s.strip() for s in text.split("=", 1))
    lo_text, hi_text = bounds.split(":", 1)
    lo, hi = parse_value(lo_text), parse_value(hi_text)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi)):
        raise ConfigError(f"--param {name}", f"bounds must be numbers (got {bounds!r})")
    path = f"vehicles.*.{name}" if name.startswith(_SHORTHAND) else name
    return TuneParam(name, path, float(lo), float(hi))


def resolved_value(data: Any, path: str) -> float | None:
    """The numeric value at an override path in resolved mission data (`*`: the first follower's)."""
    node = data
    for part in path.split("."):
        if isinstance(node, list | tuple):
            if part == "*":
                items = [x for x in node if not (isinstance(x, dict) and x.get("role") == "leader")] or node
                node = items[0] if items else None
            else:
                node = next((x for x in node if isinstance(x, dict) and x.get("id") == part),
                            node[int(part)] if part.isdigit() and int(part) < len(node) else None)
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            return None
        if node is None:
            return None
    return float(node) if isinstance(node, int | float) and not isinstance(node, bool) else None


@dataclass
class Evaluation:
    """One candidate point: its objective and the metric per scenario (None where runs failed)."""

    point: Point
    value: float
    per_scenario: dict[str, float | None]
    runs: int


@dataclass
class TuneObjective:
    """The batch objective handed to the optimiser: runs, caches and averages."""

    scenarios: tuple[Path, ...]
    params: tuple[TuneParam, ...]
    seeds: tuple[int, ...]
    base_overrides: tuple[str, ...]
    metric: str
    out: Path
    jobs: int
    transport: str
    band_m: float | None
    evaluations: dict[Point, Evaluation] = field(default_factory=dict)
    runs_started: int = 0
    runs_failed: int = 0

    def __post_init__(self) -> None:
        stems = [p.stem for p in self.scenarios]
        unique = len(set(stems)) == len(stems)
        self._labels = stems if unique else [f"s{i + 1}-{s}" for i, s in enumerate(stems)]
        self._short = short_names([p.path for p in self.params])

    @property
    def scenario_labels(self) -> list[str]:
        """A name per scenario (its file stem, numbered if stems repeat)."""
        return list(self._labels)

    def _spec(self, point: Point, scenario: int, seed: int) -> RunSpec:
        pairs = [(self._short[p.path], format_value(v)) for p, v in zip(self.params, point, strict=True)]
        rid = safe_run_id([self._labels[scenario]], pairs, seed)
        overrides = (*self.base_overrides,
                     *(f"{p.path}={format_value(v)}" for p, v in zip(self.params, point, strict=True)))
        return RunSpec(rid, self.out / "runs" / rid, self.scenarios[scenario], overrides, seed,
                       tuple((p.name, v) for p, v in zip(self.params, point, strict=True)))

    def __call__(self, points: list[Point]) -> list[float]:
        points = [tuple(round(v, DIGITS) for v in p) for p in points]
        todo = list(dict.fromkeys(p for p in points if p not in self.evaluations))
        specs = {(p, s, seed): self._spec(p, s, seed) for p in todo for s in range(len(self.scenarios))
                 for seed in self.seeds}
        if specs:
            execution = execute_runs(list(specs.values()), jobs=self.jobs, transport=self.transport,
                                     band_m=self.band_m, label="tune")
            self.runs_started += execution.started
            self.runs_failed += len(execution.failed)
            if execution.interrupted:
                raise KeyboardInterrupt
            for p in todo:
                per: dict[str, float | None] = {}
                for s, label in enumerate(self._labels):
                    values = [self._metric(execution.finished.get(specs[(p, s, seed)].run_dir))
                              for seed in self.seeds]
                    complete = all(v is not None for v in values)
                    per[label] = math.fsum(values) / len(values) if complete else None
                ok = [v for v in per.values() if v is not None]
                value = math.fsum(ok) / len(ok) if len(ok) == len(per) else math.inf
                self.evaluations[p] = Evaluation(p, value, per, len(self.seeds) * len(self.scenarios))
                _progress(self, p)
        return [self.evaluations[p].value for p in points]

    def _metric(self, record: dict[str, Any] | None) -> float | None:
        if record is None:
            return None
        value = flatten_metrics(record).get(self.metric)
        return float(value) if value is not None and math.isfinite(value) else None


def _progress(objective: TuneObjective, point: Point) -> None:
    if not sys.stderr.isatty():
        return
    best = min(e.value for e in objective.evaluations.values())
    text = ", ".join(f"{p.name}={format_value(v)}" for p, v in zip(objective.params, point, strict=True))
    print(f"tune: {len(objective.evaluations)}: {text} -> {objective.evaluations[point].value:.4g} "
          f"(best {best:.4g})", file=sys.stderr)


@dataclass(frozen=True)
class TuneResult:
    """The outcome of `tune`."""

    objective: TuneObjective
    optim: OptimResult
    reference: Point | None
    reference_eval: Evaluation | None
    best: Evaluation
    cpu: CpuUsage

    @property
    def relative_gain(self) -> float | None:
        """(reference - optimum) / reference: the fraction of the reference's metric removed."""
        ref = self.reference_eval
        if ref is None or not math.isfinite(ref.value) or ref.value == 0.0:
            return None
        return (ref.value - self.best.value) / ref.value


def tune(scenarios: Sequence[Path], params: Sequence[TuneParam], *, out: Path, n_seeds: int = 1,
         base_overrides: Sequence[str] = (), metric: str = "mean.rms_position_error_m", budget: int = 30,
         jobs: int = 1, transport: str = "inproc", band_m: float | None = None) -> TuneResult:
    """Validate, evaluate the reference, run the optimiser and pick the best evaluated point."""
    if not params:
        raise ConfigError("--param", "give at least one --param PATH=LO:HI")
    if len({p.path for p in params}) != len(params):
        raise ConfigError("--param", "a parameter is given twice")
    if n_seeds < 1:
        raise ConfigError("--seeds", f"must be >= 1 (got {n_seeds})")
    if budget < len(params) + 1:
        raise ConfigError("--budget", f"must be at least {len(params) + 1} (the initial simplex; "
                          f"got {budget})")
    first = load_mission(scenarios[0], base_overrides)
    for path in scenarios:
        mission = load_mission(path, base_overrides)
        check_metric(metric, [v.id for v in mission.followers])
        for corner in ("lower", "upper"):
            overrides = [*base_overrides, *(f"{p.path}={format_value(getattr(p, corner))}" for p in params)]
            try:
                load_mission(path, overrides)
            except ConfigError as exc:
                raise ConfigError(exc.field, f"{exc.detail} [with every parameter at its {corner} bound]",
                                  source=exc.source) from None
    meter = CpuMeter()
    prepare_fmus(list(scenarios), base_overrides)
    data = resolved_config(first)
    ref_values = [resolved_value(data, p.path) for p in params]
    reference = tuple(ref_values) if all(v is not None for v in ref_values) else None
    objective = TuneObjective(tuple(scenarios), tuple(params), tuple(first.seed + k for k in range(n_seeds)),
                              tuple(base_overrides), metric, out, jobs, transport, band_m)
    ref_eval = None
    if reference is not None:
        objective([reference])
        ref_eval = objective.evaluations[tuple(round(v, DIGITS) for v in reference)]
        if objective.runs_failed == len(scenarios) * n_seeds:
            raise AuvsimError(f"every run of the reference point failed (logs under {out / 'runs'})")
    lower, upper = [p.lower for p in params], [p.upper for p in params]
    middle = tuple((lo + hi) / 2 for lo, hi in zip(lower, upper, strict=True))
    x0 = reference if reference is not None else middle
    optim = nelder_mead(objective, x0, lower, upper, budget=budget, digits=DIGITS)
    best = min(objective.evaluations.values(), key=lambda e: e.value)
    result = TuneResult(objective, optim, reference, ref_eval, best, meter.stop())
    write_evaluations(result, out / "evaluations.csv")
    return result


def write_evaluations(result: TuneResult, path: Path) -> Path:
    """Every evaluated point with its objective and per-scenario metric, in evaluation order."""
    obj = result.objective
    names = [p.name for p in obj.params]
    rows = [{**dict(zip(names, e.point, strict=True)), obj.metric: e.value,
             **{f"{s}.{obj.metric}": v for s, v in e.per_scenario.items()}} for e in obj.evaluations.values()]
    header = [*names, obj.metric, *(f"{s}.{obj.metric}" for s in obj.scenario_labels)]
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_csv_atomic(path, header, rows)


def _num(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.4g}"


def result_dict(result: TuneResult) -> dict[str, Any]:
    """The result as JSON-ready data."""
    obj, ref = result.objective, result.reference_eval
    return {
        "metric": obj.metric,
        "scenarios": [str(p) for p in obj.scenarios],
        "seeds": list(obj.seeds),
        "params": [{"name": p.name, "path": p.path, "lower": p.lower, "upper": p.upper,
                    "reference": result.reference[i] if result.reference else None,
                    "optimum": result.best.point[i]} for i, p in enumerate(obj.params)],
        "optimum_metric": result.best.value,
        "reference_metric": ref.value if ref else None,
        "relative_gain": result.relative_gain,
        "per_scenario": {s: {"reference": ref.per_scenario[s] if ref else None,
                             "optimum": result.best.per_scenario[s]} for s in obj.scenario_labels},
        "evaluations": len(obj.evaluations),
        "runs_started": obj.runs_started,
        "runs_failed": obj.runs_failed,
        "converged": result.optim.converged,
        "wall_s": result.cpu.wall_s,
        "cpu_utilisation": result.cpu.utilisation,
    }


def format_result(result: TuneResult) -> str:
    """A readable table of the result."""
    d = result_dict(result)
    lines = [f"minimise {d['metric']} (mean over {len(d['scenarios'])} scenario(s) x {len(d['seeds'])} "
             f"seed(s)): {', '.join(Path(s).name for s in d['scenarios'])}", ""]
    rows = [["parameter", "lower", "upper", "reference", "optimum"]]
    rows += [[p["name"], _num(p["lower"]), _num(p["upper"]), _num(p["reference"]), _num(p["optimum"])]
             for p in d["params"]]
    rows.append([d["metric"], "", "", _num(d["reference_metric"]), _num(d["optimum_metric"])])
    rows += [[f"  {s}", "", "", _num(v["reference"]), _num(v["optimum"])]
             for s, v in d["per_scenario"].items()]
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                               for i, (c, w) in enumerate(zip(r, widths, strict=True))))
    gain = d["relative_gain"]
    lines += ["", f"relative gain over the reference: {gain:.1%}" if gain is not None else
              "relative gain: - (no reference value)",
              f"{d['evaluations']} points evaluated ({d['runs_started']} runs started, "
              f"{d['runs_failed']} failed), "
              f"{'converged' if d['converged'] else 'stopped by the budget'}; {d['wall_s']:.0f} s, "
              f"{result.cpu.describe()}"]
    return "\n".join(lines)


def tune_command(args: argparse.Namespace) -> int:
    """`auvsim tune`."""
    jobs = args.jobs or available_cores()
    if jobs < 1:
        raise ConfigError("--jobs", f"must be >= 1 (got {jobs})")
    params = [parse_param(p) for p in args.param]
    out = args.out or Path("runs") / f"tune-{args.mission.stem}"
    result = tune([args.mission, *args.scenario], params, out=out, n_seeds=args.seeds,
                  base_overrides=args.overrides, metric=args.metric, budget=args.budget, jobs=jobs,
                  transport=args.transport, band_m=args.band)
    if args.json:
        print(json.dumps(result_dict(result), indent=2))
    else:
        print(format_result(result))
    (out / "tune.json").write_text(json.dumps(result_dict(result), indent=2))
    return 0
