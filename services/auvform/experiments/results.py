"""Sweep results as tables: one row per run (results.csv) and one per grid point (summary.csv).

Metric columns of a run: `<follower>.<metric>` for every metric of `auvsim analyze` and every
follower, `mean.<metric>` the mean over the followers (empty when any follower has no value, e.g.
one that never settled: a mean over the others would flatter the run), and run-level items
`run.<item>` (overall packet delivery ratio, frames, simulated and wall time).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvform.analysis.metrics import METRIC_KEYS, MetricKey
from auvform.analysis.navigation import NavigationKey
from auvform.analysis.path import LeaderKey
from auvform.errors import ConfigError
from auvform.experiments.stats import mean_ci

RUN_ITEMS = ("packet_delivery_ratio", "frames_transmitted", "frames_delivered", "frames_dropped",
             "duration_s", "wall_s", "nav_rms_error_m", "nav_error_per_distance",
             "believed_rms_position_error_m", "leader_rms_cross_track_error_m")
"""Run-level columns (prefixed `run.`)."""


@dataclass(frozen=True)
class Metric:
    """A metric column of the results: `owner` is `mean`, `run` or a follower id, `key` a metric of
    `auvsim analyze` (a run item for `run`). `str()` gives the column name, `<owner>.<key>`, as CSV
    headers, summary keys, JSON and stored tune studies spell it."""

    owner: str
    key: str

    @classmethod
    def parse(cls, text: str, field: str = "--metric") -> Metric:
        """The metric a user named (`--metric`, or the `field` of a study file): ConfigError naming
        `field` unless it can be a results column. Whether a follower owner exists depends on the
        mission: see `check`."""
        owner, _, key = text.rpartition(".")
        if not owner or not (key in RUN_ITEMS if owner == "run" else key in METRIC_KEYS):
            raise _not_a_column(text, field)
        return cls(owner, key)

    def check(self, followers: Sequence[str], field: str = "--metric") -> None:
        """ConfigError naming `field` unless the owner is `mean`, `run` or one of the mission's
        `followers`."""
        if self.owner not in ("mean", "run", *followers):
            raise _not_a_column(str(self), field)

    @property
    def in_radians(self) -> bool:
        """Stored in radians (shown in degrees)."""
        return self.key.endswith("_rad")

    def __str__(self) -> str:
        return f"{self.owner}.{self.key}"


def _not_a_column(text: str, field: str) -> ConfigError:
    return ConfigError(field, f"not a results column (got {text!r}); use mean.<metric>, "
                       f"<follower>.<metric> or run.<item> with a metric among {', '.join(METRIC_KEYS)} "
                       f"and an item among {', '.join(RUN_ITEMS)}")


def flatten_metrics(record: Mapping[str, Any]) -> dict[str, float | None]:
    """The metric columns of one run record (metrics.json)."""
    m = record["metrics"]
    followers = m["followers"]
    out: dict[str, float | None] = {}
    for key in METRIC_KEYS:
        values = [f.get(key) for f in followers.values()]
        out[f"mean.{key}"] = (math.fsum(values) / len(values)
                              if values and all(v is not None for v in values) else None)
    for fid, f in followers.items():
        for key in METRIC_KEYS:
            out[f"{fid}.{key}"] = f.get(key)
    frames = m.get("frames", {})
    run = {"packet_delivery_ratio": m.get("packet_delivery_ratio"),
           "frames_transmitted": frames.get("transmitted"), "frames_delivered": frames.get("delivered"),
           "frames_dropped": frames.get("dropped"), "duration_s": m.get("duration_s"),
           "wall_s": record.get("wall_s"), **_navigation_items(m),
           "leader_rms_cross_track_error_m": (m.get("leader") or {}).get(LeaderKey.RMS_CROSS_TRACK_ERROR_M)}
    out.update({f"run.{k}": run[k] for k in RUN_ITEMS})
    return out


def _mean(values: Sequence[float | None]) -> float | None:
    known = [v for v in values if v is not None]
    return math.fsum(known) / len(known) if values and len(known) == len(values) else None


def _navigation_items(m: Mapping[str, Any]) -> dict[str, float | None]:
    """Run items of navigation: the mean over vehicles of their navigation error and error per
    distance, and the mean over followers of the formation error they believed."""
    nav = m.get("navigation", {})
    believed = [f.get(MetricKey.BELIEVED_RMS_POSITION_ERROR_M) for f in m["followers"].values()]
    return {"nav_rms_error_m": _mean([v.get(NavigationKey.RMS_ERROR_M) for v in nav.values()]),
            "nav_error_per_distance": _mean([v.get(NavigationKey.ERROR_PER_DISTANCE) for v in nav.values()]),
            "believed_rms_position_error_m": _mean(believed)}


def metric_columns(rows: Sequence[Mapping[str, Any]], param_columns: Sequence[str]) -> list[str]:
    """Metric columns in a stable order: means, then followers (first-seen order), then run items."""
    skip = {*param_columns, "seed", "run_id"}
    seen = list(dict.fromkeys(k for r in rows for k in r if k not in skip))
    means = [c for c in seen if c.startswith("mean.")]
    runs = [c for c in seen if c.startswith("run.")]
    return means + [c for c in seen if c not in means and c not in runs] + runs


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


def write_csv_atomic(path: Path, header: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> Path:
    """A CSV of `rows` (dicts) with `header` columns, replaced atomically; empty cells for None."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for r in rows:
        writer.writerow([_cell(r.get(c)) for c in header])
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(buf.getvalue())
    os.replace(tmp, path)
    return path


def summarize(rows: Sequence[Mapping[str, Any]], param_columns: Sequence[str],
              metrics: Sequence[str], level: float = 0.95) -> list[dict[str, Any]]:
    """Per grid point (same parameter values), mean, CI half-width and count of each metric.

    Columns: the parameters, `runs` (seeds finished), and `<metric>.mean`, `<metric>.ci95`,
    `<metric>.n` (runs with a value). Points keep the order of their first row.
    """
    groups: dict[tuple, list[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(tuple(_hashable(r.get(c)) for c in param_columns), []).append(r)
    out = []
    for members in groups.values():
        entry: dict[str, Any] = {c: members[0].get(c) for c in param_columns}
        entry["runs"] = len(members)
        for m in metrics:
            ci = mean_ci([_number(r.get(m)) for r in members], level)
            entry[f"{m}.mean"], entry[f"{m}.ci95"], entry[f"{m}.n"] = ci.mean, ci.half_width, ci.n
        out.append(entry)
    return out


def summary_columns(param_columns: Sequence[str], metrics: Sequence[str]) -> list[str]:
    """Header of summary.csv."""
    return [*param_columns, "runs", *(f"{m}.{s}" for m in metrics for s in ("mean", "ci95", "n"))]


def _hashable(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or value is None or value == "":
        return None
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
