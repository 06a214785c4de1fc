"""Sweep throughput, `--backend local` against `--backend ray`, in one invocation.

    python tests/bench/bench_sweep.py [--runs 24] [--repeat 2] [--duration 300]

The sweep is the throughput case of docs/experiments.md: `mission/experiments/lawnmower_remus.yaml`
(a leader and two REMUS 100 followers, 300 s, 10 Hz control) over TDMA cycles and seeds,
`--transport inproc`.
One Ray instance is started on this machine first, with a worker per CPU (its start-up is
reported apart: a cluster is long-lived) and kept for every Ray sweep; then the two backends
alternate, each into a fresh directory, `--repeat` times. It prints runs per minute for each,
their ratio, the load average of the machine before and after (other work on the machine skews
both backends), and checks that both backends wrote the same results (all but `run.wall_s`).
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from auvform.cluster import available_cores
from auvform.experiments.execution import execute_runs
from auvform.experiments.grid import parse_grid_option
from auvform.experiments.results import Metric
from auvform.experiments.sweep import Sweep, finish, plan, prepare_fmus, validate

MISSION = Path(__file__).resolve().parents[2] / "mission" / "experiments" / "lawnmower_remus.yaml"
CYCLES = (1, 2, 4, 8)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "run.wall_s"} for r in csv.DictReader(f)]


def _sweep(mission: Path, runs: int, duration_s: float) -> Sweep:
    seeds = max(1, runs // len(CYCLES))
    return Sweep(mission, (parse_grid_option(f"channel.tdma.cycle_s={','.join(map(str, CYCLES))}"),),
                 n_seeds=seeds, base_overrides=(f"timing.duration_s={duration_s:g}",), name="bench")


def _noop() -> None:
    return None


def warm_up() -> float:
    """Start a worker per CPU of the cluster (Ray starts them on first use); returns the seconds."""
    import ray

    t0 = time.monotonic()
    task = ray.remote(num_cpus=1)(_noop)
    ray.get([task.remote() for _ in range(max(1, int(ray.cluster_resources().get("CPU", 1))))])
    return time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print its table."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mission", type=Path, default=MISSION)
    p.add_argument("--runs", type=int, default=24, help="runs per sweep (a multiple of 4; default 24)")
    p.add_argument("--repeat", type=int, default=1, help="sweeps per backend, alternating (default 1)")
    p.add_argument("--duration", type=float, default=300.0, help="simulated seconds per run (default 300)")
    p.add_argument("--jobs", type=int, default=None, help="local runs at a time (default: the cores)")
    args = p.parse_args(argv)
    jobs = args.jobs or available_cores()
    sweep = _sweep(args.mission, args.runs, args.duration)
    _, base_seed = validate(sweep)
    prepare_fmus([sweep.mission], sweep.base_overrides)
    load0 = os.getloadavg()
    print(f"{available_cores()} cores; {len(CYCLES) * sweep.n_seeds} runs per sweep of {args.mission.name}, "
          f"{args.duration:g} s each, inproc; local --jobs {jobs}; load average before "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}", flush=True)
    from auvform.cluster import ray_connection

    started = time.monotonic()
    rates: dict[str, list[float]] = {"local": [], "ray": []}
    with ray_connection(None), tempfile.TemporaryDirectory(prefix="auvsim-bench-sweep-") as tmp:
        up = time.monotonic() - started
        print(f"Ray instance started in {up:.1f} s, its workers in {warm_up():.1f} s (not counted below)",
              flush=True)
        tables: dict[str, list[dict[str, str]]] = {}
        for k in range(args.repeat):
            for backend in ("local", "ray"):
                out = Path(tmp) / f"{backend}-{k}"
                runs = plan(sweep, base_seed, out)
                t0 = time.monotonic()
                execution = execute_runs([r.spec for r in runs], jobs=jobs if backend == "local" else None,
                                         transport="inproc", label=f"bench {backend}", backend=backend)
                wall = time.monotonic() - t0
                if execution.interrupted:
                    raise KeyboardInterrupt
                if execution.failed:
                    print(f"{backend}: {len(execution.failed)} runs failed", file=sys.stderr)
                    return 1
                finish(sweep, out, runs, execution, metric=Metric.parse("mean.rms_position_error_m"),
                       plots=False)
                tables[backend] = _rows(out / "results.csv")
                rate = len(runs) / wall * 60
                rates[backend].append(rate)
                print(f"  {backend:>5}: {len(runs)} runs in {wall:6.1f} s = {rate:5.1f} runs/min; "
                      f"{execution.cpu.describe() if execution.cpu else ''}", flush=True)
        same = tables["local"] == tables["ray"]
    load1 = os.getloadavg()
    local, ray = statistics.median(rates["local"]), statistics.median(rates["ray"])
    print(f"median: local {local:.1f} runs/min, ray {ray:.1f} runs/min: ray/local = {ray / local:.2f}; "
          f"results {'identical' if same else 'DIFFER'}; load average after "
          f"{load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
