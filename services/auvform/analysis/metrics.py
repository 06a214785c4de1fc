"""Formation metrics of a run: pure functions on arrays (no I/O).

Definitions (per follower, over the whole run and over each formation phase):

* position error: horizontal distance from the follower's true position to its true slot; the slot
  comes from the leader's TRUE pose at the same simulation time (interpolated on the follower's time
  stamps) and the formation in force (leader = the one named by the latest formation command).
* range error: |F - L| - l_d (horizontal, signed); bearing error:
  wrap(atan2(yF - yL, xF - xL) - psi_L - alpha_d).
* settling time: time from the start of the interval until the position error stays inside the
  settling band (default 5 % of l_d, or a fixed band); None if it is outside at the end.
* overshoot: the largest excursion of the range error past zero, opposite to its initial sign: how far
  the follower overshoots its formation distance (0 if it never crosses it).
* control effort: integral of r_ref^2 + (du_ref/dt)^2 dt over the follower's commands (r_ref in
  rad/s, du_ref/dt in m/s^2): penalises turning and speed changes; rectangle rule on the ticks.
* packet delivery ratio: frames of its leader delivered to the follower / frames of its leader
  whose fate at the follower the log records (delivered or dropped; frames attributed to an
  interval by their time of transmission). A frame with no recorded fate was still on its way, or
  not yet resolved, when the log ended: it is counted apart (`frames_in_flight`), not as lost, so a
  perfect link reports 1.
* interrupted or truncated runs: every metric is computed over the span all vehicles share (up to
  the earliest end of the vehicles' truth, vehicles recorded as lost aside), and a warning says so.
* mean age of information: time average of t - t_tx of the newest leader frame delivered so far,
  from the first delivery on.
RMS values are over samples (the ticks are uniform).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from auvform.analysis.navigation import (
    BELIEVED_RMS_POSITION_ERROR_M,
    believed_follower_metrics,
    navigation_metrics,
)
from auvform.analysis.path import leader_path_metrics
from auvform.analysis.series import rms
from auvform.formation import Formation, FormationSchedule
from auvform.geometry import slot_position, wrap_angles
from auvform.messages import DropReason, EventKind, ModemEventKind

if TYPE_CHECKING:
    from auvform.analysis.load import Run

DEFAULT_BAND_FRACTION = 0.05
_TIME_TOL = 1e-9


class MetricKey:
    """The keys of a follower's entry in `run_metrics` (and of each of its phases): a public interface
    (`auvsim analyze --json`, metrics.csv, sweep results), spelled here and nowhere else."""

    RMS_POSITION_ERROR_M: Final = "rms_position_error_m"
    MAX_POSITION_ERROR_M: Final = "max_position_error_m"
    FINAL_POSITION_ERROR_M: Final = "final_position_error_m"
    RMS_RANGE_ERROR_M: Final = "rms_range_error_m"
    RMS_BEARING_ERROR_RAD: Final = "rms_bearing_error_rad"
    SETTLING_TIME_S: Final = "settling_time_s"
    OVERSHOOT_M: Final = "overshoot_m"
    MIN_SEPARATION_M: Final = "min_separation_m"
    CONTROL_EFFORT: Final = "control_effort"
    PACKET_DELIVERY_RATIO: Final = "packet_delivery_ratio"
    MEAN_AGE_OF_INFORMATION_S: Final = "mean_age_of_information_s"
    FRAMES_IN_FLIGHT: Final = "frames_in_flight"
    SETTLING_BAND_M: Final = "settling_band_m"
    BELIEVED_RMS_POSITION_ERROR_M: Final = BELIEVED_RMS_POSITION_ERROR_M
    """Of the whole run only (`auvform.analysis.navigation`)."""


METRIC_KEYS = (
    MetricKey.RMS_POSITION_ERROR_M, MetricKey.MAX_POSITION_ERROR_M, MetricKey.FINAL_POSITION_ERROR_M,
    MetricKey.RMS_RANGE_ERROR_M, MetricKey.RMS_BEARING_ERROR_RAD, MetricKey.SETTLING_TIME_S,
    MetricKey.OVERSHOOT_M, MetricKey.MIN_SEPARATION_M, MetricKey.CONTROL_EFFORT,
    MetricKey.PACKET_DELIVERY_RATIO, MetricKey.MEAN_AGE_OF_INFORMATION_S,
)
"""The metrics computed for each follower and each phase (the columns of metrics.csv, in order)."""


@dataclass(frozen=True)
class FormationErrors:
    """Per-sample formation errors of one follower, aligned with its truth rows.

    `valid` marks samples with a formation in force and leader truth around that time; the other
    arrays are NaN where it is False. `segment` is the index of the formation in force (-1: none).
    """

    t: np.ndarray
    valid: np.ndarray
    segment: np.ndarray
    l_d: np.ndarray
    slot_x: np.ndarray
    slot_y: np.ndarray
    slot_z: np.ndarray
    position: np.ndarray
    range: np.ndarray
    bearing: np.ndarray


def covered(tr: np.ndarray, t: np.ndarray, max_gap: float | None = None) -> np.ndarray:
    """Which times `t` sorted row times `tr` cover: inside their span and, with `max_gap`, on a row or
    between two rows at most `max_gap` apart (so nothing is interpolated across a gap)."""
    inside = (t >= tr[0] - _TIME_TOL) & (t <= tr[-1] + _TIME_TOL)
    if max_gap is None or len(tr) < 2:
        return inside
    i = np.clip(np.searchsorted(tr, t), 1, len(tr) - 1)
    on_row = (np.abs(tr[i] - t) <= _TIME_TOL) | (np.abs(tr[i - 1] - t) <= _TIME_TOL)
    return inside & (on_row | (tr[i] - tr[i - 1] <= max_gap + _TIME_TOL))


def interpolate_track(rows: np.ndarray, t: np.ndarray,
                      max_gap: float | None = None) -> tuple[np.ndarray, ...]:
    """x, y, z, psi of TRUTH_DTYPE `rows` at times `t`, and a mask of the times the rows cover
    (`covered`: inside their span, and not inside a gap longer than `max_gap` if given).

    Exact at the rows' own time stamps; the heading is unwrapped before interpolating.
    """
    if len(rows) == 0:
        nan = np.full(len(t), np.nan)
        return nan, nan, nan, nan, np.zeros(len(t), dtype=bool)
    tr = rows["t"]
    inside = covered(tr, t, max_gap)
    return (np.interp(t, tr, rows["x"]), np.interp(t, tr, rows["y"]), np.interp(t, tr, rows["z"]),
            np.interp(t, tr, np.unwrap(rows["psi"])), inside)


def formation_errors(follower: np.ndarray, segments: Sequence[Formation],
                     truth: Mapping[str, np.ndarray], max_gap: float | None = None) -> FormationErrors:
    """Formation errors of a follower's truth rows given its formations over time and every truth
    (leader rows more than `max_gap` apart are a gap: no error is computed inside it)."""
    t = follower["t"]
    n = len(t)
    out = {name: np.full(n, np.nan) for name in ("l_d", "slot_x", "slot_y", "slot_z", "position", "range",
                                                 "bearing")}
    valid = np.zeros(n, dtype=bool)
    starts = np.array([s.t_start for s in segments])
    seg = np.searchsorted(starts, t + _TIME_TOL, side="right") - 1 if len(segments) else np.full(n, -1)
    for j, formation in enumerate(segments):
        m = seg == j
        if not m.any() or formation.leader not in truth:
            continue
        xl, yl, zl, psil, inside = interpolate_track(truth[formation.leader], t[m], max_gap)
        idx = np.flatnonzero(m)[inside]
        xl, yl, zl, psil = xl[inside], yl[inside], zl[inside], psil[inside]
        xf, yf = follower["x"][idx], follower["y"][idx]
        sx, sy, sz = slot_position(xl, yl, zl, psil, formation.l_d, formation.alpha_d, formation.depth_offset)
        out["l_d"][idx] = formation.l_d
        out["slot_x"][idx], out["slot_y"][idx], out["slot_z"][idx] = sx, sy, sz
        out["position"][idx] = np.hypot(xf - sx, yf - sy)
        out["range"][idx] = np.hypot(xf - xl, yf - yl) - formation.l_d
        out["bearing"][idx] = wrap_angles(np.arctan2(yf - yl, xf - xl) - psil - formation.alpha_d)
        valid[idx] = True
    return FormationErrors(t=t, valid=valid, segment=seg, **out)


def settling_time(t: np.ndarray, error: np.ndarray, band: np.ndarray | float, t_start: float) -> float | None:
    """Time from `t_start` after which `error` stays <= `band`; None if it ends outside the band."""
    if len(t) == 0:
        return None
    outside = error > band
    if outside[-1]:
        return None
    after = np.flatnonzero(outside)
    t_settled = t[0] if len(after) == 0 else t[after[-1] + 1]
    return float(t_settled - t_start)


def overshoot(range_error: np.ndarray) -> float | None:
    """Largest excursion of the signed range error past zero, opposite to its initial sign (>= 0)."""
    if len(range_error) == 0:
        return None
    sign = np.sign(range_error[0])
    if sign == 0:
        return 0.0
    return float(max(0.0, np.max(-sign * range_error)))


def control_effort(t: np.ndarray, u_ref: np.ndarray, r_ref: np.ndarray) -> float | None:
    """Sum over ticks of (r_ref^2 + (du_ref/dt)^2) dt; None for fewer than two samples, or when the
    commands are unknown (all NaN, as in tracks read from a ROS 2 bag)."""
    if len(t) < 2 or not (np.isfinite(u_ref).any() or np.isfinite(r_ref).any()):
        return None
    dt = np.diff(t)
    ok = dt > 0
    du = np.diff(u_ref)[ok] / dt[ok]
    return float(np.nansum((np.square(r_ref[:-1][ok]) + np.square(du)) * dt[ok]))


def separation(t: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray,
               others: Sequence[np.ndarray], max_gap: float | None = None) -> np.ndarray:
    """Per sample of a track, the 3D distance to the nearest other vehicle (truth rows) at that time.

    NaN where no other vehicle has truth around that time (inside its span and, with `max_gap`,
    not inside a gap of its rows longer than that).
    """
    nearest = np.full(len(t), np.inf)
    for rows in others:
        if len(rows) == 0:
            continue
        tr = rows["t"]
        inside = covered(tr, t, max_gap)
        d = np.sqrt((x - np.interp(t, tr, rows["x"])) ** 2 + (y - np.interp(t, tr, rows["y"])) ** 2
                    + (z - np.interp(t, tr, rows["z"])) ** 2)
        nearest = np.where(inside, np.minimum(nearest, d), nearest)
    return np.where(np.isinf(nearest), np.nan, nearest)


def _frame_keys(events: np.ndarray) -> set[tuple[int, int, int]]:
    # A frame is (sender, seq, time of transmission in microseconds): seq alone wraps at 2**16.
    return set(zip(events["sender"].tolist(), events["seq"].tolist(),
                   np.rint(events["t_tx"] * 1e6).astype(np.int64).tolist(), strict=True))


def delivery_counts(events: np.ndarray, sender: int, receiver: int, t0: float,
                    t1: float) -> tuple[int, int, int]:
    """(delivered, transmitted, in flight) frames of `sender` transmitted in [t0, t1): delivered to
    `receiver`, sent, and sent with no fate (delivery or drop) recorded at `receiver`."""
    in_window = (events["sender"] == sender) & (events["t_tx"] >= t0) & (events["t_tx"] < t1)
    sent = _frame_keys(events[in_window & (events["kind"] == ModemEventKind.TX)])
    at_receiver = in_window & (events["receiver"] == receiver)
    got = _frame_keys(events[at_receiver & (events["kind"] == ModemEventKind.DELIVERY)])
    dropped = _frame_keys(events[at_receiver & (events["kind"] == ModemEventKind.DROP)])
    return len(got & sent), len(sent), len(sent - got - dropped)


def age_of_information(t_delivery: np.ndarray, t_tx: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """(integral of the age over [t0, t1), time covered) for deliveries sorted by delivery time.

    The age at t is t - (newest t_tx delivered up to t); before the first delivery it is undefined,
    so the covered time starts there.
    """
    if t1 <= t0 or len(t_delivery) == 0:
        return 0.0, 0.0
    newest = np.maximum.accumulate(t_tx)
    i0 = int(np.searchsorted(t_delivery, t0, side="right"))
    i1 = int(np.searchsorted(t_delivery, t1, side="left"))
    if i0 > 0:
        starts = np.concatenate([[t0], t_delivery[i0:i1]])
        bases = np.concatenate([[newest[i0 - 1]], newest[i0:i1]])
    elif i1 > i0:
        starts, bases = t_delivery[i0:i1], newest[i0:i1]
    else:
        return 0.0, 0.0
    ends = np.concatenate([starts[1:], [t1]])
    integral = float(np.sum(((ends - bases) ** 2 - (starts - bases) ** 2) / 2.0))
    return integral, float(t1 - starts[0])


@dataclass(frozen=True)
class LinkEvents:
    """Modem events split by kind, each sorted by time (built once per run)."""

    all: np.ndarray
    deliveries: np.ndarray

    @staticmethod
    def of(events: np.ndarray) -> LinkEvents:
        """Split a run's modem events (any order)."""
        events = events[np.argsort(events["t"], kind="stable")]
        return LinkEvents(all=events, deliveries=events[events["kind"] == ModemEventKind.DELIVERY])


@dataclass(frozen=True)
class LinkStats:
    """Frame counts and age of information of a follower's leader link(s) over an interval."""

    delivered: int = 0
    transmitted: int = 0
    in_flight: int = 0
    """Transmitted frames with no fate recorded at the follower (on their way when the log ended)."""
    age_integral: float = 0.0
    age_covered: float = 0.0

    @property
    def packet_delivery_ratio(self) -> float | None:
        """Delivered / frames whose fate is known; None if there are none."""
        decided = self.transmitted - self.in_flight
        return self.delivered / decided if decided else None

    def __add__(self, other: LinkStats) -> LinkStats:
        return LinkStats(self.delivered + other.delivered, self.transmitted + other.transmitted,
                         self.in_flight + other.in_flight, self.age_integral + other.age_integral,
                         self.age_covered + other.age_covered)


def link_stats(links: LinkEvents, segments: Sequence[Formation], address: Mapping[str, int],
               follower: int, t0: float, t1: float) -> LinkStats:
    """The LinkStats of a follower's leader link(s) in [t0, t1).

    Each formation segment counts the frames of the leader it names.
    """
    total = LinkStats()
    dl = links.deliveries
    for j, f in enumerate(segments):
        s = max(t0, f.t_start)
        e = min(t1, segments[j + 1].t_start if j + 1 < len(segments) else np.inf)
        if e <= s or f.leader not in address:
            continue
        d, n, flying = delivery_counts(links.all, address[f.leader], follower, s, e)
        mine = dl[(dl["sender"] == address[f.leader]) & (dl["receiver"] == follower)]
        i, c = age_of_information(mine["t"], mine["t_tx"], s, e)
        total = total + LinkStats(d, n, flying, i, c)
    return total


def interval_metrics(truth_f: np.ndarray, errors: FormationErrors, band: np.ndarray, nearest: np.ndarray,
                     t0: float, t1: float, last: bool, links: LinkEvents, segments: Sequence[Formation],
                     address: Mapping[str, int], follower_address: int) -> dict[str, float | int | None]:
    """The METRIC_KEYS of one follower over [t0, t1) ([t0, t1] if `last`), and its frames in flight.

    `band` (settling band) and `nearest` (distance to the nearest vehicle) are per truth sample.
    """
    t = truth_f["t"]
    window = (t >= t0 - _TIME_TOL) & ((t < t1 - _TIME_TOL) | (last & (t <= t1 + _TIME_TOL)))
    ok = window & errors.valid
    pos = errors.position[ok]
    stats = link_stats(links, segments, address, follower_address, t0, t1 + (_TIME_TOL if last else 0.0))
    w = np.flatnonzero(window)
    return {
        MetricKey.RMS_POSITION_ERROR_M: rms(pos),
        MetricKey.MAX_POSITION_ERROR_M: float(np.max(pos)) if len(pos) else None,
        MetricKey.FINAL_POSITION_ERROR_M: float(pos[-1]) if len(pos) else None,
        MetricKey.RMS_RANGE_ERROR_M: rms(errors.range[ok]),
        MetricKey.RMS_BEARING_ERROR_RAD: rms(errors.bearing[ok]),
        MetricKey.SETTLING_TIME_S: settling_time(t[ok], pos, band[ok], t0),
        MetricKey.OVERSHOOT_M: overshoot(errors.range[ok]),
        MetricKey.MIN_SEPARATION_M: _nanmin(nearest[w]),
        MetricKey.CONTROL_EFFORT: control_effort(t[w], truth_f["u_ref"][w], truth_f["r_ref"][w]),
        MetricKey.PACKET_DELIVERY_RATIO: stats.packet_delivery_ratio,
        MetricKey.MEAN_AGE_OF_INFORMATION_S: (stats.age_integral / stats.age_covered
                                              if stats.age_covered > 0 else None),
        MetricKey.FRAMES_IN_FLIGHT: stats.in_flight,
    }


def _nanmin(values: np.ndarray) -> float | None:
    values = values[~np.isnan(values)]
    return float(np.min(values)) if len(values) else None


def phase_bounds(schedule: FormationSchedule, t_start: float, t_end: float) -> list[tuple[float, float]]:
    """Formation phases: [t_start, first inflection point), ..., [last inflection point, t_end]."""
    cuts = [t for t in schedule.change_times(after=t_start + _TIME_TOL) if t < t_end - _TIME_TOL]
    edges = [t_start, *cuts, t_end]
    return list(itertools.pairwise(edges))


def _reception_keys(events: np.ndarray) -> set[tuple[int, ...]]:
    # One outcome per (frame, receiver), however many modems logged it.
    return set(zip(events["sender"].tolist(), events["receiver"].tolist(), events["seq"].tolist(),
                   np.rint(events["t_tx"] * 1e6).astype(np.int64).tolist(), events["reason"].tolist(),
                   strict=True))


def _drops_by_reason(events: np.ndarray) -> dict[str, int]:
    counts: dict[str, int] = {}
    for *_, reason in _reception_keys(events[events["kind"] == ModemEventKind.DROP]):
        name = DropReason.labels().get(reason, f"unknown_{reason}")
        counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items()))


@dataclass(frozen=True)
class _RunData:
    """What the per-follower metrics need from a run, decoded once."""

    truth: dict[str, np.ndarray]
    links: LinkEvents
    address: dict[str, int]
    schedule: FormationSchedule
    phases: list[tuple[float, float]]
    t_start: float
    t_end: float
    band_m: float | None
    max_gap: float | None = None

    def band(self, l_d: np.ndarray) -> np.ndarray:
        """The settling band for samples whose formation distance is `l_d` (NaN: no formation)."""
        if self.band_m is not None:
            return np.where(np.isnan(l_d), np.nan, self.band_m)
        return DEFAULT_BAND_FRACTION * l_d

    def follower(self, fid: str, warnings: list[str]) -> tuple[dict[str, Any], LinkStats]:
        """(metrics entry, leader link counts over the whole run) of one follower."""
        segments = self.schedule.segments(fid)
        if fid not in self.truth or len(self.truth[fid]) == 0:
            warnings.append(f"{fid}: no truth recorded")
            empty: dict[str, Any] = {**dict.fromkeys(METRIC_KEYS), MetricKey.FRAMES_IN_FLIGHT: 0,
                                     MetricKey.SETTLING_BAND_M: None, "phases": []}
            return empty, LinkStats()
        if not segments:
            warnings.append(f"{fid}: no formation command: no formation errors")
        warnings.extend(f"{fid}: no truth of its leader {f.leader}"
                        for f in segments if f.leader not in self.truth)
        tf = self.truth[fid]
        errors = formation_errors(tf, segments, self.truth, self.max_gap)
        band = self.band(errors.l_d)
        nearest = separation(tf["t"], tf["x"], tf["y"], tf["z"],
                             [rows for vid, rows in self.truth.items() if vid != fid], self.max_gap)
        common = (tf, errors, band, nearest)
        link = (self.links, segments, self.address, self.address.get(fid, -1))
        valid_band = band[errors.valid]
        entry: dict[str, Any] = {
            **interval_metrics(*common, self.t_start, self.t_end, True, *link),
            MetricKey.SETTLING_BAND_M: float(valid_band[-1]) if len(valid_band) else None, "phases": []}
        for i, (a, b) in enumerate(self.phases):
            f = self.schedule.at(fid, a + _TIME_TOL)
            phase_band = float(self.band(np.array([f.l_d if f else np.nan]))[0])
            entry["phases"].append({
                "index": i, "start_s": a, "end_s": b,
                "leader": f.leader if f else None, "l_d": f.l_d if f else None,
                "alpha_d": f.alpha_d if f else None, "depth_offset": f.depth_offset if f else None,
                "label": f.label if f else "",
                MetricKey.SETTLING_BAND_M: None if math.isnan(phase_band) else phase_band,
                **interval_metrics(*common, a, b, i == len(self.phases) - 1, *link),
            })
        return entry, link_stats(*link, self.t_start, self.t_end + _TIME_TOL)


@dataclass(frozen=True)
class Completeness:
    """Whether a run got to its end, and if not, the span its vehicles' logs share."""

    interrupted: bool
    """The mission service recorded the end as interrupted (Ctrl-C, SIGTERM)."""
    truncated: bool
    """The log itself was not finished."""
    ended_s: float | None
    """Where the recorded mission end says the run got (None: no end recorded)."""
    planned_s: float | None
    """The mission's duration (None: not recorded)."""
    vehicle_ends_s: dict[str, float]
    """Last truth time of each vehicle not recorded as lost."""

    @property
    def complete(self) -> bool:
        """Neither interrupted nor truncated."""
        return not (self.interrupted or self.truncated)

    @property
    def shared_end_s(self) -> float | None:
        """The end of the span every vehicle (lost ones aside) has truth for; None if complete."""
        if self.complete or not self.vehicle_ends_s:
            return None
        return min(self.vehicle_ends_s.values())

    def warning(self) -> str | None:
        """What a reader of the metrics must know (None for a complete run)."""
        if self.complete:
            return None
        if self.interrupted:
            planned = f" of the planned {self.planned_s:g} s" if self.planned_s is not None else ""
            at = f" at t={self.ended_s:g} s" if self.ended_s is not None else ""
            what = f"the run was interrupted{at}{planned}"
        else:
            what = "the log is truncated"
        if self.shared_end_s is None:
            return f"{what}: no vehicle has truth"
        ends = ", ".join(f"{vid} {t:g} s" for vid, t in self.vehicle_ends_s.items())
        return (f"{what}: metrics cover t <= {self.shared_end_s:g} s, the span all vehicles share "
                f"(their logs end at {ends})")


def completeness(run: Run) -> Completeness:
    """Whether `run` is complete, from its recorded mission end, its summary and its truth."""
    ends = [e for e in run.mission_events if e.kind is EventKind.MISSION_END]
    interrupted = bool(ends and ends[-1].interrupted) or bool(run.summary and run.summary.get("interrupted"))
    lost = {e.vehicle for e in run.mission_events if e.kind is EventKind.VEHICLE_LOST}
    vehicle_ends = {vid: float(run.truth[vid]["t"][-1]) for vid in run.ids
                    if vid in run.truth and vid not in lost and len(run.truth[vid])}
    return Completeness(interrupted=interrupted, truncated=run.truncated,
                        ended_s=ends[-1].t if ends else None, planned_s=_planned_duration(run),
                        vehicle_ends_s=vehicle_ends)


def _planned_duration(run: Run) -> float | None:
    if run.info is None or not run.info.config_json:
        return None
    try:
        return float(json.loads(run.info.config_json)["timing"]["duration_s"])
    except (ValueError, KeyError, TypeError):
        return None


def link_quality(run: Run) -> dict[str, Any] | None:
    """Per formation link (leader -> follower, for every leader a follower had): receptions, mean
    SNR and mean SINR in dB, and drops by reason, from the link-quality rows of a physical channel.
    None when the run has none (a statistical channel)."""
    if not run.link:
        return None
    schedule = run.schedule()
    address = {v.id: v.address for v in run.vehicles}
    out: dict[str, Any] = {}
    for fid in dict.fromkeys([*run.follower_ids, *schedule.followers()]):
        if fid not in run.link:
            continue
        rows = run.link[fid]
        for leader in dict.fromkeys(f.leader for f in schedule.segments(fid) if f.leader):
            mine = rows[rows["sender"] == address.get(leader, -1)]
            snr, sinr = mine["snr_db"], mine["sinr_db"]
            drops: dict[str, int] = {}
            for reason in mine["reason"][mine["reason"] != DropReason.NONE].tolist():
                name = DropReason.labels().get(reason, f"unknown_{reason}")
                drops[name] = drops.get(name, 0) + 1
            out[f"{leader}->{fid}"] = {
                "receptions": len(mine),
                "delivered": int((mine["reason"] == DropReason.NONE).sum()),
                "mean_range_m": float(np.mean(mine["range_m"])) if len(mine) else None,
                "mean_snr_db": float(np.nanmean(snr)) if np.isfinite(snr).any() else None,
                "mean_sinr_db": float(np.nanmean(sinr)) if np.isfinite(sinr).any() else None,
                "drops_by_reason": dict(sorted(drops.items())),
            }
    return out


def run_metrics(run: Run, band_m: float | None = None) -> dict[str, Any]:
    """Every metric of a loaded run as a JSON-ready dict (NaN-free; None where undefined).

    `band_m` fixes the settling band in metres; by default it is 5 % of the l_d in force.
    """
    state = completeness(run)
    if state.shared_end_s is not None:
        run = run.until(state.shared_end_s)
    truth = {vid: run.truth[vid] for vid in run.truth}
    events = run.modem_events()
    warnings = list(run.warnings)  # after decoding: decoding may have added some
    if (note := state.warning()) is not None:
        warnings.append(note)
    if not (events["kind"] == ModemEventKind.TX).any():
        warnings.append("no transmissions recorded: packet delivery ratios are null")
    schedule = run.schedule()
    t_start, t_end = run.t_start, run.t_end
    data = _RunData(truth, LinkEvents.of(events), {v.id: v.address for v in run.vehicles}, schedule,
                    phase_bounds(schedule, t_start, t_end), t_start, t_end, band_m, run.max_gap_s)
    quality = link_quality(run)
    followers: dict[str, Any] = {}
    total = LinkStats()
    for fid in dict.fromkeys([*run.follower_ids, *schedule.followers()]):
        followers[fid], stats = data.follower(fid, warnings)
        total = total + stats
    believed = believed_follower_metrics(run)
    for fid, entry in followers.items():
        entry.update(believed.get(fid, {BELIEVED_RMS_POSITION_ERROR_M: None}))
    out = {
        "file": str(run.path),
        "mission": run.info.mission_name if run.info else "",
        "seed": run.info.seed if run.info else None,
        "truncated": run.truncated,
        "interrupted": state.interrupted,
        "planned_duration_s": state.planned_s,
        "t_start_s": t_start,
        "t_end_s": t_end,
        "duration_s": t_end - t_start,
        "vehicles": [{"id": v.id, "address": v.address, "role": v.role, "model": v.model}
                     for v in run.vehicles],
        "settling_band": f"{band_m:g} m" if band_m is not None else f"{DEFAULT_BAND_FRACTION:.0%} of l_d",
        "inflection_points_s": [a for a, _ in data.phases[1:]],
        "packet_delivery_ratio": total.packet_delivery_ratio,
        "frames": {
            "transmitted": len(_frame_keys(events[events["kind"] == ModemEventKind.TX])),
            "delivered": len(_reception_keys(events[events["kind"] == ModemEventKind.DELIVERY])),
            "dropped": len(_reception_keys(events[events["kind"] == ModemEventKind.DROP])),
            "in_flight": total.in_flight,  # on the formation links, as the packet delivery ratio
        },
        "drops_by_reason": _drops_by_reason(events),
        "leader": leader_path_metrics(run),
        "followers": followers,
        "navigation": navigation_metrics(run),
        "warnings": warnings,
    }
    if quality is not None:  # physical channels only: a statistical run's report has no such key
        out["link_quality"] = quality
    return out
