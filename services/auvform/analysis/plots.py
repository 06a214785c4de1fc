"""PNG figures of a run (matplotlib, Agg backend).

Conventions: plan view with East horizontal and North vertical, equal axes, units on every axis,
angles in degrees, one colour per vehicle across all figures, start (circle) and end (square) marked,
inflection points (formation changes) marked on the leader's track and on every time axis.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from auvform.analysis.load import Run
from auvform.analysis.metrics import DEFAULT_BAND_FRACTION, FormationErrors, formation_errors
from auvform.messages import DropReason, ModemEventKind
from auvform.recording.style import vehicle_colors

_DROP_MARKERS: dict[int, str] = {
    DropReason.LOSS: "x", DropReason.BURST: "+", DropReason.COLLISION: "*", DropReason.HALF_DUPLEX: "v",
    DropReason.OUT_OF_RANGE: "s", DropReason.LATE: "D", DropReason.BELOW_THRESHOLD: "1",
    DropReason.BIT_ERRORS: "2", DropReason.INTERFERENCE: "P",
}
# Above this many links the timeline shows only the formation's leader-to-follower links.
_MAX_ALL_LINKS = 12
# The smallest SNR range (dB) the link-quality axis spans: a nearly constant SNR (a formation holding
# its spacing) must look constant, not have its last 0.002 dB of numerical wobble blown up to full
# height.
_MIN_SNR_SPAN_DB = 6.0


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def follower_errors(run: Run) -> dict[str, FormationErrors]:
    """Formation errors of every follower that has truth."""
    schedule = run.schedule()
    truth = {vid: run.truth[vid] for vid in run.truth}
    followers = dict.fromkeys([*run.follower_ids, *schedule.followers()])
    return {fid: formation_errors(truth[fid], schedule.segments(fid), truth, run.max_gap_s)
            for fid in followers if fid in truth}


def plan_view(run: Run, errors: dict[str, FormationErrors], path: Path) -> Path:
    """Tracks of every vehicle and the followers' desired slots, seen from above."""
    plt = _pyplot()
    colors = vehicle_colors(run.ids)
    fig, ax = plt.subplots(figsize=(8, 8))
    for v in run.vehicles:
        rows = run.truth.get(v.id)
        if rows is None or len(rows) == 0:
            continue
        c = colors[v.id]
        ax.plot(rows["y"], rows["x"], color=c, linewidth=1.2, label=f"{v.id} ({v.role})")
        ax.plot(rows["y"][0], rows["x"][0], "o", color=c, markersize=7)
        ax.plot(rows["y"][-1], rows["x"][-1], "s", color=c, markersize=7)
        e = errors.get(v.id)
        if e is not None and e.valid.any():
            # The slot jumps at a formation change: break the line there instead of joining the jump.
            cuts = np.flatnonzero(np.diff(e.segment) != 0) + 1
            sx = np.insert(np.where(e.valid, e.slot_x, np.nan), cuts, np.nan)
            sy = np.insert(np.where(e.valid, e.slot_y, np.nan), cuts, np.nan)
            ax.plot(sy, sx, "--", color=c, linewidth=0.8, alpha=0.7, label=f"{v.id} desired slot")
        if v.id in run.navigation and len(run.navigation[v.id]):
            nav = run.navigation[v.id]
            ax.plot(nav["y"], nav["x"], ":", color=c, linewidth=1.2, label=f"{v.id} believed")
    leader = run.leader_id
    changes = run.schedule().change_times(after=run.t_start)
    if leader is not None and leader in run.truth and changes:
        rows = run.truth[leader]
        xs, ys = np.interp(changes, rows["t"], rows["x"]), np.interp(changes, rows["t"], rows["y"])
        ax.plot(ys, xs, "^", color="black", markersize=9, label="inflection point")
        for i, (x, y, t) in enumerate(zip(xs, ys, changes, strict=True), 1):
            ax.annotate(f"IP{i} (t={t:g} s)", (y, x), textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax.plot([], [], "o", color="grey", label="start")
    ax.plot([], [], "s", color="grey", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    ax.set_title(f"Plan view: {_title(run)}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return _save(fig, path)


def _break_gaps(max_gap: float | None, t: np.ndarray, *series: np.ndarray) -> list[np.ndarray]:
    """`t` and `series` with a NaN inserted wherever rows are more than `max_gap` apart, so that a
    line is not drawn across a gap (tracks from a bag; our own logs have none)."""
    if max_gap is None or len(t) < 2:
        return [t, *series]
    cuts = np.flatnonzero(np.diff(t) > max_gap) + 1
    return [np.insert(np.asarray(a, dtype=float), cuts, np.nan) for a in (t, *series)]


def formation_error(run: Run, errors: dict[str, FormationErrors], path: Path, band_m: float | None) -> Path:
    """Position, range and bearing error of every follower against time."""
    plt = _pyplot()
    colors = vehicle_colors(run.ids)
    fig, (ax_p, ax_r, ax_b) = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for fid, e in errors.items():
        c = colors.get(fid, "grey")
        band = np.full(len(e.t), band_m) if band_m is not None else DEFAULT_BAND_FRACTION * e.l_d
        t, position, band, range_error, bearing = _break_gaps(run.max_gap_s, e.t, e.position, band, e.range,
                                                               np.degrees(e.bearing))
        ax_p.plot(t, position, color=c, label=fid)
        ax_p.plot(t, band, ":", color=c, linewidth=0.8)
        ax_r.plot(t, range_error, color=c, label=fid)
        ax_b.plot(t, bearing, color=c, label=fid)
    ax_p.plot([], [], ":", color="grey", label="settling band")
    for tc in run.schedule().change_times(after=run.t_start):
        for ax in (ax_p, ax_r, ax_b):
            ax.axvline(tc, color="black", linestyle="--", linewidth=0.8, alpha=0.6)
        ax_p.annotate(f"t={tc:g} s", (tc, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12),
                      textcoords="offset points", fontsize=8)
    ax_p.set_ylabel("Position error (m)")
    ax_r.set_ylabel("Range error (m)")
    ax_b.set_ylabel("Bearing error (deg)")
    ax_b.set_xlabel("Time (s)")
    ax_p.set_title(f"Formation error: {_title(run)}")
    for ax in (ax_p, ax_r, ax_b):
        ax.grid(True, alpha=0.3)
    ax_p.legend(fontsize=8, loc="upper right")
    return _save(fig, path)


def navigation_error_plot(run: Run, path: Path) -> Path:
    """Each vehicle's navigation error against time (with its filter's own 1-sigma idea of it, and
    its fixes), and the same against the distance it travelled."""
    from auvform.analysis.navigation import distance_travelled, navigation_error

    plt = _pyplot()
    colors = vehicle_colors(run.ids)
    fig, (ax_t, ax_d) = plt.subplots(2, 1, figsize=(10, 8))
    for vid in run.ids:
        if vid not in run.truth or vid not in run.navigation:
            continue
        truth, nav = run.truth[vid], run.navigation[vid]
        c = colors[vid]
        error = navigation_error(truth, nav)
        ax_t.plot(truth["t"], error, color=c, label=f"{vid} error")
        ax_t.plot(nav["t"], np.sqrt(2.0) * nav["sigma"], "--", color=c, linewidth=0.8, alpha=0.7)
        fixed = nav["fix"] != 0
        ax_t.plot(nav["t"][fixed], np.zeros(int(fixed.sum())), "|", color=c, markersize=8)
        ax_d.plot(distance_travelled(truth), error, color=c, label=vid)
    ax_t.plot([], [], "--", color="grey", label="filter's 1-sigma (horizontal)")
    ax_t.plot([], [], "|", color="grey", label="position fix")
    ax_t.set_xlabel("Time (s)")
    ax_t.set_ylabel("Navigation error (m)")
    ax_t.set_title(f"Navigation error: {_title(run)}")
    ax_d.set_xlabel("Distance travelled (m)")
    ax_d.set_ylabel("Navigation error (m)")
    for ax in (ax_t, ax_d):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)


def _links(run: Run, events: np.ndarray) -> list[tuple[int, int]]:
    """(sender, receiver) address pairs to draw: all of them if few, else the formation's links."""
    received = events[events["kind"] != ModemEventKind.TX]
    seen = sorted(set(zip(received["sender"].tolist(), received["receiver"].tolist(), strict=True)))
    if len(seen) <= _MAX_ALL_LINKS:
        return seen
    address = {v.id: v.address for v in run.vehicles}
    schedule = run.schedule()
    formation = {(address[f.leader], address[fid]) for fid in schedule.followers() if fid in address
                 for f in schedule.segments(fid) if f.leader in address}
    return sorted(formation)


def modem_timeline(run: Run, path: Path) -> Path:
    """Transmissions per sender, deliveries and drops per link, against time (PNG at `path`)."""
    return _save(modem_timeline_figure(run), path)


def perfect_channel(run: Run) -> bool:
    """Whether the run's recorded channel is the perfect one (every frame at the next tick)."""
    import json

    from auvform.comms.params import ChannelParams
    from auvform.config.loader import channel_from_data
    from auvform.errors import ConfigError

    if run.info is None or not run.info.config_json:
        return False
    try:
        channel = channel_from_data(json.loads(run.info.config_json)["channel"])
    except (ValueError, KeyError, TypeError, ConfigError):
        return False
    return channel == ChannelParams.perfect()


def modem_timeline_figure(run: Run) -> Any:
    """The figure of `modem_timeline`."""
    plt = _pyplot()
    colors = vehicle_colors(run.ids)
    name = {v.address: v.id for v in run.vehicles}
    events = run.modem_events()
    links = _links(run, events)
    tx_senders = set(events["sender"][events["kind"] == ModemEventKind.TX].tolist())
    senders = sorted({s for s, _ in links} | tx_senders)
    rows: list[tuple[str, Any]] = [(f"{name.get(s, s)} tx", ("tx", s)) for s in senders]
    rows += [(f"{name.get(s, s)} → {name.get(r, r)}", ("link", s, r)) for s, r in links]
    fig, ax = plt.subplots(figsize=(11, 1.2 + 0.35 * max(len(rows), 1)))
    used_reasons: set[int] = set()
    for y, (_, key) in enumerate(rows):
        if key[0] == "tx":
            tx = events[(events["kind"] == ModemEventKind.TX) & (events["sender"] == key[1])]
            ax.plot(tx["t"], np.full(len(tx), y), "|", color=colors.get(name.get(key[1], ""), "grey"),
                    markersize=10)
            continue
        link = events[(events["sender"] == key[1]) & (events["receiver"] == key[2])]
        got = link[link["kind"] == ModemEventKind.DELIVERY]
        ax.plot(got["t"], np.full(len(got), y), ".", color=colors.get(name.get(key[2], ""), "grey"),
                markersize=5)
        lost = link[link["kind"] == ModemEventKind.DROP]
        for reason in np.unique(lost["reason"]).tolist():
            d = lost[lost["reason"] == reason]
            ax.plot(d["t"], np.full(len(d), y), _DROP_MARKERS.get(reason, "x"), color="black", markersize=6)
            used_reasons.add(reason)
    ax.plot([], [], "|", color="grey", label="transmission (sender's colour)")
    ax.plot([], [], ".", color="grey", label="delivery (receiver's colour)")
    for reason in sorted(used_reasons):
        ax.plot([], [], _DROP_MARKERS.get(reason, "x"), color="black",
                label=f"drop: {DropReason.labels().get(reason, reason)}")
    ax.set_yticks(range(len(rows)), [label for label, _ in rows], fontsize=8)
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.invert_yaxis()
    ax.set_xlabel("Time (s)")
    what = "Link timeline (perfect link: every frame delivered at the next tick)" if perfect_channel(run) \
        else "Acoustic link timeline"
    ax.set_title(f"{what}: {_title(run)}")
    ax.grid(True, axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


def link_quality(run: Run, path: Path) -> Path:
    """SNR (dots, in the follower's colour) and worst SINR (crosses where overlaps lowered it) of
    every reception on the formation links (leader -> follower) over time, the drops in black;
    physical channels only (PNG at `path`)."""
    return _save(link_quality_figure(run), path)


def link_quality_figure(run: Run) -> Any:
    """The figure of `link_quality`: its legend lists only what is drawn, and its SNR axis spans at
    least `_MIN_SNR_SPAN_DB`."""
    plt = _pyplot()
    colors = vehicle_colors(run.ids)
    name = {v.address: v.id for v in run.vehicles}
    fig, ax = plt.subplots(figsize=(11, 4.5))
    address = {v.id: v.address for v in run.vehicles}
    schedule = run.schedule()
    links = sorted({(address[f.leader], address[fid]) for fid in schedule.followers()
                    if fid in address and fid in run.link
                    for f in schedule.segments(fid) if f.leader in address})
    drawn: list[np.ndarray] = []
    dropped = overlapped = False
    for s, r in links:
        rows = run.link[name[r]]
        rows = rows[rows["sender"] == s]
        color = colors.get(name[r], "grey")
        ok = rows["reason"] == DropReason.NONE
        ax.plot(rows["t"][ok], rows["snr_db"][ok], ".", color=color, markersize=4,
                label=f"{name.get(s, s)} → {name[r]}")
        if (~ok).any():
            ax.plot(rows["t"][~ok], rows["snr_db"][~ok], ".", color="black", markersize=4)
            dropped = True
        hit = np.isfinite(rows["sinr_db"]) & (rows["sinr_db"] < rows["snr_db"] - 0.1)
        if hit.any():
            ax.plot(rows["t"][hit], rows["sinr_db"][hit], "x", color=color, markersize=5)
            overlapped = True
        drawn += [rows["snr_db"], rows["sinr_db"][hit]]
    if dropped:
        ax.plot([], [], ".", color="black", label="dropped (any reason)")
    if overlapped:
        ax.plot([], [], "x", color="grey", label="SINR where overlapped")
    values = np.concatenate(drawn) if drawn else np.zeros(0)
    values = values[np.isfinite(values)]
    if len(values):
        lo, hi = float(values.min()), float(values.max())
        if hi - lo < _MIN_SNR_SPAN_DB:
            mid = (lo + hi) / 2.0
            lo, hi = mid - _MIN_SNR_SPAN_DB / 2.0, mid + _MIN_SNR_SPAN_DB / 2.0
        pad = 0.05 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("SNR / SINR (dB)")
    ax.set_title(f"Link quality on the formation links: {_title(run)}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


def write_plots(run: Run, out_dir: Path, band_m: float | None = None) -> list[Path]:
    """All figures of a run as PNG files in `out_dir` (created if needed); returns their paths
    (link_quality.png only on a physical channel)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    errors = follower_errors(run)
    paths = [
        plan_view(run, errors, out_dir / "plan_view.png"),
        formation_error(run, errors, out_dir / "formation_error.png", band_m),
        modem_timeline(run, out_dir / "modem_timeline.png"),
    ]
    if run.link:
        paths.append(link_quality(run, out_dir / "link_quality.png"))
    if len(run.navigation):
        paths.append(navigation_error_plot(run, out_dir / "navigation_error.png"))
    return paths


def _title(run: Run) -> str:
    return run.info.mission_name if run.info and run.info.mission_name else run.path.name


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    fig.clf()
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
