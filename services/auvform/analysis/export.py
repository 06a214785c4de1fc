"""`auvsim export RUN.mcap --ros2 OUT`: a run log as a ROS 2 bag (rosbags; MCAP or SQLite storage).

The bag uses the topics and frames of the live ROS 2 topics (`auvform.ros.conventions`), in ENU/FLU
(REP 103, 105), stamped in simulation time (t = 0 at the start of the run, as `/clock` says):

* `/<id>/odom` (nav_msgs/msg/Odometry): every truth row of each vehicle; frame `map`, child
  `<id>/base_link`, the twist in the child frame (FLU).
* `/<id>/believed/odom` (nav_msgs/msg/Odometry): each navigation row of a vehicle whose navigation is
  modelled: the pose it believed, its filter's 1-sigma as the horizontal position variances; the rows
  carry no velocity, so its twist is zero.
* `/<id>/leader_pose` (geometry_msgs/msg/PoseStamped): every frame of its leader that a follower's
  modem delivered, logged at the delivery time and stamped with the frame's time of transmission. The
  pose is the one the frame carried: the sender's truth row at that time (its navigation row when
  its navigation is modelled), in float32 as `AcousticFrame` packs it.
* `/clock` (rosgraph_msgs/msg/Clock): every control tick.
* `/formation/markers` (visualization_msgs/msg/MarkerArray): at MARKER_RATE_HZ, per follower a
  sphere at its slot and a line from its leader through the slot to the follower.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from auvform.analysis.load import Run, load_run
from auvform.analysis.metrics import formation_errors, interpolate_track
from auvform.errors import AuvsimError, ConfigError
from auvform.messages import ModemEventKind
from auvform.output_paths import check_output_folder, output_folder
from auvform.ros import bags
from auvform.ros import conventions as rc

MARKER_RATE_HZ = 2.0
"""How often the formation markers are written (the recorder's default display rate)."""


def _ns(t: float) -> int:
    return round(t * 1e9)


def _frame_pose(rows: np.ndarray, t_tx: float) -> tuple[float, float, float, float] | None:
    """x, y, z, psi of the row at `t_tx` (the tick the frame was sent at), as float32 values."""
    if len(rows) == 0:
        return None
    i = int(np.clip(np.searchsorted(rows["t"], t_tx - 1e-6), 0, len(rows) - 1))
    if abs(rows["t"][i] - t_tx) > 1e-6:
        return None
    return tuple(float(np.float32(rows[k][i])) for k in ("x", "y", "z", "psi"))  # type: ignore[return-value]


def export_run(run: Run, out: Path, storage: str) -> dict[str, int]:
    """Write `run` as a ROS 2 bag at `out` (module docstring); returns the message count per topic."""
    names = rc.ros_names(run.ids)
    counts: dict[str, int] = {}
    with bags.BagWriter(out, storage) as bag:

        def write(topic: str, msgtype: str, t_ns: int, message: Any) -> None:
            bag.write(topic, msgtype, t_ns, message)
            counts[topic] = counts.get(topic, 0) + 1

        ticks: set[int] = set()
        for vid in run.ids:
            topics = rc.VehicleTopics(names[vid])
            for r in run.truth[vid].tolist() if vid in run.truth else []:
                t, x, y, z, phi, theta, psi, u, v, w, p, q, r_ = r[:13]
                ticks.add(_ns(t))
                write(topics.odom, bags.ODOMETRY, _ns(t), bags.odometry(
                    bag.types, _ns(t), topics.base_link, (x, y, z, phi, theta, psi), (u, v, w), (p, q, r_)))
            nav = run.navigation.get(vid)
            for t, x, y, z, psi, sigma, _fix in nav.tolist() if nav is not None else []:
                write(topics.believed_odom, bags.ODOMETRY, _ns(t), bags.odometry(
                    bag.types, _ns(t), topics.base_link, (x, y, z, 0.0, 0.0, psi), (0.0, 0.0, 0.0),
                    (0.0, 0.0, 0.0), position_variance=sigma * sigma))
        for fid, t, pose in _delivered_leader_poses(run):
            write(rc.VehicleTopics(names[fid]).leader_pose, bags.POSE_STAMPED, _ns(t),
                  bags.pose_stamped(bag.types, _ns(pose[0]), *pose[1:]))
        for ns in sorted(ticks):
            write(rc.CLOCK_TOPIC, bags.CLOCK, ns, bags.clock(bag.types, ns))
        for t, links in _formation_links(run):
            markers = bags.formation_markers(bag.types, _ns(t), links)
            write(rc.MARKERS_TOPIC, bags.MARKER_ARRAY, _ns(t), markers)
    return counts


def _delivered_leader_poses(run: Run) -> list[tuple[str, float, tuple[float, ...]]]:
    """(follower, delivery time, (t_tx, x, y, z, psi)) of every frame of its leader in force that a
    follower's modem delivered, with the pose the frame carried."""
    schedule = run.schedule()
    address = {v.id: v.address for v in run.vehicles}
    by_address = {v.address: v.id for v in run.vehicles}
    out: list[tuple[str, float, tuple[float, ...]]] = []
    for fid in dict.fromkeys([*run.follower_ids, *schedule.followers()]):
        if fid not in run.modem:
            continue
        events = run.modem[fid]
        mine = (events["kind"] == ModemEventKind.DELIVERY) & (events["receiver"] == address.get(fid, -2))
        got = events[mine]
        for t, sender, t_tx in zip(got["t"].tolist(), got["sender"].tolist(), got["t_tx"].tolist(),
                                   strict=True):
            formation = schedule.at(fid, t + 1e-9)
            sender_id = by_address.get(sender)
            if formation is None or sender_id is None or sender_id != formation.leader:
                continue
            # What the sender broadcast: its belief when its navigation is modelled, else its truth.
            source = run.navigation[sender_id] if sender_id in run.navigation else run.truth.get(sender_id)
            pose = _frame_pose(source, t_tx) if source is not None else None
            if pose is not None:
                out.append((fid, t, (t_tx, *pose)))
    return out


Link = tuple[str, tuple[float, float, float], tuple[float, float, float], tuple[float, float, float]]


def _formation_links(run: Run) -> list[tuple[float, list[Link]]]:
    """At MARKER_RATE_HZ of simulation time: per follower (id, leader position, slot, position)."""
    schedule = run.schedule()
    if not run.truth:
        return []
    times = np.arange(run.t_start, run.t_end + 1e-9, 1.0 / MARKER_RATE_HZ)
    per_follower = []
    for fid in dict.fromkeys([*run.follower_ids, *schedule.followers()]):
        if fid not in run.truth or len(run.truth[fid]) == 0:
            continue
        rows = run.truth[fid]
        e = formation_errors(rows, schedule.segments(fid), run.truth)
        x, y, z, _, inside = interpolate_track(rows, times)
        if not e.valid.any():
            continue
        slot = [np.interp(times, e.t[e.valid], getattr(e, k)[e.valid])
                for k in ("slot_x", "slot_y", "slot_z")]
        per_follower.append((fid, x, y, z, inside, slot))
    out = []
    for i, t in enumerate(times.tolist()):
        links: list[Link] = []
        for fid, x, y, z, inside, slot in per_follower:
            f = schedule.at(fid, t + 1e-9)
            if f is None or f.leader not in run.truth or not inside[i]:
                continue
            lx, ly, lz, _, ok = interpolate_track(run.truth[f.leader], np.array([t]))
            if ok[0]:
                links.append((fid, (float(lx[0]), float(ly[0]), float(lz[0])),
                              (float(slot[0][i]), float(slot[1][i]), float(slot[2][i])),
                              (float(x[i]), float(y[i]), float(z[i]))))
        out.append((t, links))
    return out


def export_command(path: Path, out: Path | None, storage: str | None) -> int:
    """`auvsim export RUN.mcap --ros2 OUT [--storage mcap|sqlite3]`."""
    if out is None:
        raise ConfigError("--ros2", "name the bag to write: --ros2 OUT.mcap (or OUT.db3, or a folder OUT)")
    if storage is None:
        storage = "sqlite3" if out.suffix == ".db3" else "mcap"
    check_output_folder(out.parent, "--ros2", target=out)
    run = load_run(path)
    for w in run.warnings:
        print(f"auvsim export: warning: {w}", file=sys.stderr)
    with output_folder(out.parent, "--ros2"):  # the bag is written beside, then moved into place
        try:
            counts = export_run(run, out, storage)
        except OSError as exc:
            raise AuvsimError(f"--ros2: cannot write {out}: {exc.strerror or exc}") from None
    total = sum(counts.values())
    print(f"{out}: {total} messages on {len(counts)} topics ({storage})")
    for topic, n in sorted(counts.items()):
        print(f"  {topic}: {n}")
    return 0
