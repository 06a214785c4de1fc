"""`auvsim paper`: the paper's scenarios (section 5) run through the real FMUs and controllers.

Each mission under `mission/paper/` (Unicycle, the paper's ideal vehicle) and `mission/paper/remus/`
(REMUS 100, in a geometry it can fly) is run in-process with a perfect link, and the per-follower
figures are printed: settling time into a 0.05 m band, RMS and peak slot position error, final error.
For the blended path the time of the peak error after settling is printed beside the changeovers.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import dataclass
from pathlib import Path

from auvform.config.loader import load_mission

PAPER_BAND_M = 0.05
PAPER_DIR = Path(__file__).resolve().parents[3] / "mission" / "paper"


@dataclass(frozen=True)
class ScenarioRow:
    """Figures of one follower in one scenario."""

    scenario: str
    vehicle: str
    follower: str
    settling_time_s: float | None
    rms_error_m: float | None
    peak_error_m: float | None
    final_error_m: float | None
    late_peak: str = ""


def scenario_files(vehicle: str, root: Path = PAPER_DIR) -> list[Path]:
    """The mission files of the paper's scenarios for a vehicle model ("Unicycle" or "Remus100")."""
    folder = root if vehicle == "Unicycle" else root / "remus"
    return sorted(folder.glob("*.yaml"))


def run_scenario(path: Path, workdir: Path) -> list[ScenarioRow]:
    """Run one scenario in-process and compute its figures."""
    from auvform.analysis.load import load_run
    from auvform.analysis.metrics import MetricKey, run_metrics
    from auvform.in_process import run_inproc
    from auvform.onboard.factory import make_trajectory

    mission = load_mission(path)
    out = workdir / f"{mission.name}.mcap"
    run_inproc(mission, out, mission_path=path)
    run = load_run(out)
    metrics = run_metrics(run, band_m=PAPER_BAND_M)
    changeovers = getattr(make_trajectory(mission.leader_trajectory), "changeover_times", ())
    inner = [c for c in changeovers if 0.0 < c < mission.timing.duration_s]
    rows = []
    for fid, m in metrics["followers"].items():
        late = ""
        if mission.leader_trajectory.type == "blended":
            peaks = error_peaks(run.truth[fid]["t"], _position_error(run, fid), after_s=5.0)
            late = "; ".join(f"peak {e:.3f} m at t = {t:.1f} s (changeover {_nearest(inner, t):.1f} s)"
                             for t, e in peaks) or "no peaks"
        model = mission.vehicle(fid).model_name
        rows.append(ScenarioRow(mission.name, model, fid, m[MetricKey.SETTLING_TIME_S],
                                m[MetricKey.RMS_POSITION_ERROR_M], m[MetricKey.MAX_POSITION_ERROR_M],
                                m[MetricKey.FINAL_POSITION_ERROR_M], late))
    return rows


def error_peaks(t, error, *, after_s: float, floor_m: float = 0.02, merge_s: float = 5.0):
    """Local maxima of an error series after `after_s`, above `floor_m`, at most one per `merge_s`."""
    import numpy as np

    err = np.nan_to_num(np.asarray(error), nan=0.0)
    inner = (err[1:-1] >= err[:-2]) & (err[1:-1] > err[2:]) & (err[1:-1] > floor_m) & (t[1:-1] > after_s)
    peaks: list[tuple[float, float]] = []
    for i in np.flatnonzero(inner) + 1:
        if peaks and t[i] - peaks[-1][0] < merge_s:
            if err[i] > peaks[-1][1]:
                peaks[-1] = (float(t[i]), float(err[i]))
            continue
        peaks.append((float(t[i]), float(err[i])))
    return peaks


def _nearest(times, t: float) -> float:
    return min(times, key=lambda c: abs(c - t)) if times else float("nan")


def _position_error(run, follower_id: str):
    from auvform.analysis.metrics import formation_errors

    return formation_errors(run.truth[follower_id], run.schedule().segments(follower_id), run.truth).position


def _fmt(value: float | None, spec: str = ".3f") -> str:
    return "never" if value is None else format(value, spec)


def paper_command(args: argparse.Namespace) -> int:
    """Run the paper's scenarios and print the table of figures."""
    vehicles = ["Unicycle", "Remus100"] if args.vehicle == "both" else [args.vehicle]
    rows: list[ScenarioRow] = []
    with tempfile.TemporaryDirectory(prefix="auvsim-paper-") as tmp:
        for vehicle in vehicles:
            for path in scenario_files(vehicle):
                rows.extend(run_scenario(path, Path(tmp)))
    header = ["scenario", "vehicle", "follower", f"settling (s, {PAPER_BAND_M} m band)", "RMS error (m)",
              "peak error (m)", "final error (m)"]
    table = [[r.scenario, r.vehicle, r.follower, _fmt(r.settling_time_s, ".1f"), _fmt(r.rms_error_m),
              _fmt(r.peak_error_m), _fmt(r.final_error_m)] for r in rows]
    if args.markdown:
        print("| " + " | ".join(header) + " |")
        print("|" + "---|" * len(header))
        for line in table:
            print("| " + " | ".join(line) + " |")
    else:
        widths = [max(len(h), *(len(line[i]) for line in table)) for i, h in enumerate(header)]
        print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
        for line in table:
            print("  ".join(c.ljust(w) for c, w in zip(line, widths, strict=True)))
    for r in rows:
        if r.late_peak:
            print(f"{r.scenario} {r.follower}: {r.late_peak}")
    return 0
