"""Command-line options of the experiment verbs (`sweep`, `study`, `tune`).

Kept apart from the implementations so that building the parser imports nothing heavy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

DEFAULT_METRIC = "mean.rms_position_error_m"
SAMPLERS = ("tpe", "cmaes", "nelder-mead")
"""`auvsim tune --sampler`: two of Optuna's, and SciPy's Nelder-Mead run through the same stored study."""


def _sampler_seed(text: str) -> int:
    # numpy's legacy seeding, which Optuna's samplers use, takes 0 .. 2**32 - 1.
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value < 2**32:
        raise argparse.ArgumentTypeError(f"must be a whole number in 0..{2**32 - 1} (got {text!r})")
    return value


def _add_common(p: argparse.ArgumentParser, *, seeds_default: int | None) -> None:
    p.add_argument("--seeds", type=int, default=seeds_default, metavar="N",
                   help="seeds per point: the mission's seed + 0..N-1"
                   + (f" (default {seeds_default})" if seeds_default else " (default: the study file's)"))
    p.add_argument("--jobs", "-j", type=int, default=None, metavar="J",
                   help="runs at a time (default: the number of cores; with --backend ray, as many as "
                   "the cluster's CPUs take)")
    p.add_argument("--transport", choices=("inproc", "zenoh"), default="inproc",
                   help="inproc (default): each run one process, same results as zenoh at a fraction "
                   "of the cost; zenoh: each run its router, recorder, mission service and agents")
    p.add_argument("--band", type=float, default=None, metavar="M",
                   help="settling band in metres for the metrics (default: 5 %% of l_d)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local (default): a pool of subprocesses on this machine; ray: one Ray task per "
                   "run on a Ray cluster (needs the [cluster] extra)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="with --backend ray: the cluster to use, e.g. 10.0.0.1:6379 or auto "
                   "(default: start a Ray instance on this machine)")


def add_sweep_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim sweep`."""
    p.add_argument("mission", type=Path, help="mission file (YAML)")
    p.add_argument("--grid", action="append", default=[], metavar="PATH=V1,V2,...",
                   help="a sweep axis: a mission field and its values, e.g. channel.tdma.cycle_s=1,2,4 "
                   "(repeatable; the grid is the Cartesian product)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a mission field for every run (repeatable)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory (runs/, results.csv, summary.csv, plots); rerun to resume")
    p.add_argument("--metric", default=DEFAULT_METRIC,
                   help=f"results column to plot (default {DEFAULT_METRIC})")
    p.add_argument("--log-y", action="store_true", help="logarithmic metric axis in the line plot")
    _add_common(p, seeds_default=1)


def add_study_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim study`."""
    p.add_argument("study", type=Path,
                   help="study file (YAML), e.g. mission/experiments/link_degradation.yaml")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="output directory (one sweep folder each, study.md, figures/); rerun to resume")
    p.add_argument("--only", action="append", default=[], metavar="SWEEP",
                   help="run only this sweep of the study (repeatable)")
    _add_common(p, seeds_default=None)


def add_tune_arguments(p: argparse.ArgumentParser) -> None:
    """Options of `auvsim tune`."""
    p.add_argument("mission", type=Path, help="mission file (YAML): the first scenario")
    p.add_argument("--param", action="append", default=[], metavar="PATH=LO:HI",
                   help="a parameter to tune and its bounds, e.g. controller.kv=0.2:5, or 0.2:5:log for a "
                   "log scale (controller.* and estimator.* mean every follower's; full paths allowed; "
                   "repeatable)")
    p.add_argument("--scenario", action="append", default=[], type=Path, metavar="OTHER.yaml",
                   help="another mission to evaluate every candidate on (repeatable)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a field in every scenario (repeatable)")
    p.add_argument("--metric", default=DEFAULT_METRIC,
                   help="results column to minimise, averaged over scenarios and seeds "
                   f"(default {DEFAULT_METRIC})")
    p.add_argument("--budget", type=int, default=30, metavar="N",
                   help="trials of the study, the reference point included (default 30)")
    p.add_argument("--sampler", choices=SAMPLERS, default="tpe",
                   help="tpe (default; Optuna's tree-structured Parzen estimator), cmaes (Optuna's "
                   "CMA-ES) or nelder-mead (SciPy's, a local search from the mission's own values)")
    p.add_argument("--sampler-seed", type=_sampler_seed, default=0, metavar="S",
                   help="seed of the sampler (default 0): the same seed gives the same trials "
                   "(nelder-mead is deterministic and has none)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="the stored study and its runs (default runs/tune-<mission>); rerun to resume")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    _add_common(p, seeds_default=1)
