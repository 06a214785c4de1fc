"""Benchmark: how long `auvsim analyze` takes on a 1-hour, 16-vehicle, 10 Hz log.

Writes a synthetic log with the real writer (a leader on a straight line, 15 followers in line
abreast with a small wobble, modem events of a 4 s TDMA cycle), then times loading and the metrics.
Not a test: run `python tests/bench/analyze_hour.py [--minutes 60] [--vehicles 16]`.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from auvform.analysis.load import load_run
from auvform.analysis.metrics import run_metrics
from auvform.messages import (
    CONTROLLER_DTYPE,
    MODEM_EVENT_DTYPE,
    TRUTH_DTYPE,
    BatchKind,
    FormationCommand,
    ModemEventKind,
)
from auvform.recording.run_log import RunLogWriter, VehicleInfo


def write_log(path: Path, minutes: float, n: int, dt: float = 0.1, batch: int = 200) -> int:
    """A synthetic run log; returns the number of truth rows written."""
    ids = ["leader"] + [f"f{i}" for i in range(1, n)]
    vehicles = [VehicleInfo(id=v, address=i, role="leader" if i == 0 else "follower", model="Remus100")
                for i, v in enumerate(ids)]
    ticks = round(minutes * 60 / dt)
    t_all = np.arange(ticks) * dt
    rng = np.random.default_rng(1)
    with RunLogWriter(path, vehicles, metadata={"mission_name": "bench", "seed": "1"}) as w:
        for i, fid in enumerate(ids[1:], start=1):
            side = 1 if i % 2 else -1
            w.write_formation_command(FormationCommand(t=0.0, follower=fid, l_d=10.0 * ((i + 1) // 2),
                                                       alpha_d=side * math.pi / 2, leader="leader"))
        for start in range(0, ticks, batch):
            t = t_all[start:start + batch]
            for i, vid in enumerate(ids):
                rows = np.zeros(len(t), TRUTH_DTYPE)
                rows["t"] = t
                rows["x"] = 1.5 * t + rng.normal(0, 0.05, len(t))
                lateral = 0.0 if i == 0 else (1 if i % 2 else -1) * 10.0 * ((i + 1) // 2)
                rows["y"] = lateral + rng.normal(0, 0.05, len(t))
                rows["z"] = 10.0
                rows["u"] = 1.5
                rows["u_ref"] = 1.5
                w.write_rows(BatchKind.TRUTH, vid, rows)
                if i:
                    c = np.zeros(len(t), CONTROLLER_DTYPE)
                    c["t"] = t
                    c["leader"] = 0
                    c["mode"] = 2
                    c["l_d"] = 10.0
                    c["u_ref"] = 1.5
                    w.write_rows(BatchKind.CONTROLLER, vid, c)
            # The leader's frames every 4 s, delivered to every follower 0.1 s later.
            tx_times = t[np.isclose(np.mod(t, 4.0), 0.0)]
            for tx in tx_times:
                seq = int(tx / 4.0)
                ev = np.zeros(n, MODEM_EVENT_DTYPE)
                ev[0] = (tx, ModemEventKind.TX, 0, 0, -1, seq, tx, math.nan, 0.04)
                for r in range(1, n):
                    ev[r] = (tx + 0.1, ModemEventKind.DELIVERY, 0, 0, r, seq, tx, 0.1, 0.04)
                w.write_rows(BatchKind.MODEM, "leader", ev[:1])
                for r in range(1, n):
                    w.write_rows(BatchKind.MODEM, ids[r], ev[r:r + 1])
    return ticks * n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--vehicles", type=int, default=16)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.mcap"
        t0 = time.perf_counter()
        rows = write_log(path, args.minutes, args.vehicles)
        t1 = time.perf_counter()
        run = load_run(path)
        _ = {vid: run.truth[vid] for vid in run.ids}
        t2 = time.perf_counter()
        metrics = run_metrics(run)
        t3 = time.perf_counter()
        size = path.stat().st_size / 1e6
    print(f"{args.minutes:g} min, {args.vehicles} vehicles, 10 Hz: {rows} truth rows, {size:.0f} MB; "
          f"writing {t1 - t0:.1f} s, loading {t2 - t1:.1f} s, metrics {t3 - t2:.1f} s "
          f"(analyze = {t3 - t1:.1f} s); {len(metrics['followers'])} followers")


if __name__ == "__main__":
    main()
