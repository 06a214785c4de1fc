"""Figures of a sweep summary (matplotlib, Agg): lines with confidence bands, and heatmaps.

Both read summary rows (`results.summarize`): a coordinate value per parameter column and
`<metric>.mean` / `<metric>.ci95` per metric. Units are on every axis; angles are shown in degrees
(metrics in radians are converted); a third parameter makes one panel per value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auvform.analysis.metrics import MetricKey
from auvform.experiments.results import Metric
from auvform.recording.style import PALETTE

_METRIC_NAMES = {
    MetricKey.RMS_POSITION_ERROR_M: "RMS position error (m)",
    MetricKey.MAX_POSITION_ERROR_M: "max position error (m)",
    MetricKey.FINAL_POSITION_ERROR_M: "final position error (m)",
    MetricKey.RMS_RANGE_ERROR_M: "RMS range error (m)",
    MetricKey.RMS_BEARING_ERROR_RAD: "RMS bearing error (deg)",
    MetricKey.SETTLING_TIME_S: "settling time (s)",
    MetricKey.OVERSHOOT_M: "overshoot (m)",
    MetricKey.MIN_SEPARATION_M: "minimum separation (m)",
    MetricKey.CONTROL_EFFORT: "control effort (integral of r_ref² + du_ref/dt²)",
    MetricKey.PACKET_DELIVERY_RATIO: "packet delivery ratio",
    MetricKey.MEAN_AGE_OF_INFORMATION_S: "mean age of information (s)",
    # the run items of `results.RUN_ITEMS` (packet_delivery_ratio above)
    "nav_rms_error_m": "RMS navigation error (m), mean of vehicles",
    "nav_error_per_distance": "final navigation error per distance travelled",
    "believed_rms_position_error_m": "believed RMS position error (m), mean of followers",
    "leader_rms_cross_track_error_m": "leader RMS cross-track error (m)",
    "frames_transmitted": "frames transmitted",
    "frames_delivered": "frames delivered",
    "frames_dropped": "frames dropped",
    "duration_s": "simulated time (s)",
    "wall_s": "wall time (s)",
}
_COLUMN_NAMES = {
    "channel.tdma.cycle_s": "TDMA cycle (s)",
    "channel.loss.p": "Bernoulli loss probability",
    "channel.jitter_s": "jitter (s)",
    "vehicles.role=follower.controller.kv": "Kv",
    "vehicles.role=follower.controller.kw": "Kw",
    "vehicles.role=follower.controller.horizon_s": "controller horizon (s)",
    "vehicles.role=follower.estimator.kind": "estimator",
    "vehicles.role=follower.controller.kind": "controller",
}


def metric_label(metric: Metric) -> str:
    """An axis label for a results column, with its unit: `mean.rms_position_error_m` ->
    "RMS position error (m), mean of followers"."""
    name = _METRIC_NAMES.get(metric.key, metric.key)
    if metric.owner == "mean":
        return f"{name}, mean of followers"
    if metric.owner == "run":
        return f"{name} (whole run)" if "(" not in name else name
    return f"{metric.owner}: {name}"


def metric_scale(metric: Metric) -> float:
    """Factor from stored values to displayed ones (radians are shown in degrees)."""
    return 180.0 / math.pi if metric.in_radians else 1.0


def column_label(column: str, labels: Mapping[str, str] | None = None) -> str:
    """A label for a parameter column: a given one, a known one, or the name with its unit."""
    if labels and column in labels:
        return labels[column]
    if column in _COLUMN_NAMES:
        return _COLUMN_NAMES[column]
    last = column.rsplit(".", 1)[-1]
    for suffix, unit in (("_s", "s"), ("_m", "m"), ("_hz", "Hz")):
        if last.endswith(suffix):
            return f"{last[: -len(suffix)].replace('_', ' ')} ({unit})"
    return last.replace("_", " ")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _levels(rows: Sequence[Mapping[str, Any]], column: str | None) -> list[Any]:
    if column is None:
        return [None]
    values = list(dict.fromkeys(r.get(column) for r in rows))
    if all(_is_number(v) for v in values):
        values.sort()
    return values


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _value(row: Mapping[str, Any], key: str, scale: float) -> float:
    v = row.get(key)
    return float(v) * scale if v is not None and _is_number(v) else math.nan


def lines_figure(rows: Sequence[Mapping[str, Any]], path: Path, *, x: str, metric: Metric,
                 hue: str | None = None, panel: str | None = None, labels: Mapping[str, str] | None = None,
                 title: str = "", log_y: bool = False) -> Path:
    """`metric` against parameter `x` with 95 % confidence bands; one line per `hue` value, one panel
    per `panel` value. A non-numeric `x` is spread evenly with its values as tick labels."""
    plt = _pyplot()
    panels, hues, xs = _levels(rows, panel), _levels(rows, hue), _levels(rows, x)
    numeric_x = all(_is_number(v) for v in xs)
    pos = {v: (float(v) if numeric_x else float(i)) for i, v in enumerate(xs)}
    scale = metric_scale(metric)
    ncols = len(panels) if len(panels) <= 3 else math.ceil(math.sqrt(len(panels)))
    nrows = math.ceil(len(panels) / ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(5.2 * ncols + 1.0, 4.0 * nrows), sharex=numeric_x,
                             sharey=True, squeeze=False, layout="constrained")
    axes = grid.ravel()
    for ax in axes[len(panels):]:
        ax.set_visible(False)
    for ax, pv in zip(axes, panels, strict=False):
        for i, hv in enumerate(hues):
            members = [r for r in rows if (panel is None or r.get(panel) == pv)
                       and (hue is None or r.get(hue) == hv)]
            pts = sorted((pos[r.get(x)], _value(r, f"{metric}.mean", scale),
                          _value(r, f"{metric}.ci95", scale)) for r in members)
            if not pts:
                continue
            px, mean, ci = zip(*pts, strict=True)
            color = PALETTE[i % len(PALETTE)]
            ax.plot(px, mean, "o-", color=color, linewidth=1.5, markersize=4,
                    label=str(hv) if hue is not None else None)
            lo = [m - c if math.isfinite(c) else m for m, c in zip(mean, ci, strict=True)]
            hi = [m + c if math.isfinite(c) else m for m, c in zip(mean, ci, strict=True)]
            ax.fill_between(px, lo, hi, color=color, alpha=0.2, linewidth=0)
        if not numeric_x:
            ax.set_xticks(list(pos.values()), [str(v) for v in xs])
        ax.set_xlabel(column_label(x, labels))
        if panel is not None:
            ax.set_title(f"{column_label(panel, labels)}: {pv}", fontsize=10)
        ax.grid(True, alpha=0.3, which="both")
    if log_y:
        for ax in axes[:len(panels)]:
            _log_axis(ax)
    if nrows > 1 and numeric_x:
        for ax in axes[: len(panels) - ncols]:
            ax.set_xlabel("")  # the bottom row's label serves the column
    for row in grid:
        row[0].set_ylabel(metric_label(metric))
    if hue is not None:
        axes[len(panels) - 1].legend(title=column_label(hue, labels), fontsize=8, title_fontsize=8,
                                     loc="best")
    fig.suptitle(title or lines_title(rows, metric), fontsize=11)
    return _save(fig, path)


def lines_title(rows: Sequence[Mapping[str, Any]], metric: Metric) -> str:
    """What a lines figure draws: a mean and its confidence band over seeds, or single runs."""
    counts = {int(r.get(f"{metric}.n") or 0) for r in rows} - {0}
    if not counts or max(counts) == 1:
        return "One run per point (one seed: no confidence interval)"
    seeds = f"{max(counts)}" if len(counts) == 1 else f"up to {max(counts)}"
    return f"Mean over {seeds} seeds and its 95 % confidence interval"


def _log_axis(ax: Any) -> None:
    # Plain numbers at 1-2-5 steps on a log axis ("0.5", "1", "2", "5", "10") rather than powers of ten.
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    ax.yaxis.set_minor_formatter(NullFormatter())


def heatmap_figure(rows: Sequence[Mapping[str, Any]], path: Path, *, x: str, y: str, metric: Metric,
                   panel: str | None = None, labels: Mapping[str, str] | None = None,
                   title: str = "") -> Path:
    """Mean of `metric` over the grid of parameters `x` (columns) and `y` (rows), one panel per
    `panel` value, each cell annotated with its value."""
    plt = _pyplot()
    import numpy as np

    panels, xs, ys = _levels(rows, panel), _levels(rows, x), _levels(rows, y)
    scale = metric_scale(metric)
    grids = []
    for pv in panels:
        grid = np.full((len(ys), len(xs)), np.nan)
        for r in rows:
            if panel is None or r.get(panel) == pv:
                grid[ys.index(r.get(y)), xs.index(r.get(x))] = _value(r, f"{metric}.mean", scale)
        grids.append(grid)
    finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.zeros(0)
    vmin, vmax = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels) + 1.5, 4.2), squeeze=False,
                             layout="constrained")
    image = None
    for ax, pv, grid in zip(axes[0], panels, grids, strict=True):
        image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", vmin=vmin, vmax=vmax)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                bright = (v - vmin) / (vmax - vmin) > 0.6 if vmax > vmin else False
                ax.text(j, i, f"{v:#.3g}", ha="center", va="center", fontsize=8,
                        color="black" if bright else "white")
        ax.set_xticks(range(len(xs)), [str(v) for v in xs])
        ax.set_yticks(range(len(ys)), [str(v) for v in ys])
        ax.set_xlabel(column_label(x, labels))
        ax.set_ylabel(column_label(y, labels))
        if panel is not None:
            ax.set_title(f"{column_label(panel, labels)}: {pv}", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=axes[0].tolist(), label=metric_label(metric))
    fig.suptitle(title or f"{metric_label(metric)} (mean over seeds)", fontsize=11)
    return _save(fig, path)


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
