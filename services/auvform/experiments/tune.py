"""`auvsim tune`: controller gains that minimise a formation metric, searched by Optuna.

    auvsim tune mission/paper/remus/blended.yaml --scenario mission/paper/remus/curve_yaw_error.yaml \\
        --param controller.kv=0.2:5 --param controller.kw=1:40 --budget 30 --jobs 2 [--sampler cmaes]

The search is an Optuna study over the box of the `--param` bounds. With Optuna's samplers (TPE by
default, or CMA-ES; seeded by `--sampler-seed`) its first trial is the reference point; then trials
are asked in batches that fill `--jobs` (each trial's runs are run together on the chosen backend)
and told their objective. With `--sampler nelder-mead` SciPy's Nelder-Mead walks from the reference
(`experiments.nelder_mead`) and each point it evaluates is added to the study as a finished trial.
The study is stored in `OUT/study.journal` (Optuna's journal file): a repeated call with the same
setup loads it and goes on to `--budget` trials, re-running none (a trial an interrupt cut short is
finished first, from the runs it had already made; Nelder-Mead replays its walk over the stored
trials and goes on where it stopped).

The objective of a candidate point is the metric (default `mean.rms_position_error_m`) averaged over
every scenario (the mission and each `--scenario`) and seed (mission seed + 0..N-1); each of those
runs is a sweep-style run (`auvsim run` subprocess, `OUT/runs/<run id>/`), so evaluations are run in
parallel, cached on disk and reused by a later call with the same `--out`. A failed run or a missing
metric makes the point infinitely bad (the trial is told it failed).

`controller.X` and `estimator.X` are shorthand for every follower's
`vehicles.role=follower.controller.X`; full paths are accepted. The reference is the first scenario's
own value of each parameter (the file's, or the schema default: the paper's Kv = 1, Kw = 10); it is the
first trial (clipped onto the bounds), and the report compares the optimum with it.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.config.loader import load_mission, path_text, resolved_config, split_override
from auvform.errors import AuvsimError, ConfigError, InputError
from auvform.experiments.cli_options import DEFAULT_METRIC, SAMPLERS
from auvform.experiments.execution import execute_runs
from auvform.experiments.grid import format_value, parse_value, safe_run_id, short_names
from auvform.experiments.results import Metric, flatten_metrics, write_csv_atomic
from auvform.experiments.runner import CpuMeter, CpuUsage, RunSpec
from auvform.experiments.sweep import check_backend, prepare_fmus
from auvform.output_paths import check_output_folder
from auvform.progress import ProgressBar

Point = tuple[float, ...]
STUDY_FILE = "study.journal"

_SHORTHAND = ("controller.", "estimator.")
DIGITS = 4
"""Decimals kept of each parameter value (the cache and the run ids use the rounded values)."""
_DEFAULT_METRIC = Metric.parse(DEFAULT_METRIC)


@dataclass(frozen=True)
class TuneParam:
    """A tuned mission field (`path`, as overrides spell it), as the user named it, and its bounds."""

    name: str
    path: str
    lower: float
    upper: float
    log: bool = False
    """Searched on a logarithmic scale (`PATH=LO:HI:log`, positive bounds)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and self.lower < self.upper):
            raise ConfigError(f"--param {self.name}",
                              f"needs finite bounds LO < HI (got {self.lower}:{self.upper})")
        if self.log and not self.lower > 0:
            raise ConfigError(f"--param {self.name}", f"a log scale needs LO > 0 (got {self.lower})")


def parse_param(text: str) -> TuneParam:
    """`controller.kv=0.2:5` -> TuneParam("controller.kv", "vehicles.role=follower.controller.kv", 0.2,
    5.0); a `:log` suffix searches the range on a logarithmic scale."""
    parts, bounds = split_override(text, "--param") if "=" in text else ([], "")
    if ":" not in bounds:
        raise ConfigError("--param", f"expected PATH=LO:HI or PATH=LO:HI:log, got {text!r}")
    name, bounds = path_text(parts), bounds.strip()
    log = bounds.endswith(":log")
    if log:
        bounds = bounds[: -len(":log")]
    lo_text, _, hi_text = bounds.partition(":")
    lo, hi = parse_value(lo_text), parse_value(hi_text)
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi)):
        raise ConfigError(f"--param {name}", f"bounds must be numbers (got {bounds!r})")
    path = f"vehicles.role=follower.{name}" if name.startswith(_SHORTHAND) else name
    return TuneParam(name, path, float(lo), float(hi), log)


def resolved_value(data: Any, path: str) -> float | None:
    """The numeric value at an override path in resolved mission data (`*`: the first item's; a
    selector such as `role=follower`: the first matching item's)."""
    node = data
    for part in path.split("."):
        if isinstance(node, list | tuple):
            if part == "*" or "=" in part:
                field, _, want = part.partition("=")
                items = [x for x in node
                         if part == "*" or (isinstance(x, dict) and str(x.get(field)) == want)]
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
    metric: Metric
    out: Path
    jobs: int | None
    transport: str
    band_m: float | None
    backend: str = "local"
    ray_address: str | None = None
    evaluations: dict[Point, Evaluation] = field(default_factory=dict)
    runs_started: int = 0
    runs_failed: int = 0
    remote_cpu_s: float = 0.0
    """CPU time of runs made by Ray workers (not children of this process)."""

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
                                     band_m=self.band_m, label="tune", backend=self.backend,
                                     ray_address=self.ray_address)
            self.runs_started += execution.started
            self.runs_failed += len(execution.failed)
            self.remote_cpu_s += execution.remote_cpu_s
            if execution.interrupted:
                raise KeyboardInterrupt
            for p in todo:
                per: dict[str, float | None] = {}
                for s, label in enumerate(self._labels):
                    values = [self._metric(execution.finished.get(specs[(p, s, seed)].run_dir))
                              for seed in self.seeds]
                    known = [v for v in values if v is not None]
                    per[label] = math.fsum(known) / len(known) if len(known) == len(values) else None
                ok = [v for v in per.values() if v is not None]
                value = math.fsum(ok) / len(ok) if len(ok) == len(per) else math.inf
                self.evaluations[p] = Evaluation(p, value, per, len(self.seeds) * len(self.scenarios))
        return [self.evaluations[p].value for p in points]

    def _metric(self, record: dict[str, Any] | None) -> float | None:
        if record is None:
            return None
        value = flatten_metrics(record).get(str(self.metric))
        return float(value) if value is not None and math.isfinite(value) else None


@dataclass(frozen=True)
class TuneResult:
    """The outcome of `tune`."""

    objective: TuneObjective
    sampler: str
    trials: int
    """Trials of the stored study (this call's and earlier calls')."""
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
         base_overrides: Sequence[str] = (), metric: Metric = _DEFAULT_METRIC, budget: int = 30,
         jobs: int | None = 1, transport: str = "inproc", band_m: float | None = None,
         sampler: str = "tpe", sampler_seed: int = 0, backend: str = "local",
         ray_address: str | None = None) -> TuneResult:
    """Validate, then run (or resume) the Optuna study up to `budget` trials; pick the best point."""
    if not params:
        raise ConfigError("--param", "give at least one --param PATH=LO:HI")
    if len({p.path for p in params}) != len(params):
        raise ConfigError("--param", "a parameter is given twice")
    if n_seeds < 1:
        raise ConfigError("--seeds", f"must be >= 1 (got {n_seeds})")
    if budget < 1:
        raise ConfigError("--budget", f"must be at least 1 (got {budget})")
    if sampler not in SAMPLERS:
        raise ConfigError("--sampler", f"must be one of {', '.join(SAMPLERS)} (got {sampler!r})")
    first = load_mission(scenarios[0], base_overrides)
    for path in scenarios:
        mission = load_mission(path, base_overrides)
        metric.check([v.id for v in mission.followers])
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
    reference = None
    known = [v for v in ref_values if v is not None]
    if len(known) == len(ref_values):
        reference = tuple(round(min(p.upper, max(p.lower, v)), DIGITS)
                          for p, v in zip(params, known, strict=True))
    seeds = tuple(first.seed + k for k in range(n_seeds))
    objective = TuneObjective(tuple(scenarios), tuple(params), seeds, tuple(base_overrides), metric, out,
                              jobs, transport, band_m, backend, ray_address)
    out.mkdir(parents=True, exist_ok=True)
    if sampler == "nelder-mead":
        sampler_seed = 0  # deterministic: every seed is the same search, one stored study
    with _backend_session(backend, ray_address):
        study = _study(objective, sampler, sampler_seed, reference, out)
        if sampler == "nelder-mead":
            ref_eval = _search_nelder_mead(study, objective, budget, reference)
        else:
            ref_eval = _search(study, objective, budget, _parallel_points(objective, jobs, backend),
                               reference)
    evaluated = [e for e in objective.evaluations.values() if math.isfinite(e.value)]
    if not evaluated:
        raise AuvsimError(f"every evaluated point failed (logs under {out / 'runs'})")
    best = min(evaluated, key=lambda e: e.value)
    result = TuneResult(objective, sampler, _evaluated(study), reference, ref_eval, best,
                        meter.stop(objective.remote_cpu_s))
    write_evaluations(result, out / "evaluations.csv")
    return result


@contextlib.contextmanager
def _backend_session(backend: str, address: str | None) -> Any:
    # One Ray connection for the whole search, not one per batch of trials.
    if backend != "ray":
        yield
        return
    from auvform.cluster import ray_connection

    with ray_connection(address):
        yield


def _parallel_points(objective: TuneObjective, jobs: int | None, backend: str) -> int:
    """Trials per batch: as many as keep `jobs` runs (or the Ray cluster's CPUs) busy, at least 1."""
    slots = jobs
    if slots is None and backend == "ray":
        import ray

        slots = int(ray.cluster_resources().get("CPU", 1))
    runs_per_point = len(objective.scenarios) * len(objective.seeds)
    return max(1, (slots or 1) // runs_per_point)


def _setup_digest(objective: TuneObjective, sampler: str, sampler_seed: int) -> str:
    """What a stored study depends on: a changed setup starts a new study, never resumes a stale one."""
    blob = json.dumps({"scenarios": [p.read_text() for p in objective.scenarios],
                       "params": [(p.path, p.lower, p.upper, p.log) for p in objective.params],
                       "seeds": list(objective.seeds), "overrides": list(objective.base_overrides),
                       "metric": str(objective.metric), "band_m": objective.band_m, "sampler": sampler,
                       "sampler_seed": sampler_seed}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def drop_torn_journal_line(path: Path) -> int:
    """Cut a journal file back to its last complete line; returns the bytes dropped (0: none).

    Optuna's journal is one JSON operation per line, each appended whole; a write cut short (the
    process killed or interrupted mid-write, a full disk) leaves a last line without its newline.
    Optuna skips such a line when reading but appends the next operation right after it, gluing the
    two into one line that is not JSON, and every later read of the study fails. Dropping the torn
    line loses only the operation that never finished (a trial it leaves running is taken over as
    failed on resumption, see `_take_over`). The file is cut under Optuna's own lock, so a line
    another process is appending at that moment is not taken for a torn one.
    """
    from optuna.storages.journal import JournalFileSymlinkLock

    if not path.exists():
        return 0
    lock = JournalFileSymlinkLock(str(path))  # the lock JournalFileBackend takes by default
    lock.acquire()
    try:
        return _cut_to_last_line(path)
    finally:
        lock.release()


def _cut_to_last_line(path: Path) -> int:
    try:
        with path.open("rb+") as f:
            size = f.seek(0, os.SEEK_END)
            if size == 0:
                return 0
            f.seek(size - 1)
            if f.read(1) == b"\n":
                return 0
            # Find the last newline, reading backwards in blocks (a line is small, a journal large).
            end = size
            keep = 0
            while end > 0:
                start = max(0, end - 65536)
                f.seek(start)
                block = f.read(end - start)
                i = block.rfind(b"\n")
                if i >= 0:
                    keep = start + i + 1
                    break
                end = start
            f.truncate(keep)
            f.flush()
            os.fsync(f.fileno())
            return size - keep
    except FileNotFoundError:
        return 0


def _study(objective: TuneObjective, sampler: str, sampler_seed: int, reference: Point | None,
           out: Path) -> Any:
    """The stored study of this setup in `out`, created (reference trial enqueued) or loaded."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dropped = drop_torn_journal_line(out / STUDY_FILE)
    if dropped:
        print(f"auvsim tune: warning: {out / STUDY_FILE}: dropped a torn last line ({dropped} bytes) left "
              "by an interrupted write", file=sys.stderr)
    try:
        storage = JournalStorage(JournalFileBackend(str(out / STUDY_FILE)))
    except (ValueError, KeyError, TypeError) as exc:  # not JSON, not Optuna's format, not an operation
        raise InputError(f"{out / STUDY_FILE}: the stored study is damaged ({exc}): move it away to "
                         "start a new one") from None
    name = f"tune-{_setup_digest(objective, sampler, sampler_seed)}"
    existing = [s.study_name for s in optuna.get_all_study_summaries(storage)]
    # Seeded afresh on each call, offset by the trials already made: a resumed search must not
    # repeat the random start-up points of the first call.
    trials_before = len(optuna.load_study(study_name=name, storage=storage).trials) if name in existing else 0
    seed = sampler_seed + trials_before
    names = [p.name for p in objective.params]
    if sampler == "cmaes":
        chosen: Any = optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    elif sampler == "nelder-mead":
        chosen = optuna.samplers.RandomSampler(seed=seed)  # never asked: the search adds its trials
    else:
        chosen = optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
    study = optuna.create_study(study_name=name, storage=storage, sampler=chosen, direction="minimize",
                                load_if_exists=True)
    if not study.trials and reference is not None and sampler != "nelder-mead":
        study.enqueue_trial(dict(zip(names, reference, strict=True)), user_attrs={"reference": True})
    return study


def _distributions(objective: TuneObjective) -> dict[str, Any]:
    from optuna.distributions import FloatDistribution

    return {p.name: FloatDistribution(p.lower, p.upper, log=p.log) for p in objective.params}


def _point(objective: TuneObjective, params: dict[str, float]) -> Point:
    return tuple(round(float(params[p.name]), DIGITS) for p in objective.params)


def _evaluated(study: Any) -> int:
    """Trials with a value (or a failure) of their own runs: what the budget counts."""
    return sum(t.state.is_finished() and "per_scenario" in t.user_attrs for t in study.trials)


def _take_over(study: Any, objective: TuneObjective) -> Evaluation | None:
    """Earlier calls' trials into `objective.evaluations` (their values, without a run); the
    reference's evaluation if among them."""
    from optuna.trial import TrialState

    dists = _distributions(objective)
    ref_eval = None
    for t in study.trials:  # earlier calls' trials: their values, without a run
        if set(t.params) != set(dists):
            continue
        point = _point(objective, t.params)
        if t.state.is_finished() and "per_scenario" in t.user_attrs:
            value = t.value if t.state == TrialState.COMPLETE else math.inf
            objective.evaluations.setdefault(point, Evaluation(point, value, t.user_attrs["per_scenario"],
                                                               t.user_attrs.get("runs", 0)))
            if t.user_attrs.get("reference"):
                ref_eval = objective.evaluations[point]
        elif t.state == TrialState.RUNNING:
            # Cut short by an interrupt: closed, and its point asked again first (its finished runs
            # are on disk, so only the missing ones run).
            study.tell(t.number, state=TrialState.FAIL)
            study.enqueue_trial(t.params, user_attrs={k: v for k, v in t.user_attrs.items()
                                                      if k == "reference"})
    return ref_eval


def _search(study: Any, objective: TuneObjective, budget: int, batch: int,
            reference: Point | None) -> Evaluation | None:
    """Take over the stored trials, then ask and evaluate batches until `budget` trials have values."""
    from optuna.trial import TrialState

    dists = _distributions(objective)
    ref_eval = _take_over(study, objective)
    progress = ProgressBar("tune", budget, unit="trial", initial=min(budget, _evaluated(study)))
    try:
        while (done := _evaluated(study)) < budget:
            asked = [study.ask(dists) for _ in range(min(batch, budget - done))]
            points = [_point(objective, t.params) for t in asked]
            objective(points)
            for trial, point in zip(asked, points, strict=True):
                e = objective.evaluations[point]
                trial.set_user_attr("per_scenario", e.per_scenario)
                trial.set_user_attr("runs", e.runs)
                if math.isfinite(e.value):
                    study.tell(trial, e.value)
                else:
                    study.tell(trial, state=TrialState.FAIL)
            best = min((e.value for e in objective.evaluations.values()), default=math.inf)
            progress.update(done + len(asked), best=f"{best:.4g}")
    finally:
        progress.close()
    if ref_eval is None and reference is not None:
        ref_eval = objective.evaluations.get(reference)
    return ref_eval


def _search_nelder_mead(study: Any, objective: TuneObjective, budget: int,
                        reference: Point | None) -> Evaluation | None:
    """SciPy's Nelder-Mead from the reference (or the box centre), replayed over the stored trials;
    each new point is added to the study as a finished trial once its runs are done."""
    import optuna
    from optuna.trial import TrialState

    from auvform.experiments.nelder_mead import nelder_mead

    dists = _distributions(objective)
    names = [p.name for p in objective.params]
    ref_eval = _take_over(study, objective)
    progress = ProgressBar("tune", budget, unit="trial", initial=min(budget, _evaluated(study)))

    def evaluate(points: list[Point]) -> list[float]:
        objective(points)
        for point in points:
            e = objective.evaluations[point]
            attrs: dict[str, Any] = {"per_scenario": e.per_scenario, "runs": e.runs}
            if point == reference:
                attrs["reference"] = True
            finite = math.isfinite(e.value)
            study.add_trial(optuna.trial.create_trial(
                params=dict(zip(names, point, strict=True)), distributions=dists,
                value=e.value if finite else None, state=TrialState.COMPLETE if finite else TrialState.FAIL,
                user_attrs=attrs))
        best = min((e.value for e in objective.evaluations.values()), default=math.inf)
        progress.update(min(budget, _evaluated(study)), best=f"{best:.4g}")
        return [objective.evaluations[p].value for p in points]

    params = objective.params
    start = reference or tuple(math.sqrt(p.lower * p.upper) if p.log else (p.lower + p.upper) / 2
                               for p in params)
    try:
        nelder_mead(evaluate, start, [p.lower for p in params], [p.upper for p in params],
                    [p.log for p in params], budget=budget, digits=DIGITS,
                    known={pt: e.value for pt, e in objective.evaluations.items()})
    finally:
        progress.close()
    if ref_eval is None and reference is not None:
        ref_eval = objective.evaluations.get(reference)
    return ref_eval


def write_evaluations(result: TuneResult, path: Path) -> Path:
    """Every evaluated point with its objective and per-scenario metric, in evaluation order."""
    obj = result.objective
    names, metric = [p.name for p in obj.params], str(obj.metric)
    rows = [{**dict(zip(names, e.point, strict=True)), metric: e.value,
             **{f"{s}.{metric}": v for s, v in e.per_scenario.items()}} for e in obj.evaluations.values()]
    header = [*names, metric, *(f"{s}.{metric}" for s in obj.scenario_labels)]
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_csv_atomic(path, header, rows)


def _num(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.4g}"


def result_dict(result: TuneResult) -> dict[str, Any]:
    """The result as JSON-ready data."""
    obj, ref = result.objective, result.reference_eval
    return {
        "metric": str(obj.metric),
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
        "sampler": result.sampler,
        "trials": result.trials,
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
              f"{d['trials']} trials of the stored {d['sampler']} study; {d['wall_s']:.0f} s, "
              f"{result.cpu.describe()}"]
    return "\n".join(lines)


def tune_command(args: argparse.Namespace) -> int:
    """`auvsim tune`."""
    jobs = check_backend(args)
    params = [parse_param(p) for p in args.param]
    out = args.out or Path("runs") / f"tune-{args.mission.stem}"
    check_output_folder(out, "--out")
    metric = Metric.parse(args.metric)
    result = tune([args.mission, *args.scenario], params, out=out, n_seeds=args.seeds,
                  base_overrides=args.overrides, metric=metric, budget=args.budget, jobs=jobs,
                  transport=args.transport, band_m=args.band, sampler=args.sampler,
                  sampler_seed=args.sampler_seed, backend=args.backend, ray_address=args.ray_address)
    if args.json:
        print(json.dumps(result_dict(result), indent=2))
    else:
        print(format_result(result))
    (out / "tune.json").write_text(json.dumps(result_dict(result), indent=2))
    return 0
