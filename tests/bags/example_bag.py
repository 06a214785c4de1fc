"""A field bag with known answers, written with rosbags itself (not with auvform's writer).

`python tests/bags/example_bag.py OUT_DIR [--storage mcap|sqlite3] [--folder]` writes OUT_DIR/fleet.yaml
(the mission: a leader and two followers, one inflection point) and OUT_DIR/field.mcap (or .db3, or
a rosbag2 folder OUT_DIR/field with --folder). The tests load this file for the same scenario and its
closed-form formation errors; docs/bags.md runs it.

The scenario (mission time t in s; NED; the bag holds it in ENU, as ROS does):

* leader: due north at V m/s from the origin (x = V t, y = 0, heading 0), Odometry at 10 Hz.
* f1: slot l_d = 10 m at alpha_d = 90 deg (starboard), offset outward by A sin(W1 t) until the
  inflection point at T_IP (a whole number of periods); then l_d = 20 m, and f1 closes on it as
  10 exp(-(t - T_IP) / TAU) m, TAU chosen for a track without a kink.
  PoseStamped at about 5 Hz. Position error |A sin(W1 t)|, then 10 exp(-(t - T_IP)/TAU); range error
  the signed offset; bearing error 0.
* f2: slot l_d = 10 m at alpha_d = -90 deg (port), offset along track by B cos(W2 t).
  PoseWithCovarianceStamped at about 7.3 Hz, starting late (at T2_START) and with no samples between
  GAP[0] and GAP[1]. Position error |B cos(W2 t)|, range error sqrt(100 + (B cos)^2) - 10, bearing
  error atan(B cos(W2 t) / 10).

Sample times are jittered by up to 30 % of the sample interval (seeded), header stamps are EPOCH + t,
and each message is logged 50 ms after its stamp (the analysis uses the stamps).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

V = 1.5
A, W1 = 2.0, 2 * math.pi / 20.0
B, W2 = 3.0, 2 * math.pi / 16.0
T_IP = 60.0
TAU = 10.0 / (A * W1)  # f1's track keeps its slope at T_IP (a kink would not interpolate to h^2)
T2_START = 20.0
GAP = (100.0, 110.0)
T_END = 150.0
EPOCH_NS = 1_700_000_000_000_000_000
RATES_HZ = {"leader": 10.0, "f1": 5.0, "f2": 7.3}
TOPICS = {"leader": "/leader/odom", "f1": "/f1/pose", "f2": "/f2/pose_cov"}
TYPES = {"leader": "nav_msgs/msg/Odometry", "f1": "geometry_msgs/msg/PoseStamped",
         "f2": "geometry_msgs/msg/PoseWithCovarianceStamped"}
JITTER = 0.3

MISSION = f"""\
name: field-example
description: the field bag of tests/bags/example_bag.py (leader north at {V} m/s, f1 starboard, f2 port)
timing: {{duration_s: {T_END}, control_dt_s: 0.1}}
leader_trajectory: {{type: line, heading: 0, speed: {V}}}
vehicles:
  - {{id: leader, role: leader, track: {TOPICS["leader"]}}}
  - {{id: f1, role: follower, leader: leader, formation: {{l_d: 10, alpha_d: 90deg}}, track: {TOPICS["f1"]}}}
  - {{id: f2, role: follower, leader: leader, formation: {{l_d: 10, alpha_d: -90deg}}, track: {TOPICS["f2"]}}}
inflection_points:
  - {{at: {{t: {T_IP}}}, label: widen f1, formations: {{f1: {{l_d: 20, alpha_d: 90deg}}}}}}
"""


def sample_times(vid: str, seed: int = 7) -> np.ndarray:
    """Jittered sample times (s) of a vehicle's track, with f2's late start and gap."""
    h = 1.0 / RATES_HZ[vid]
    rng = np.random.default_rng(seed + sum(map(ord, vid)))
    t = np.arange(0.0, T_END + h / 2, h)
    t[1:-1] += rng.uniform(-JITTER * h, JITTER * h, len(t) - 2)
    if vid == "f2":
        t = t[(t > T2_START + 0.01) & ~((t > GAP[0]) & (t < GAP[1]))]
        t = np.concatenate([[T2_START], t])
    return t


def ned(vid: str, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (north), y (east), heading of a vehicle at times t."""
    x = V * t
    if vid == "leader":
        return x, np.zeros_like(t), np.zeros_like(t)
    if vid == "f1":
        y = np.where(t < T_IP, 10.0 + A * np.sin(W1 * t), 20.0 - 10.0 * np.exp(-(t - T_IP) / TAU))
        return x, y, np.zeros_like(t)
    return x + B * np.cos(W2 * t), np.full_like(t, -10.0), np.zeros_like(t)


def expected_errors(vid: str, t: np.ndarray) -> dict[str, np.ndarray]:
    """Closed-form position, range and bearing errors of a follower at times t."""
    if vid == "f1":
        signed = np.where(t < T_IP, A * np.sin(W1 * t), -10.0 * np.exp(-(t - T_IP) / TAU))
        return {"position": np.abs(signed), "range": signed, "bearing": np.zeros_like(t)}
    c = B * np.cos(W2 * t)
    return {"position": np.abs(c), "range": np.hypot(10.0, c) - 10.0, "bearing": np.arctan(c / 10.0)}


def interpolation_bound(vid: str) -> float:
    """Largest error of linear interpolation of the track between its samples: h^2/8 max|f''| with h
    the longest sample interval (outside gaps) and f'' the offset signal's second derivative (the
    interpolation error theorem for n = 1, Burden and Faires, Numerical Analysis, theorem 3.3)."""
    t = sample_times(vid)
    steps = np.diff(t)
    h = float(steps[steps < 2.0].max())
    curvature = {"leader": 0.0, "f1": max(A * W1**2, 10.0 / TAU**2), "f2": B * W2**2}[vid]
    return h * h / 8.0 * curvature


def _messages(ts, vid: str, t: np.ndarray):
    g = ts.types
    x, y, psi = ned(vid, t)
    for ti, xi, yi, pi in zip(t, x, y, psi, strict=True):
        stamp_ns = EPOCH_NS + round(ti * 1e9)
        header = g["std_msgs/msg/Header"](
            stamp=g["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9),
            frame_id="map")
        yaw = math.pi / 2 - pi  # ENU yaw of a NED heading (REP 103)
        pose = g["geometry_msgs/msg/Pose"](
            position=g["geometry_msgs/msg/Point"](x=float(yi), y=float(xi), z=0.0),
            orientation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2),
                                                          w=math.cos(yaw / 2)))
        cov = np.zeros(36)
        if vid == "leader":
            twist = g["geometry_msgs/msg/Twist"](linear=g["geometry_msgs/msg/Vector3"](x=V, y=0.0, z=0.0),
                                                 angular=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0))
            msg = g["nav_msgs/msg/Odometry"](
                header=header, child_frame_id="leader/base_link",
                pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
                twist=g["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov))
        elif vid == "f1":
            msg = g["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)
        else:
            msg = g["geometry_msgs/msg/PoseWithCovarianceStamped"](
                header=header, pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov))
        yield stamp_ns + 50_000_000, msg


def write_bag(out: Path, storage: str = "mcap", folder: bool = False) -> Path:
    """Write the scenario's bag into directory `out`; returns the bag's path (file or folder)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    bag_dir = out / ("field" if folder else "field-bag")
    with Writer(bag_dir, version=9, storage_plugin=plugin) as writer:
        for vid, topic in TOPICS.items():
            connection = writer.add_connection(topic, TYPES[vid], typestore=ts)
            for log_ns, msg in _messages(ts, vid, sample_times(vid)):
                writer.write(connection, log_ns, ts.serialize_cdr(msg, TYPES[vid]))
    if folder:
        return bag_dir
    suffix = ".mcap" if storage == "mcap" else ".db3"
    single = out / f"field{suffix}"
    next(bag_dir.glob(f"*{suffix}")).rename(single)
    for p in bag_dir.iterdir():
        p.unlink()
    bag_dir.rmdir()
    return single


def write_example(out: Path, storage: str = "mcap", folder: bool = False) -> tuple[Path, Path]:
    """The mission and the bag of the scenario in `out` (created)."""
    out.mkdir(parents=True, exist_ok=True)
    mission = out / "fleet.yaml"
    mission.write_text(MISSION)
    return mission, write_bag(out, storage, folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    parser.add_argument("--folder", action="store_true", help="a rosbag2 folder instead of one file")
    args = parser.parse_args()
    mission, bag = write_example(args.out, args.storage, args.folder)
    print(f"wrote {mission} and {bag}")


if __name__ == "__main__":
    main()
