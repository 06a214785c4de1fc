"""`auvsim analyze` and the end-of-run summary: metrics as a table or JSON, plots and CSV tables.

Results go to stdout (with --json nothing else does); warnings and the list of files written go to
stderr.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from auvform.analysis.load import Run, load_run
from auvform.analysis.metrics import MetricKey, run_metrics
from auvform.analysis.navigation import NavigationKey
from auvform.analysis.path import LeaderKey
from auvform.errors import ConfigError
from auvform.output_paths import check_output_folder, staged_output
from auvform.recording.encode import json_compatible

_FOLLOWER_COLUMNS = (  # header, metric, format ("deg": radians shown in degrees)
    ("rms_pos(m)", MetricKey.RMS_POSITION_ERROR_M, ".3f"),
    ("max_pos(m)", MetricKey.MAX_POSITION_ERROR_M, ".3f"),
    ("final(m)", MetricKey.FINAL_POSITION_ERROR_M, ".3f"),
    ("rms_range(m)", MetricKey.RMS_RANGE_ERROR_M, ".3f"),
    ("rms_bear(deg)", MetricKey.RMS_BEARING_ERROR_RAD, "deg"),
    ("settle(s)", MetricKey.SETTLING_TIME_S, ".1f"),
    ("overshoot(m)", MetricKey.OVERSHOOT_M, ".3f"),
    ("min_sep(m)", MetricKey.MIN_SEPARATION_M, ".3f"),
    ("effort", MetricKey.CONTROL_EFFORT, ".4g"),
    ("PDR", MetricKey.PACKET_DELIVERY_RATIO, ".3f"),
    ("AoI(s)", MetricKey.MEAN_AGE_OF_INFORMATION_S, ".2f"),
)
_PHASE_COLUMNS = (
    ("rms_pos(m)", MetricKey.RMS_POSITION_ERROR_M, ".3f"),
    ("final(m)", MetricKey.FINAL_POSITION_ERROR_M, ".3f"),
    ("settle(s)", MetricKey.SETTLING_TIME_S, ".1f"),
    ("PDR", MetricKey.PACKET_DELIVERY_RATIO, ".3f"),
    ("AoI(s)", MetricKey.MEAN_AGE_OF_INFORMATION_S, ".2f"),
)
_SUMMARY_KEYS = (MetricKey.FINAL_POSITION_ERROR_M, MetricKey.RMS_POSITION_ERROR_M,
                 MetricKey.PACKET_DELIVERY_RATIO)
"""A follower's metrics in the end-of-run summary (and its JSON)."""
_SUMMARY_PHASE_KEYS = (MetricKey.FINAL_POSITION_ERROR_M, MetricKey.SETTLING_TIME_S)
"""A phase's metrics in the end-of-run summary, after its start_s and end_s."""


def _num(value: float | None, fmt: str = ".3f") -> str:
    return "-" if value is None else format(value, fmt)


def _deg(value: float | None) -> str:
    return "-" if value is None else f"{math.degrees(value):.2f}"


def _cells(entry: dict[str, Any], columns: tuple[tuple[str, str, str], ...]) -> list[str]:
    return [_deg(entry[key]) if fmt == "deg" else _num(entry[key], fmt) for _, key, fmt in columns]


def _pdr_line(metrics: dict[str, Any]) -> str:
    frames = metrics["frames"]
    drops = ", ".join(f"{k} {v}" for k, v in metrics["drops_by_reason"].items()) or "none"
    flying = f", {frames['in_flight']} in flight at the end (not counted)" if frames.get("in_flight") else ""
    return (f"packet delivery ratio {_num(metrics['packet_delivery_ratio'])} on the formation links; "
            f"{frames['transmitted']} frames sent, {frames['delivered']} deliveries, "
            f"{frames['dropped']} drops ({drops}){flying}")


def _columns(rows: list[list[str]]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return ["  ".join(cell.ljust(w) if i < 2 else cell.rjust(w) for i, (cell, w) in enumerate(zip(r, widths,
                                                                                                 strict=True)))
            for r in rows]


def format_table(metrics: dict[str, Any]) -> str:
    """A readable report of run_metrics(): the run, one line per follower, then one per phase."""
    if metrics.get("source") == "ros2_bag":
        lines = [f"{metrics['file']}: ROS 2 bag against mission '{metrics['mission']}', "
                 f"{metrics['duration_s']:g} s of tracks, {len(metrics['vehicles'])} vehicles",
                 *_track_lines(metrics)]
    else:
        lines = [
            f"{metrics['file']}: mission '{metrics['mission']}', seed {metrics['seed']}, "
            f"{metrics['duration_s']:g} s simulated, {len(metrics['vehicles'])} vehicles"
            + (" (TRUNCATED LOG)" if metrics["truncated"] else "")
            + (" (INTERRUPTED)" if metrics.get("interrupted") else ""),
            *(f"incomplete run: {w}" for w in metrics["warnings"]
              if w.startswith(("the run was interrupted", "the log is truncated"))),
            _pdr_line(metrics),
        ]
    leader = metrics.get("leader")
    if leader:
        lines.append(f"leader {leader[LeaderKey.ID]}: cross-track error from its planned path "
                     f"rms {_num(leader[LeaderKey.RMS_CROSS_TRACK_ERROR_M])} m, "
                     f"max {_num(leader[LeaderKey.MAX_CROSS_TRACK_ERROR_M])} m")
    lines += [f"settling band: {metrics['settling_band']}", ""]
    rows = [["follower", "leader", *(head for head, _, _ in _FOLLOWER_COLUMNS)]]
    for fid, m in metrics["followers"].items():
        leader = "/".join(dict.fromkeys(p["leader"] for p in m["phases"] if p["leader"])) or "-"
        rows.append([fid, leader, *_cells(m, _FOLLOWER_COLUMNS)])
    lines += _columns(rows)
    if metrics.get("link_quality"):
        link_rows = [["link", "receptions", "delivered", "range(m)", "SNR(dB)", "SINR(dB)", "drops"]]
        for name, q in metrics["link_quality"].items():
            drops = ", ".join(f"{k} {v}" for k, v in q["drops_by_reason"].items()) or "none"
            link_rows.append([name, str(q["receptions"]), str(q["delivered"]), _num(q["mean_range_m"], ".1f"),
                              _num(q["mean_snr_db"], ".1f"), _num(q["mean_sinr_db"], ".1f"), drops])
        lines += ["", "formation links (physical channel; mean over receptions):", *_columns(link_rows)]
    phase_rows = [["follower", "phase", "from(s)", "to(s)", "leader", "l_d(m)", "alpha_d(deg)",
                   *(head for head, _, _ in _PHASE_COLUMNS)]]
    for fid, m in metrics["followers"].items():
        for p in m["phases"]:
            phase_rows.append([fid, str(p["index"]), f"{p['start_s']:g}", f"{p['end_s']:g}",
                               p["leader"] or "-", _num(p["l_d"], "g"), _deg(p["alpha_d"]),
                               *_cells(p, _PHASE_COLUMNS)])
    if len(phase_rows) > 1:
        lines += ["", "phases (between inflection points):", *_columns(phase_rows)]
    navigation = metrics.get("navigation", {})
    nav = NavigationKey
    if any(m[nav.MODELLED] for m in navigation.values()):
        nav_rows = [["vehicle", "navigation", "rms(m)", "max(m)", "final(m)", "distance(m)", "final/dist",
                     "fixes"]]
        for vid, m in navigation.items():
            per = m[nav.ERROR_PER_DISTANCE]
            nav_rows.append([vid, "modelled" if m[nav.MODELLED] else "perfect", _num(m[nav.RMS_ERROR_M]),
                             _num(m[nav.MAX_ERROR_M]), _num(m[nav.FINAL_ERROR_M]),
                             _num(m[nav.DISTANCE_M], ".1f"), "-" if per is None else f"{100 * per:.3f} %",
                             str(m[nav.FIXES])])
        believed = [[fid, _num(m.get(MetricKey.BELIEVED_RMS_POSITION_ERROR_M)),
                     _num(m[MetricKey.RMS_POSITION_ERROR_M])] for fid, m in metrics["followers"].items()]
        lines += ["", "navigation (believed position against the truth):", *_columns(nav_rows), "",
                  "formation error the followers believed against the true one:",
                  *_columns([["follower", "believed_rms(m)", "true_rms(m)"], *believed])]
    if metrics.get("unavailable"):
        lines += ["", "not computable from a bag:",
                  *(f"  {key}: {why}" for key, why in metrics["unavailable"].items())]
    return "\n".join(lines)


def _track_lines(metrics: dict[str, Any]) -> list[str]:
    """One line per track of a bag: its topic, samples, rate and gaps."""
    lines = []
    for vid, tr in metrics["tracks"].items():
        gaps = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in tr["gaps"]) or "none"
        lines.append(f"  {vid}: {tr['topic']} ({tr['type']}), {tr['samples']} samples at "
                     f"{tr['mean_rate_hz']:.2f} Hz, t={tr['first_s']:.2f}-{tr['last_s']:.2f} s, "
                     f"{tr['ticks']} ticks; gaps over {tr['gap_limit_s']:g} s: {gaps}")
    return lines


def summarize(run: Run) -> dict[str, Any]:
    """The end-of-run summary: per follower final and RMS formation error and PDR, plus the run's."""
    metrics = run_metrics(run)
    return {
        "duration_s": metrics["duration_s"],
        "packet_delivery_ratio": metrics["packet_delivery_ratio"],
        "truncated": metrics["truncated"],
        "missing_telemetry": run.missing_telemetry,
        "settling_band": metrics["settling_band"],
        "followers": {fid: {**{key: m[key] for key in _SUMMARY_KEYS},
                            "phases": [{key: p[key] for key in ("start_s", "end_s", *_SUMMARY_PHASE_KEYS)}
                                       for p in m["phases"]]}
                      for fid, m in metrics["followers"].items()},
        "warnings": metrics["warnings"],
    }


def print_run_summary(path: Path, *, wall_s: float | None = None) -> dict[str, Any]:
    """Load a finished run log and print its summary on stdout (warnings on stderr); returns it."""
    summary = summarize(load_run(path))
    for w in summary["warnings"]:
        print(f"auvsim: warning: {w}", file=sys.stderr)
    speed = ""
    if wall_s:
        speed = f" in {wall_s:.1f} s wall time ({summary['duration_s'] / wall_s:.0f}x real time)"
    print(f"{path}: {summary['duration_s']:g} s simulated{speed}; "
          f"packet delivery ratio {_num(summary['packet_delivery_ratio'])}")
    for fid, m in summary["followers"].items():
        print(f"  {fid}: formation error final {_num(m[MetricKey.FINAL_POSITION_ERROR_M])} m, "
              f"RMS {_num(m[MetricKey.RMS_POSITION_ERROR_M])} m; "
              f"PDR {_num(m[MetricKey.PACKET_DELIVERY_RATIO])}")
        if len(m["phases"]) > 1:  # convergence after each formation change
            for p in m["phases"]:
                settled = p[MetricKey.SETTLING_TIME_S]
                print(f"      {p['start_s']:7.1f}-{p['end_s']:<7.1f} s: "
                      + (f"settled {settled:.1f} s after the change, " if settled is not None
                         else "not settled, ")
                      + f"error at the end {_num(p[MetricKey.FINAL_POSITION_ERROR_M])} m")
    print(f"  (settled: inside {summary['settling_band']})")
    return summary


Output = tuple[str, Path, Callable[[Path], list[Path]]]
"""An output folder of `auvsim analyze`: its flag, the folder, and what writes its files into a folder."""


def analyze_command(path: Path, *, as_json: bool, plots_dir: Path | None, csv_dir: Path | None,
                    band_m: float | None) -> int:
    """`auvsim analyze`: print the metrics (table or JSON), optionally write plots and CSV tables."""
    if band_m is not None and not (math.isfinite(band_m) and band_m > 0):
        raise ConfigError("--band", f"must be a positive number of metres (got {band_m})")
    check_output_folders(plots_dir, csv_dir)
    run = load_run(path)
    metrics = run_metrics(run, band_m)
    outputs: list[Output] = []
    if plots_dir is not None:
        from auvform.analysis.plots import write_plots

        outputs.append(("--plots", Path(plots_dir), lambda stage: write_plots(run, stage, band_m)))
    if csv_dir is not None:
        from auvform.analysis.tables import write_tables

        outputs.append(("--csv", Path(csv_dir), lambda stage: write_tables(run, metrics, stage)))
    report(metrics, as_json=as_json, outputs=outputs)
    return 0


def check_output_folders(plots_dir: Path | None, csv_dir: Path | None) -> None:
    """Refuse `--plots`/`--csv` folders that cannot be written before any work is done."""
    for flag, folder in (("--plots", plots_dir), ("--csv", csv_dir)):
        if folder is not None:
            check_output_folder(Path(folder), flag)


def report(metrics: dict[str, Any], *, as_json: bool, outputs: list[Output]) -> None:
    """Write every output folder, then print the metrics' warnings, the metrics (table or JSON) and
    the files written. A folder gets all its files or none (`staged_output`), and an output that
    fails prints nothing but its error."""
    written: list[Path] = []
    with contextlib.ExitStack() as stack:  # each folder's files appear when every folder is written
        for flag, folder, write in outputs:
            stage = stack.enter_context(staged_output(folder, flag))
            written += [folder / p.name for p in write(stage)]
    for w in metrics["warnings"]:
        print(f"auvsim analyze: warning: {w}", file=sys.stderr)
    print(json.dumps(json_compatible(metrics), indent=2) if as_json else format_table(metrics))
    for p in written:
        print(f"auvsim analyze: wrote {p}", file=sys.stderr)
