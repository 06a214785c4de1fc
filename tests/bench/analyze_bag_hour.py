"""Benchmark: how long `auvsim analyze BAG` takes on a 1-hour, 16-vehicle, 10 Hz ROS 2 bag.

The bag is written with rosbags (nav_msgs/msg/Odometry per vehicle, the fleet of
tests/bench/analyze_hour.py: a leader on a straight line, 15 followers in line abreast with a small
wobble), then reading the tracks, aligning them and the metrics are timed, as analyze_hour.py times
our own log (wall time, and the CPU time, which depends less on a loaded machine). Not a test: run
`python tests/bench/analyze_bag_hour.py [--minutes 60] [--vehicles 16] [--storage mcap|sqlite3]`.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from auvform.analysis.bag import bag_metrics, bag_run, read_bag_tracks
from auvform.config.loader import load_mission


def write_bag(path: Path, minutes: float, n: int, storage: str, dt: float = 0.1) -> int:
    """A synthetic field bag; returns the number of messages written."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    g = ts.types
    odometry = "nav_msgs/msg/Odometry"
    ticks = round(minutes * 60 / dt)
    rng = np.random.default_rng(1)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    cov = np.zeros(36)
    yaw = math.pi / 2  # heading north, in ENU
    orientation = g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    zero = g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = g["geometry_msgs/msg/TwistWithCovariance"](
        twist=g["geometry_msgs/msg/Twist"](linear=g["geometry_msgs/msg/Vector3"](x=1.5, y=0.0, z=0.0),
                                           angular=zero), covariance=cov)
    with Writer(path, version=9, storage_plugin=plugin) as w:
        for i in range(n):
            vid = "leader" if i == 0 else f"f{i}"
            c = w.add_connection(f"/{vid}/odom", odometry, typestore=ts)
            lateral = 0.0 if i == 0 else (1 if i % 2 else -1) * 10.0 * ((i + 1) // 2)
            t = np.arange(ticks) * dt
            north = 1.5 * t + rng.normal(0, 0.05, ticks)
            east = lateral + rng.normal(0, 0.05, ticks)
            for k in range(ticks):
                ns = 1_700_000_000_000_000_000 + round(t[k] * 1e9)
                stamp = g["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
                header = g["std_msgs/msg/Header"](stamp=stamp, frame_id="map")
                pose = g["geometry_msgs/msg/Pose"](
                    position=g["geometry_msgs/msg/Point"](x=float(east[k]), y=float(north[k]), z=-10.0),
                    orientation=orientation)
                msg = g[odometry](header=header, child_frame_id=f"{vid}/base_link",
                                  pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
                                  twist=twist)
                w.write(c, ns, ts.serialize_cdr(msg, odometry))
    return ticks * n


def mission_text(minutes: float, n: int) -> str:
    """The fleet of the bag: followers line abreast, 10 m apart, alternating sides."""
    lines = [f"name: bench-bag\ntiming: {{duration_s: {minutes * 60:g}, control_dt_s: 0.1}}",
             "leader_trajectory: {type: line, heading: 0, speed: 1.5}", "vehicles:",
             "  - {id: leader, role: leader, track: /leader/odom}"]
    for i in range(1, n):
        side = "90deg" if i % 2 else "-90deg"
        lines.append(f"  - {{id: f{i}, role: follower, leader: leader, track: /f{i}/odom, "
                     f"formation: {{l_d: {10.0 * ((i + 1) // 2):g}, alpha_d: {side}}}}}")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--vehicles", type=int, default=16)
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "hour"
        mission_path = Path(tmp) / "fleet.yaml"
        mission_path.write_text(mission_text(args.minutes, args.vehicles))
        t0 = time.perf_counter()
        messages = write_bag(folder, args.minutes, args.vehicles, args.storage)
        # One storage file, as `auvsim analyze field.mcap` reads it (a folder reads through rosbags).
        bag = next(folder.glob("*.mcap" if args.storage == "mcap" else "*.db3"))
        t1 = time.perf_counter()
        cpu1 = time.process_time()
        mission = load_mission(mission_path)
        tracks, origin = read_bag_tracks(bag, {v.id: v.track for v in mission.vehicles if v.track})
        t2 = time.perf_counter()
        run, aligned, start = bag_run(bag, mission, tracks)
        t3 = time.perf_counter()
        metrics = bag_metrics(run, mission, tracks, aligned, start, origin)
        t4 = time.perf_counter()
        cpu = time.process_time() - cpu1
        size = bag.stat().st_size / 1e6
    print(f"{args.minutes:g} min, {args.vehicles} vehicles, 10 Hz, {args.storage}: {messages} Odometry "
          f"messages, {size:.0f} MB; writing {t1 - t0:.1f} s, reading and decoding {t2 - t1:.1f} s, "
          f"aligning {t3 - t2:.1f} s, metrics {t4 - t3:.1f} s "
          f"(analyze = {t4 - t1:.1f} s wall, {cpu:.1f} s CPU); "
          f"{len(metrics['followers'])} followers")


if __name__ == "__main__":
    main()
