"""`auvsim check-ros2`: `check-fmu`'s counterpart for a ROS 2 vehicle: is it there and does it speak the
interface (`auvform.vehicle.model_spec.Ros2Model`), before a run?

Passive checks, on the ROS 2 graph: `NAMESPACE/odom` is published as nav_msgs/msg/Odometry in frame
`map` with a unit quaternion and finite values, often enough for the odometry timeout; someone
subscribes to `NAMESPACE/cmd` (geometry_msgs/msg/TwistStamped) and `NAMESPACE/cmd_depth`
(std_msgs/msg/Float64). With `probe`, it also drives the vehicle, as a run would (`/clock` at 10 Hz and
references at every tick): PROBE_S straight ahead at a speed, then PROBE_S turning left (REP 103: a
positive yaw rate), and reports the speed reached and the yaw rate seen. Findings as in `check-fmu`.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from auvform.ros.conventions import MAP_FRAME, rpy_from_quaternion
from auvform.ros.install import require_rclpy
from auvform.vehicle.check import Finding, Level

if TYPE_CHECKING:
    from rclpy.node import Node

PROBE_S = 10.0
PROBE_DT_S = 0.1
# How long the odometry's rate is measured for.
RATE_WINDOW_S = 2.0

# How far from 1 a quaternion's length may be before `check-ros2` warns (float32 drivers are about 1e-7 off).
UNIT_TOLERANCE = 1e-3


@dataclass
class _Seen:
    messages: list[Any] = field(default_factory=list)  # nav_msgs/Odometry
    times: list[float] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)


def _yaw(q: Any) -> float:
    return rpy_from_quaternion(q.x, q.y, q.z, q.w)[2]


def check_ros2(namespace: str, *, timeout_s: float = 10.0, odom_timeout_s: float = 2.0, probe: bool = False,
               speed: float = 1.0, yaw_rate: float = 0.05) -> list[Finding]:
    """The findings for the ROS 2 vehicle at `namespace` (module docstring)."""
    require_rclpy("check-ros2")
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    ns = "/" + namespace.strip("/")
    odom_topic, cmd_topic, depth_topic = f"{ns}/odom", f"{ns}/cmd", f"{ns}/cmd_depth"
    context = Context()
    rclpy.init(args=[], context=context)
    node = rclpy.create_node("auvsim_check_ros2", context=context, start_parameter_services=False)
    seen = _Seen()

    def on_odom(msg: Any) -> None:
        with seen.lock:
            seen.messages.append(msg)
            seen.times.append(time.monotonic())

    best_effort = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Odometry, odom_topic, on_odom, best_effort)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    findings: list[Finding] = []
    try:
        deadline = time.monotonic() + timeout_s
        while not seen.messages and time.monotonic() < deadline:
            time.sleep(0.05)
        types = dict(node.get_topic_names_and_types())
        if not seen.messages:
            publishers = node.count_publishers(odom_topic)
            findings.append(Finding("fail", "odometry", f"nothing on {odom_topic} within {timeout_s:g} s "
                                    f"({publishers} publisher(s); is the node running, with the same "
                                    "ROS_DOMAIN_ID?)"))
            return findings
        findings.append(_type_finding("odometry", odom_topic, types, "nav_msgs/msg/Odometry"))
        time.sleep(RATE_WINDOW_S)
        with seen.lock:
            msgs, times = list(seen.messages), list(seen.times)
        findings += _odometry_findings(odom_topic, msgs, times, odom_timeout_s)
        for check, topic, expected in (("references", cmd_topic, "geometry_msgs/msg/TwistStamped"),
                                       ("depth reference", depth_topic, "std_msgs/msg/Float64")):
            n = node.count_subscribers(topic)
            if n == 0:
                findings.append(Finding("warn", check, f"nobody subscribes to {topic} yet: the vehicle would "
                                        "not take the autopilot's references"))
            else:
                findings.append(_type_finding(check, topic, types, expected))
        if probe and any(f.level == "fail" for f in findings):
            findings.append(Finding("fail", "probe", "not run: the checks above failed"))
        elif probe:
            findings += _probe(node, seen, Clock, TwistStamped, Float64, cmd_topic, depth_topic, speed,
                               yaw_rate)
    finally:
        stop.set()
        spinner.join(timeout=5)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return findings


def _type_finding(check: str, topic: str, types: Mapping[str, Sequence[str]], expected: str) -> Finding:
    found = list(types.get(topic, []))
    if found and found != [expected]:
        return Finding("fail", check, f"{topic} has type {', '.join(found)}: expected {expected}")
    return Finding("ok", check, f"{topic} is {expected}")


def _odometry_findings(topic: str, msgs: list[Any], times: list[float],
                       odom_timeout_s: float) -> list[Finding]:
    out: list[Finding] = []
    frames = sorted({m.header.frame_id for m in msgs})
    if frames != [MAP_FRAME]:
        out.append(Finding("fail", "frame", f"{topic} is in frame(s) {frames}: expected {MAP_FRAME!r} (ENU)"))
    else:
        children = sorted({m.child_frame_id for m in msgs})
        level: Level = "ok" if all(children) else "warn"
        out.append(Finding(level, "frame", f"map -> {', '.join(c or '(empty)' for c in children)}"))
    bad, off_unit, worst = 0, 0, 0.0
    for m in msgs:
        q = m.pose.pose.orientation
        values = (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z, q.x, q.y, q.z, q.w,
                  m.twist.twist.linear.x, m.twist.twist.angular.z)
        length = math.hypot(q.x, q.y, q.z, q.w)
        if not all(map(math.isfinite, values)) or length == 0.0:
            bad += 1
        elif abs(length - 1.0) > UNIT_TOLERANCE:
            off_unit += 1
            worst = max(worst, abs(length - 1.0))
    if bad:
        out.append(Finding("fail", "values", f"{bad} of {len(msgs)} messages with a non-finite value or a "
                           "zero quaternion (no orientation)"))
    elif off_unit:
        # A run reads such a quaternion as its direction, as tf2 does; ROS asks for unit ones.
        out.append(Finding("warn", "values", f"{off_unit} of {len(msgs)} messages with a quaternion off unit "
                           f"length (by up to {worst:.2g}): read as its direction, but ROS asks for unit "
                           "quaternions"))
    else:
        out.append(Finding("ok", "values", f"{len(msgs)} messages, finite, unit quaternions"))
    if len(times) >= 2:
        gap = max(b - a for a, b in itertools.pairwise(times))
        rate = (len(times) - 1) / (times[-1] - times[0]) if times[-1] > times[0] else math.inf
        level = "ok" if gap < odom_timeout_s / 2 else "warn"
        out.append(Finding(level, "rate", f"about {rate:.1f} Hz, longest gap {gap:.2f} s "
                           f"(odometry timeout {odom_timeout_s:g} s)"))
    else:
        out.append(Finding("warn", "rate", f"only one message in {RATE_WINDOW_S:g} s: it may wait for /clock "
                           "(a run publishes it)"))
    return out


def _probe(node: Node, seen: _Seen, clock_type: Any, cmd_type: Any, depth_type: Any, cmd_topic: str,
           depth_topic: str, speed: float, yaw_rate: float) -> list[Finding]:
    """Drive the vehicle straight, then turning left, in simulation time of our own."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    clock_pub = node.create_publisher(clock_type, "/clock", reliable)
    cmd_pub = node.create_publisher(cmd_type, cmd_topic, reliable)
    depth_pub = node.create_publisher(depth_type, depth_topic, reliable)
    with seen.lock:
        depth = -seen.messages[-1].pose.pose.position.z
    k = 0
    phases: list[list[Any]] = []
    started = time.monotonic()
    for r in (0.0, yaw_rate):
        with seen.lock:
            first = len(seen.messages)
        for _ in range(round(PROBE_S / PROBE_DT_S)):
            sec, nanosec = divmod(round(k * PROBE_DT_S * 1e9), 1_000_000_000)
            clock = clock_type()
            clock.clock.sec, clock.clock.nanosec = sec, nanosec
            clock_pub.publish(clock)
            cmd = cmd_type()
            cmd.header.stamp = clock.clock
            cmd.twist.linear.x, cmd.twist.angular.z = float(speed), float(r)
            cmd_pub.publish(cmd)
            depth_pub.publish(depth_type(data=float(depth)))
            k += 1
            time.sleep(max(0.0, started + k * PROBE_DT_S - time.monotonic()))
        with seen.lock:
            phases.append(list(seen.messages[first:]))
    out: list[Finding] = []
    straight, turn = phases
    if len(straight) < 2 or len(turn) < 2:
        return [Finding("fail", "probe", "no odometry while driven")]
    u = straight[-1].twist.twist.linear.x
    p0, p1 = straight[0].pose.pose.position, straight[-1].pose.pose.position
    travel = math.hypot(p1.x - p0.x, p1.y - p0.y)
    out.append(Finding("ok" if travel > 1.0 else "fail", "probe: straight",
                       f"asked {speed:g} m/s: moved {travel:.1f} m in {PROBE_S:g} s, surge now {u:.2f} m/s"))
    turned = math.remainder(_yaw(turn[-1].pose.pose.orientation) - _yaw(turn[0].pose.pose.orientation),
                            2 * math.pi)
    level: Level = "ok" if turned * yaw_rate > 0 else "fail"
    out.append(Finding(level, "probe: turn", f"asked {yaw_rate:g} rad/s (left, REP 103): yaw changed "
                       f"{turned:+.2f} rad in {PROBE_S:g} s"
                       + ("" if level == "ok" else ": the wrong way (or not at all)")))
    return out
