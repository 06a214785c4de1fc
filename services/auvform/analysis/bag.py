"""The formation metrics of a ROS 2 bag: tracks aligned on the mission's control ticks, then the same
metric functions as for our own logs (`auvform.analysis.metrics`).

The mission says who is who (ids, roles, leaders, formations, inflection points); each vehicle's
pose comes from one topic of the bag (`auvform.ros.bags`). docs/bags.md describes the method:

* time: a sample's time is its header stamp (its log time where the stamp is missing: zero in a
  topic stamped by the wall clock, or in one with no stamp at all); the mission's t = 0 is the
  earliest sample of the named tracks.
* alignment: every track is interpolated linearly (the heading unwrapped first) onto the common
  grid t = k * control_dt_s, on the grid ticks inside its own span; nothing is extrapolated, so a
  vehicle that starts late has no rows before its first sample.
* gaps: two successive samples of a track further apart than its gap limit (`--max-gap`, by default
  the larger of GAP_S and GAP_PERIODS times the track's median sample interval) are a gap: the ticks
  strictly between them are dropped (no row), so no formation error, range, bearing or separation
  is computed across it; each gap is reported.
* inflection points fire at the same ticks as in a simulation for time triggers; a place trigger
  fires at the first tick the leader's track is inside its radius.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auvform.analysis.load import Run
from auvform.analysis.metrics import MetricKey, run_metrics
from auvform.config.schema import Mission
from auvform.coordination.plan import MissionPlan
from auvform.errors import ConfigError
from auvform.formation import FormationSchedule
from auvform.messages import MODEM_EVENT_DTYPE, TRUTH_DTYPE, FormationCommand, ModemEventKind
from auvform.recording.run_log import VehicleInfo
from auvform.ros.bags import (
    CLOCK,
    POSE_STAMPED,
    TRACK_FIELDS,
    Origin,
    TopicMessages,
    Track,
    decode_fields,
    in_simulation_time,
    missing_topic,
    read_topics,
    tracks_from_topics,
)
from auvform.ros.conventions import CLOCK_TOPIC, topics_for

GAP_S = 2.0
"""Samples of a track further apart than this (and than GAP_PERIODS sample intervals) are a gap."""
GAP_PERIODS = 5.0
_ANGLES = ("phi", "theta", "psi")

UNAVAILABLE = {
    MetricKey.CONTROL_EFFORT: "the bag has no autopilot commands (u_ref, r_ref)",
    MetricKey.PACKET_DELIVERY_RATIO: "the bag has no acoustic modem events (frames sent and delivered)",
    MetricKey.MEAN_AGE_OF_INFORMATION_S: "the bag has no leader-pose topics (the poses each follower's "
                                         "modem delivered, stamped with their send times)",
    MetricKey.BELIEVED_RMS_POSITION_ERROR_M: "the bag has no controller estimates of the leader",
    "navigation": "a bag's track is the only pose it holds: there is no truth to compare it with",
}
"""The metrics of our own logs that a bag cannot give, and why (the report prints one line each)."""


@dataclass(frozen=True)
class Gap:
    """A stretch of a track without samples, longer than its gap limit (mission time, s)."""

    start_s: float
    end_s: float
    dropped_ticks: int


@dataclass(frozen=True)
class AlignedTrack:
    """A track on the mission's control ticks: TRUTH_DTYPE rows (NaN where the bag has no such
    quantity), and what alignment did."""

    rows: np.ndarray
    samples: int
    gap_limit_s: float
    gaps: tuple[Gap, ...]


def gap_limit(t: np.ndarray, max_gap_s: float | None = None) -> float:
    """The gap limit of a track with sample times `t` (s): `max_gap_s` if given, else the larger of
    GAP_S and GAP_PERIODS median sample intervals."""
    if max_gap_s is not None:
        return max_gap_s
    median = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    return max(GAP_S, GAP_PERIODS * median)


def align(t: np.ndarray, values: Mapping[str, np.ndarray], dt: float, limit: float) -> AlignedTrack:
    """Interpolate samples at sorted, distinct times `t` (s) onto the ticks k * dt inside their span,
    dropping the ticks strictly inside gaps longer than `limit` (pure; module docstring)."""
    tol = 1e-9
    k0, k1 = math.ceil(t[0] / dt - tol), math.floor(t[-1] / dt + tol)
    grid = np.arange(k0, k1 + 1) * dt
    steps = np.diff(t)
    wide = np.flatnonzero(steps > limit)
    keep = np.ones(len(grid), dtype=bool)
    gaps = []
    for i in wide:
        inside = (grid > t[i] + tol) & (grid < t[i + 1] - tol)
        keep &= ~inside
        gaps.append(Gap(float(t[i]), float(t[i + 1]), int(inside.sum())))
    grid = grid[keep]
    rows = np.full(len(grid), np.nan, dtype=TRUTH_DTYPE)
    rows["t"] = grid
    for name in TRACK_FIELDS:
        v = values[name]
        if name in _ANGLES:
            finite = np.isfinite(v)
            v = np.where(finite, np.unwrap(np.where(finite, v, 0.0)), np.nan)
        rows[name] = np.interp(grid, t, v)
    return AlignedTrack(rows, len(t), limit, tuple(gaps))


def formation_commands(mission: Mission, leader: np.ndarray | None, n_ticks: int) -> list[FormationCommand]:
    """The formation commands of `mission` over ticks 0..n_ticks, place triggers fired by the
    leader's aligned rows (`MissionPlan`, as a simulation drives it)."""
    plan = MissionPlan(mission)
    dt = plan.dt
    position: dict[int, tuple[float, float]] = {}
    if leader is not None and len(leader):
        ticks = np.rint(leader["t"] / dt).astype(np.int64).tolist()
        position = dict(zip(ticks, zip(leader["x"].tolist(), leader["y"].tolist(), strict=True), strict=True))
    commands = plan.initial_commands() + plan.due(0, position.get(0))
    tick = 1
    while tick <= n_ticks:
        if not plan.place_triggers_pending:
            nxt = plan.next_time_trigger_tick(tick - 1)
            if nxt is None or nxt > n_ticks:
                break
            tick = nxt
        commands += plan.due(tick, position.get(tick))
        tick += 1
    return commands


def read_bag_topics(path: Path, topics: list[str],
                    optional: list[str] | None = None) -> dict[str, TopicMessages]:
    """The raw messages of `topics`: from one finished .mcap file (alone, or the one file of a rosbag2
    folder) with our fast chunk reader (`auvform.recording.log_reader`, several times faster than
    rosbags' reader on long bags), from anything else (.db3, several files, rosbag2's message
    compression, or an MCAP file that reader cannot fully take: unindexed, lz4 chunks, damage) with
    rosbags. Of `optional`, the topics the bag has."""
    optional = optional or []
    single = path if path.is_file() and path.suffix == ".mcap" else _single_mcap_of_folder(path)
    if single is not None:
        fast = _read_mcap_topics(single, topics, optional)
        if fast is not None:
            return fast
    return read_topics(path, topics, optional)


def _single_mcap_of_folder(path: Path) -> Path | None:
    """The storage file of a rosbag2 folder that holds one MCAP file without rosbag2's own
    compression (what `ros2 bag record` writes by default), else None."""
    import yaml

    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        files = info["relative_file_paths"]
        plain = not info.get("compression_mode") and not info.get("compression_format")
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None
    if info.get("storage_identifier") != "mcap" or not plain or len(files) != 1:
        return None
    single = path / str(files[0])
    return single if single.is_file() and single.suffix == ".mcap" else None


def _read_mcap_topics(path: Path, topics: list[str],
                      optional: Sequence[str] = ()) -> dict[str, TopicMessages] | None:
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    from auvform.recording.log_reader import read_log

    wanted = {*topics, *optional}
    contents = read_log(path, lambda channel, schema: channel.topic in wanted, log_times=True)
    if not contents.footer or contents.problems:
        return None
    try:
        with open(path, "rb") as f:
            summary = SeekingReader(f).get_summary()
    except (McapError, OSError, ValueError):
        return None
    if summary is None or summary.statistics is None:
        return None
    counts = summary.statistics.channel_message_counts
    available = {c.topic: contents.schemas[c.schema_id].name if c.schema_id in contents.schemas else ""
                 for c in contents.channels.values()}
    for topic in topics:
        if topic not in available:
            raise missing_topic(path, topic, available)
    topics = list(dict.fromkeys([*topics, *(t for t in optional if t in available)]))
    by_topic: dict[str, tuple[str, list[int], list[bytes]]] = {}
    for cid, payloads in contents.messages.items():
        if len(payloads) != counts.get(cid, -1):
            return None  # messages outside chunks, or chunks it could not read: let rosbags read it
        channel = contents.channels[cid]
        msgtype, times, data = by_topic.setdefault(channel.topic, (available[channel.topic], [], []))
        times.extend(contents.log_times[cid])
        data.extend(payloads)
    out = {}
    for topic in topics:
        msgtype, times, data = by_topic.get(topic, (available[topic], [], []))
        log_ns = np.array(times, dtype=np.int64)
        order = np.argsort(log_ns, kind="stable")
        out[topic] = TopicMessages(topic, msgtype, log_ns[order], [data[i] for i in order])
    return out


def read_bag_tracks(path: Path, tracks: Mapping[str, str], depths: Mapping[str, str] | None = None,
                    origin: Origin | None = None) -> tuple[dict[str, Track], Origin | None]:
    """Each vehicle's Track from the bag (`read_bag_topics`, `auvform.ros.bags.tracks_from_topics`)."""
    found, origin, _ = read_bag(path, tracks, depths, origin)
    return found, origin


def read_bag(path: Path, tracks: Mapping[str, str], depths: Mapping[str, str] | None = None,
             origin: Origin | None = None, leader_poses: Mapping[str, str] | None = None,
             ) -> tuple[dict[str, Track], Origin | None, dict[str, TopicMessages]]:
    """The tracks (as `read_bag_tracks`), and per follower the messages of its leader-pose topic
    (`leader_poses`: follower id -> topic) where the bag has it."""
    depths = dict(depths or {})
    leader_poses = dict(leader_poses or {})
    raw = read_bag_topics(path, list(dict.fromkeys([*tracks.values(), *depths.values()])),
                          [*leader_poses.values(), CLOCK_TOPIC])
    clock = raw.pop(CLOCK_TOPIC, None)
    if clock is not None and clock.msgtype == CLOCK:
        raw = in_simulation_time(raw, clock)
    found, origin = tracks_from_topics(path, raw, tracks, depths, origin)
    poses = {fid: raw[topic] for fid, topic in leader_poses.items()
             if topic in raw and raw[topic].msgtype == POSE_STAMPED and raw[topic].payloads}
    return found, origin, poses


def deliveries(mission: Mission, schedule: FormationSchedule, fid: str, msgs: TopicMessages,
               t0_ns: int) -> np.ndarray:
    """MODEM_EVENT_DTYPE delivery rows of a follower's leader-pose topic: each message a frame of its
    leader in force, delivered at its log time and sent at its stamp (the pose's own time)."""
    stamps = decode_fields(msgs)["stamp_ns"]
    rows = np.zeros(len(stamps), dtype=MODEM_EVENT_DTYPE)
    rows["t"] = (msgs.log_ns - t0_ns) / 1e9
    rows["t_tx"] = (stamps - t0_ns) / 1e9
    rows["kind"] = ModemEventKind.DELIVERY
    rows["receiver"] = mission.address(fid)
    rows["seq"] = np.arange(len(rows)) & 0xFFFF
    rows["latency"] = rows["t"] - rows["t_tx"]
    rows["airtime"] = np.nan
    for i, t in enumerate(rows["t"].tolist()):
        f = schedule.at(fid, t + 1e-9)
        rows["sender"][i] = mission.address(f.leader) if f is not None else -1
    return rows


def bag_run(path: Path, mission: Mission, tracks: Mapping[str, Track], *, max_gap_s: float | None = None,
            leader_poses: Mapping[str, TopicMessages] | None = None,
            ) -> tuple[Run, dict[str, AlignedTrack], int]:
    """A Run of the bag's tracks (vehicle id -> Track) aligned on the mission's ticks, with the
    mission's formation commands (and the deliveries of each follower's `leader_poses` topic as its
    modem events); also each aligned track and the mission's t = 0 (ns)."""
    dt = mission.timing.control_dt_s
    t0 = min(int(tr.t_ns[0]) for tr in tracks.values())
    aligned: dict[str, AlignedTrack] = {}
    warnings: list[str] = []
    for vid, tr in tracks.items():
        t = (tr.t_ns - t0) / 1e9
        a = align(t, tr.values, dt, gap_limit(t, max_gap_s))
        aligned[vid] = a
        for g in a.gaps:
            warnings.append(f"{vid} ({tr.topic}): no samples from t={g.start_s:.3f} s to {g.end_s:.3f} s "
                            f"(a gap over {a.gap_limit_s:g} s): {g.dropped_ticks} tick(s) dropped")
    for v in mission.vehicles:
        if v.id not in tracks:
            warnings.append(f"{v.id}: no track named for it in the bag")
    truth = {vid: a.rows for vid, a in aligned.items()}
    t_end = max(float(r["t"][-1]) for r in truth.values() if len(r))
    leader = truth.get(mission.leader.id)
    commands = formation_commands(mission, leader, round(t_end / dt))
    vehicles = tuple(VehicleInfo(v.id, mission.address(v.id), v.role, tracks[v.id].topic if v.id in tracks
                                 else "no track") for v in mission.vehicles)
    commands = sorted(commands, key=lambda c: c.t)
    schedule = FormationSchedule(mission.leader.id, commands)
    modem = {fid: deliveries(mission, schedule, fid, msgs, t0) for fid, msgs in (leader_poses or {}).items()}
    run = Run(path=path, vehicles=vehicles, truth=truth, controller={}, modem=modem,
              formation_commands=tuple(commands), mission_events=(),
              metadata={}, info=None, summary=None, truncated=False, warnings=warnings,
              max_gap_s=1.5 * dt)  # rows are on the ticks: a missing tick is a gap
    return run, aligned, t0


def bag_metrics(run: Run, mission: Mission, tracks: Mapping[str, Track], aligned: Mapping[str, AlignedTrack],
                t0_ns: int, origin: Origin | None, band_m: float | None = None,
                leader_pose_topics: Mapping[str, str] | None = None) -> dict[str, Any]:
    """`run_metrics` of a bag's Run, plus what the bag was and what it cannot tell (`unavailable`);
    `leader_pose_topics` names the topics the followers' deliveries (`run.modem`) came from."""
    metrics = run_metrics(run, band_m)
    # A bag has no modem events at all: `unavailable` says so once, instead of this warning.
    metrics["warnings"] = [w for w in metrics["warnings"] if not w.startswith("no transmissions recorded")]
    metrics["mission"] = mission.name
    metrics["navigation"] = {}
    metrics["source"] = "ros2_bag"
    metrics["t0_ns"] = t0_ns
    metrics["origin"] = None if origin is None else {"lat": origin.lat, "lon": origin.lon, "alt": origin.alt}
    metrics["tracks"] = {
        vid: {"topic": tr.topic, "type": tr.msgtype, "samples": aligned[vid].samples,
              "mean_rate_hz": (aligned[vid].samples - 1) / tr.duration_s,
              "first_s": float((tr.t_ns[0] - t0_ns) / 1e9), "last_s": float((tr.t_ns[-1] - t0_ns) / 1e9),
              "ticks": len(aligned[vid].rows), "gap_limit_s": aligned[vid].gap_limit_s,
              "gaps": [[g.start_s, g.end_s] for g in aligned[vid].gaps]}
        for vid, tr in tracks.items()}
    unavailable = dict(UNAVAILABLE)
    if run.modem:
        unavailable[MetricKey.MEAN_AGE_OF_INFORMATION_S] = (
            "only for followers whose leader-pose topic the bag has (" + ", ".join(sorted(run.modem)) + ")"
            if set(run.modem) != set(metrics["followers"]) else "")
        unavailable[MetricKey.PACKET_DELIVERY_RATIO] = ("the bag has the frames delivered (leader-pose "
                                                        "topics) but not the frames sent")
    metrics["unavailable"] = {k: v for k, v in unavailable.items() if v}
    metrics["leader_pose_topics"] = {fid: topic for fid, topic in (leader_pose_topics or {}).items()
                                     if fid in run.modem}
    return metrics


def parse_tracks(items: list[str], flag: str) -> dict[str, str]:
    """ID=TOPIC pairs of a repeatable option (ConfigError naming the option and the item)."""
    out: dict[str, str] = {}
    for item in items:
        vid, sep, topic = item.partition("=")
        vid, topic = vid.strip(), topic.strip()
        if not sep or not vid or not topic.startswith("/"):
            raise ConfigError(flag, f"expected ID=/topic, got {item!r}")
        out[vid] = topic
    return out


def parse_origin(text: str | None) -> Origin | None:
    """LAT,LON[,ALT] in degrees and metres (ConfigError naming --origin)."""
    if text is None:
        return None
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) not in (2, 3) or not all(math.isfinite(p) for p in parts) \
            or not (-90 <= parts[0] <= 90 and -180 <= parts[1] <= 180):
        raise ConfigError("--origin", f"expected LAT,LON[,ALT] in degrees (and metres), got {text!r}")
    return Origin(*parts)


def analyze_bag_command(path: Path, mission_path: Path | None, track_items: list[str], depth_items: list[str],
                        origin_text: str | None, max_gap_s: float | None, leader_pose_items: list[str], *,
                        as_json: bool,
                        plots_dir: Path | None, csv_dir: Path | None, band_m: float | None) -> int:
    """`auvsim analyze BAG --mission M --track ID=TOPIC ...`: the report of `auvsim analyze RUN.mcap`
    for what a bag can tell."""
    from auvform.analysis.report import Output, check_output_folders, report
    from auvform.config.loader import load_mission

    if mission_path is None:
        raise ConfigError("--mission", f"{path} is a ROS 2 bag: give the mission that says who is who")
    if band_m is not None and not (math.isfinite(band_m) and band_m > 0):
        raise ConfigError("--band", f"must be a positive number of metres (got {band_m})")
    if max_gap_s is not None and not (math.isfinite(max_gap_s) and max_gap_s > 0):
        raise ConfigError("--max-gap", f"must be a positive number of seconds (got {max_gap_s})")
    check_output_folders(plots_dir, csv_dir)
    mission = load_mission(mission_path)
    tracks = {v.id: v.track for v in mission.vehicles if v.track is not None}
    tracks.update(parse_tracks(track_items, "--track"))
    depths = parse_tracks(depth_items, "--depth")
    for flag, mapping in (("--track", tracks), ("--depth", depths),
                          ("--leader-pose", parse_tracks(leader_pose_items, "--leader-pose"))):
        for vid in mapping:
            if vid not in mission.ids:
                raise ConfigError(flag, f"no vehicle {vid!r} in {mission_path} "
                                  f"(have {', '.join(mission.ids)})")
    if not tracks:  # the topics of `auvsim export --ros2` and of the live ROS 2 topics
        tracks = {v.id: topics_for(v.id).odom for v in mission.vehicles}
    # The frames each follower's modem delivered, where the bag has them (`auvsim export` writes them).
    pose_topics = {v.id: topics_for(v.id).leader_pose for v in mission.followers}
    pose_topics.update(parse_tracks(leader_pose_items, "--leader-pose"))
    read, origin, poses = read_bag(path, tracks, depths, parse_origin(origin_text), pose_topics)
    run, aligned, t0 = bag_run(path, mission, read, max_gap_s=max_gap_s, leader_poses=poses)
    metrics = bag_metrics(run, mission, read, aligned, t0, origin, band_m, pose_topics)
    outputs: list[Output] = []
    if plots_dir is not None:
        from auvform.analysis.plots import follower_errors, formation_error, plan_view

        def plots(stage: Path) -> list[Path]:
            errors = follower_errors(run)
            return [plan_view(run, errors, stage / "plan_view.png"),
                    formation_error(run, errors, stage / "formation_error.png", band_m)]

        outputs.append(("--plots", plots_dir, plots))
    if csv_dir is not None:
        from auvform.analysis.tables import write_bag_tables

        outputs.append(("--csv", csv_dir, lambda stage: write_bag_tables(run, metrics, stage)))
    report(metrics, as_json=as_json, outputs=outputs)
    return 0

