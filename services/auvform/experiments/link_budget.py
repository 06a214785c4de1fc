"""`auvsim link-budget`: the physical channel's budget against range, to size a formation.

For each range: transmission loss, band noise level, SNR, bit error rate and frame error rate of
the project's frame (no fading, no interference), and the propagation delay; `--plot` draws the
probability that a lone frame is delivered (detected and free of bit errors, averaged over the
channel's fading) against range and marks where it falls below 0.5.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from auvform.comms.link import BudgetRow, PhysicalLink
from auvform.comms.params import PHYSICAL_PRESET_NAMES, ChannelParams
from auvform.errors import ConfigError
from auvform.output_paths import check_output_file, staged_file

JSON_KEYS = ("range_m", "tl_db", "nl_db", "snr_db", "ber", "fer", "delay_s")
"""The budget's keys in each `--json` row (then `p_deliver`, the delivery probability)."""
# Without --ranges: search the 0.5 crossing up to this range, then tabulate to past it.
SEARCH_UP_TO_M = 100_000.0
DEFAULT_POINTS = 8


def parse_ranges(text: str) -> list[float]:
    """`R1,R2,...` (metres, each > 0) as floats; ConfigError naming --ranges otherwise."""
    out = []
    for part in text.split(","):
        try:
            value = float(part)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError("--ranges", "expected positive ranges in metres separated by commas "
                              f"(got {text!r})")
        out.append(value)
    return out


def default_ranges(link: PhysicalLink) -> list[float]:
    """Ranges for a table and plot when the user gives none: `DEFAULT_POINTS` round steps to about
    1.5 times the range where the delivery probability falls below 0.5 (to `SEARCH_UP_TO_M`)."""
    half = half_range_m(link, [SEARCH_UP_TO_M])
    top = SEARCH_UP_TO_M if half is None else 1.5 * half
    raw = top / DEFAULT_POINTS
    scale = 10.0 ** math.floor(math.log10(raw))
    step = next(m * scale for m in (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0) if m * scale >= raw)
    return [step * k for k in range(1, DEFAULT_POINTS + 1)]


def resolve_channel(mission: Path | None, preset_name: str | None, overrides: Sequence[str]) -> ChannelParams:
    """The channel of a mission file, or of a named preset with `channel.*` overrides."""
    if (mission is None) == (preset_name is None):
        raise ConfigError("link-budget", "give a mission file or --preset NAME (one of them)")
    if mission is not None:
        from auvform.config.loader import load_mission

        channel = load_mission(mission, overrides).channel
    else:
        from auvform.config.loader import channel_from_data

        channel = channel_from_data({"preset": preset_name}, overrides)
    if channel.propagation is None:
        raise ConfigError("channel.propagation.model", "link-budget needs a physical channel (model: "
                          f"physical, or a preset among {', '.join(PHYSICAL_PRESET_NAMES)})")
    return channel


def half_range_m(link: PhysicalLink, ranges: Sequence[float], points: int = 400) -> float | None:
    """The range (m) where the delivery probability first falls below 0.5, searched between 1 m and
    the largest of `ranges` (None if it stays above)."""
    grid = np.geomspace(1.0, max(ranges), points)
    p = np.array([link.delivery_probability(float(r)) for r in grid])
    below = np.nonzero(p < 0.5)[0]
    if not len(below):
        return None
    i = int(below[0])
    if i == 0:
        return float(grid[0])
    # Linear interpolation between the last point above and the first below.
    r0, r1, p0, p1 = grid[i - 1], grid[i], p[i - 1], p[i]
    return float(r0 + (p0 - 0.5) / (p0 - p1) * (r1 - r0))


def plot_delivery(link: PhysicalLink, ranges: Sequence[float], path: Path, title: str) -> float | None:
    """Delivery probability against range (PNG at `path`); returns the 0.5 range it marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    top = max(ranges)
    grid = np.linspace(min(1.0, min(ranges)), top, 400)
    p = [link.delivery_probability(float(r)) for r in grid]
    half = half_range_m(link, ranges)
    fig, ax = plt.subplots(figsize=(7, 4))
    label = "lone frame" + (" (fading averaged)" if link.rician_k is not None else "")
    ax.plot(grid, p, color="#1f77b4", label=label)
    ax.plot(ranges, [link.delivery_probability(r) for r in ranges], "o", color="#1f77b4",
            label="tabulated ranges")
    if half is not None:
        ax.axvline(half, color="#d62728", linestyle="--", label=f"P = 0.5 at {half:,.0f} m")
        ax.axhline(0.5, color="#7f7f7f", linewidth=0.8)
    ax.set_xlabel("Range (m)")
    ax.set_ylabel("Delivery probability")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(0.0, top)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return half


def _row_json(row: BudgetRow, p_deliver: float) -> dict[str, Any]:
    d = asdict(row)
    return {**{k: d[k] for k in JSON_KEYS}, "p_deliver": p_deliver}


def link_budget_command(args: Any) -> int:
    """The `auvsim link-budget` verb."""
    if args.plot is not None:
        if Path(args.plot).suffix.lower() != ".png":
            raise ConfigError("--plot", f"expected a .png file name (got {args.plot})")
        check_output_file(Path(args.plot), "--plot")
    ranges = parse_ranges(args.ranges) if args.ranges is not None else None
    channel = resolve_channel(args.mission, args.preset, args.overrides)
    link = PhysicalLink(channel)
    if ranges is None:
        ranges = default_ranges(link)
    rows = link.budget(ranges)
    p_deliver = [link.delivery_probability(r.range_m) for r in rows]
    half = half_range_m(link, ranges)
    if args.plot is not None:
        name = args.preset or Path(args.mission).stem
        with staged_file(Path(args.plot), "--plot") as stage:
            plot_delivery(link, ranges, stage, f"Link budget: {name}")
        print(f"auvsim link-budget: wrote {args.plot}", file=sys.stderr)
    if args.json:
        print(json.dumps({"rows": [_row_json(r, p) for r, p in zip(rows, p_deliver, strict=True)],
                          "half_delivery_range_m": half, "searched_up_to_m": max(ranges)}))
        return 0
    prop = channel.propagation
    assert prop is not None
    m = prop.modem
    print(f"{m.modulation.upper()} at {m.carrier_hz / 1000:g} kHz, {m.bandwidth_hz:g} Hz band, "
          f"SL {m.source_level_db:g} dB re 1 uPa at 1 m, {prop.absorption} absorption "
          f"({link.alpha_db_per_m * 1000:.3g} dB/km), spreading {prop.spreading:g}, "
          f"detection threshold {m.detection_threshold_db:g} dB, {link.bits}-bit frame")
    print(f"{'range_m':>10} {'TL_dB':>7} {'NL_dB':>7} {'SNR_dB':>7} {'BER':>10} {'FER':>10} {'delay_s':>8} "
          f"{'P_deliver':>9}")
    for r, p in zip(rows, p_deliver, strict=True):
        print(f"{r.range_m:>10.1f} {r.tl_db:>7.1f} {r.nl_db:>7.1f} {r.snr_db:>7.1f} {r.ber:>10.3g} "
              f"{r.fer:>10.3g} {r.delay_s:>8.3f} {p:>9.3f}")
    where = f"at {half:,.0f} m" if half is not None else f"beyond {max(ranges):,.0f} m"
    print(f"P_deliver falls below 0.5 {where}")
    return 0
