"""Load benchmark: 32 agents on this machine, `realtime` at rtf 1, for 10 simulated minutes.

    python tests/bench/load_32.py [--duration S] [--vehicles N] [--channel perfect|psk] [--rtf R]
                                  [--out DIR] [--json FILE]

It writes a mission of N REMUS 100 vehicles (a leader and N-1 followers in line abreast, spread on
both sides), runs it with `auvsim run --realtime` (one OS process per vehicle, a router, the
mission service, the recorder), and reports whether the agents kept their schedule:

- control deadlines missed: ticks that started more than one tick period late (each agent logs
  "N control deadline(s) missed" on stderr);
- late frames: frames that reached a receiver's process after the tick that should have used
  them, delivered anyway ("delivered late", counted by each modem and logged on stderr; a late
  delivery's row in the MCAP looks like any other) or dropped as LATE when more than 2 s stale
  (DropReason.LATE, in the modem events of the MCAP);
- the log's completeness (truth rows per vehicle against the mission's ticks), CPU use (all child
  processes, the launcher's closing summary included) and wall time (start-up and shutdown included).

`--channel perfect` (default) has every vehicle broadcast its pose every tick (10 Hz), each frame
due at the next tick: the most transport load and the tightest deadline. `--channel psk` is the
Micro-Modem PSK rate with TDMA (0.25 s slots), jitter and 5 % loss: a frame is due about 50 ms after
it was sent. This is a benchmark, not a test: the full run takes about 11 minutes; `--duration 30`
is a smoke run.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from auvform.analysis.load import load_run
from auvform.messages import DropReason, ModemEventKind

DT = 0.1  # control period of the generated mission (s)
MISSED = re.compile(r"^\[(\S+)\] (\d+) control deadline\(s\) missed", re.M)
LATE = re.compile(r"^\[(\S+)\] (\d+) frame\(s\) delivered late, (\d+) dropped as late", re.M)


def fleet_mission(n: int, duration_s: float, channel: str) -> dict[str, Any]:
    """A mission of `n` REMUS 100 vehicles: a leader on a straight line, followers abreast of it."""
    leader = {"id": "leader", "role": "leader", "model": "Remus100", "guidance": "los",
              "initial": {"x": 0, "y": 0, "z": 10, "psi": 0, "u": 1.5}}
    vehicles: list[dict[str, Any]] = [leader]
    for i in range(1, n):
        side = 1 if i % 2 else -1
        rank = (i + 1) // 2
        vehicles.append({
            "id": f"f{i}", "role": "follower", "model": "Remus100", "leader": "leader",
            "initial": {"x": -2, "y": side * 10 * rank + 1, "z": 10, "psi": 0, "u": 1.5},
            "formation": {"l_d": 10 * rank, "alpha_d": "pi/2" if side > 0 else "-pi/2"},
            "estimator": {"kind": "paper"},
            "controller": {"kind": "lalpha", "kv": 1, "kw": 10, "horizon_s": 5},
        })
    channels: dict[str, Any] = {
        "perfect": "perfect",
        "psk": {"preset": "micromodem_psk", "tdma": {"slot_s": 0.25, "guard_s": 0.1}, "jitter_s": 0.05,
                "loss": {"model": "bernoulli", "p": 0.05}},
    }
    return {
        "name": f"load-{n}",
        "description": f"{n} vehicles in line abreast for the realtime load benchmark",
        "seed": 1,
        "timing": {"duration_s": duration_s, "control_dt_s": DT},
        "vehicles": vehicles,
        "leader_trajectory": {"type": "line", "start": [0, 0], "heading": 0, "speed": 1.5, "depth": 10},
        "channel": channels[channel],
    }


def summarize(mcap: Path, stderr: str, n_ticks: int, wall_s: float, cpu_s: float) -> dict[str, Any]:
    """The benchmark's figures from the run's log and the agents' stderr."""
    run = load_run(mcap)
    missed = {vid: int(k) for vid, k in MISSED.findall(stderr)}
    late = {vid: (int(a), int(b)) for vid, a, b in LATE.findall(stderr)}
    events = run.modem_events()
    delivered = events[events["kind"] == ModemEventKind.DELIVERY]
    drops = events[events["kind"] == ModemEventKind.DROP]
    reasons, counts = np.unique(drops["reason"], return_counts=True)
    by_reason = {DropReason.labels()[int(r)]: int(c) for r, c in zip(reasons, counts, strict=True)}
    rows = {vid: len(run.truth[vid]) for vid in run.ids if vid in run.truth}
    n = len(run.ids)
    return {
        "vehicles": n,
        "simulated_s": round(n_ticks * DT, 3),
        "wall_s": round(wall_s, 1),
        "cpu_cores_used": round(cpu_s / wall_s, 2),
        "deadline_misses": sum(missed.values()),
        "deadline_miss_rate": sum(missed.values()) / (n * n_ticks),
        "agents_with_misses": len(missed),
        "worst_agent_misses": max(missed.values(), default=0),
        "frames_sent": int((events["kind"] == ModemEventKind.TX).sum()),
        "deliveries": len(delivered),
        "late_deliveries": sum(a for a, _ in late.values()),
        "late_delivery_share": round(sum(a for a, _ in late.values()) / max(len(delivered), 1), 4),
        "late_drops_logged": sum(b for _, b in late.values()),
        "drops_by_reason": by_reason,
        "late_drops_in_mcap": by_reason.get("late", 0),
        "delivery_latency_ms_mean": round(1000 * float(np.mean(delivered["latency"])), 2) if len(delivered)
        else math.nan,
        "truth_rows_min": min(rows.values(), default=0),
        "truth_rows_expected": n_ticks,
        "log_truncated": run.truncated,
        "vehicle_lost_events": sum(1 for e in run.mission_events if e.kind == "vehicle_lost"),
    }


def main() -> int:
    """Run the benchmark and print its figures (and write them as JSON with --json)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 600)")
    p.add_argument("--vehicles", type=int, default=32)
    p.add_argument("--channel", choices=("perfect", "psk"), default="perfect")
    p.add_argument("--rtf", type=float, default=1.0)
    p.add_argument("--out", type=Path, default=None, help="run directory (default: a temporary one)")
    p.add_argument("--json", type=Path, default=None, help="also write the figures to this file")
    args = p.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="auvsim-load-"))
    out.mkdir(parents=True, exist_ok=True)
    mission = out / "mission.yaml"
    plan = fleet_mission(args.vehicles, args.duration, args.channel)
    mission.write_text(yaml.safe_dump(plan, sort_keys=False))
    print(f"{args.vehicles} agents, realtime at rtf {args.rtf:g}, {args.duration:g} s simulated, "
          f"channel {args.channel}: {out}", file=sys.stderr)
    started = time.monotonic()
    res = subprocess.run([sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out / "run"),
                          "--quiet", "--realtime", "--rtf", str(args.rtf)], capture_output=True, text=True)
    wall = time.monotonic() - started
    (out / "stderr.txt").write_text(res.stderr)
    if res.returncode != 0:
        print(res.stderr, file=sys.stderr)
        return res.returncode
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    n_ticks = round(args.duration / DT)
    figures = {"channel": args.channel, "rtf": args.rtf,
               **summarize(out / "run" / "run.mcap", res.stderr, n_ticks, wall, cpu.ru_utime + cpu.ru_stime)}
    text = json.dumps(figures, indent=2)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
