"""Tidy CSV tables of a run: one row per observation, one column per variable."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from auvform.analysis.load import Run
from auvform.analysis.metrics import METRIC_KEYS, MetricKey
from auvform.messages import BatchKind, FormationCommand, MissionEvent


def _write(path: Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def _row_table(out_dir: Path, kind: BatchKind, per_vehicle: Mapping[str, np.ndarray]) -> Path:
    """`<stem>.csv`: rows of one kind of several vehicles in one table, with a first column naming the
    vehicle (`table_key`); codes as their labels."""
    names = list(kind.dtype.names or ())
    convert = [(names.index(n), labels) for n, labels in kind.column_labels().items()]

    def lines() -> Iterable[list[Any]]:
        for vid, rows in per_vehicle.items():
            for values in rows.tolist():
                values = list(values)
                for i, table in convert:
                    values[i] = table.get(values[i], values[i])
                yield [vid, *values]

    return _write(out_dir / f"{kind.stem}.csv", [kind.table_key or "vehicle", *names], lines())


def metric_rows(metrics: dict[str, Any]) -> tuple[list[str], list[list[Any]]]:
    """The per-follower metrics as a tidy table: one row per follower and phase ("all" for the run)."""
    header = ["follower", "phase", "start_s", "end_s", "leader", "l_d", "alpha_d", MetricKey.SETTLING_BAND_M,
              *METRIC_KEYS]
    rows = []
    for fid, m in metrics["followers"].items():
        rows.append([fid, "all", metrics["t_start_s"], metrics["t_end_s"], "", "", "",
                     m[MetricKey.SETTLING_BAND_M], *(m[k] for k in METRIC_KEYS)])
        for p in m["phases"]:
            rows.append([fid, p["index"], p["start_s"], p["end_s"], p["leader"], p["l_d"], p["alpha_d"],
                         p[MetricKey.SETTLING_BAND_M], *(p[k] for k in METRIC_KEYS)])
    return header, [["" if v is None else v for v in row] for row in rows]


def write_tables(run: Run, metrics: dict[str, Any], out_dir: Path) -> list[Path]:
    """The table of every kind of telemetry that has one (truth.csv, controller.csv, modem.csv), then
    mission_events.csv, formation_commands.csv and metrics.csv, then the tables of the kinds a run has
    only sometimes: link.csv on a physical channel; navigation.csv, ranges.csv for runs with modelled
    navigation (`BatchKind.table_with`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tabled = [kind for kind in BatchKind if kind.table_key is not None]
    paths = [
        *(_row_table(out_dir, kind, run.rows(kind)) for kind in tabled if kind.table_with is None),
        _write(out_dir / "mission_events.csv", [f.name for f in fields(MissionEvent)],
               (list(asdict(e).values()) for e in run.mission_events)),
        _write(out_dir / "formation_commands.csv", [f.name for f in fields(FormationCommand)],
               (["" if v is None else v for v in asdict(c).values()] for c in run.formation_commands)),
        _write(out_dir / "metrics.csv", *metric_rows(metrics)),
    ]
    by_stem = {kind.stem: kind for kind in BatchKind}
    paths += [_row_table(out_dir, kind, run.rows(kind)) for kind in tabled
              if kind.table_with is not None and len(run.rows(by_stem[kind.table_with]))]
    return paths


def write_bag_tables(run: Run, metrics: dict[str, Any], out_dir: Path) -> list[Path]:
    """The tables of a ROS 2 bag's analysis: truth.csv (the tracks on the control ticks, NaN where the
    bag has no such quantity), formation_commands.csv, metrics.csv, tracks.csv and gaps.csv."""
    out_dir.mkdir(parents=True, exist_ok=True)
    tracks = metrics["tracks"]
    return [
        _row_table(out_dir, BatchKind.TRUTH, run.truth),
        _write(out_dir / "formation_commands.csv", [f.name for f in fields(FormationCommand)],
               (["" if v is None else v for v in asdict(c).values()] for c in run.formation_commands)),
        _write(out_dir / "metrics.csv", *metric_rows(metrics)),
        _write(out_dir / "tracks.csv", ["vehicle", "topic", "type", "samples", "mean_rate_hz", "first_s",
                                        "last_s", "ticks", "gap_limit_s"],
               ([vid, t["topic"], t["type"], t["samples"], t["mean_rate_hz"], t["first_s"], t["last_s"],
                 t["ticks"], t["gap_limit_s"]] for vid, t in tracks.items())),
        _write(out_dir / "gaps.csv", ["vehicle", "topic", "start_s", "end_s"],
               ([vid, t["topic"], a, b] for vid, t in tracks.items() for a, b in t["gaps"])),
    ]
