"""ROS 2 test fixtures: a DDS domain of its own per test (on this host only), and a listener node.

The listener is written here, against the ROS 2 interface alone (topic names, message types, QoS),
not with the product's ROS 2 code: it is what any ROS 2 user's node would do. It asks for
transient-local durability so that it also gets what was published before discovery matched it.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import threading
import time
from collections import defaultdict
from collections.abc import Iterator
from typing import Any

import pytest

# Domain ids 1..100: valid for Fast DDS's default port mapping on Linux, and kept apart per test.
_DOMAINS = itertools.count((os.getpid() * 7) % 100)


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A ROS 2 domain for this test alone, discovery on this host only (inherited by the children)."""
    domain = 1 + next(_DOMAINS) % 100
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return domain


def _stop_node(proc: subprocess.Popen) -> None:
    """Stop a node the test started, as Ctrl-C would (it may write what it heard on the way out)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def stop_node():
    """`_stop_node`, for the tests that start a node of their own."""
    return _stop_node


def ns(stamp: Any) -> int:
    """A builtin_interfaces/Time in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class FleetListener:
    """Subscribes to a fleet's topics and keeps every message, spun on a thread of its own."""

    def __init__(self, names: list[str]) -> None:
        # Imported here: tests of this folder that need no ROS 2 run without the ros2 extra (the ones
        # that use a listener need it, and fail without it).
        import rclpy
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from visualization_msgs.msg import MarkerArray

        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000,
                               reliability=ReliabilityPolicy.RELIABLE,
                               durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("fleet_listener", context=self.context)
        self.messages: dict[str, list[Any]] = defaultdict(list)
        self.arrivals = 0
        for name in names:
            self._subscribe(Odometry, f"/{name}/odom")
            self._subscribe(Odometry, f"/{name}/believed/odom")
            self._subscribe(PoseStamped, f"/{name}/leader_pose")
        self._subscribe(Clock, "/clock")
        self._subscribe(MarkerArray, "/formation/markers")
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def listen(self, msg_type: type, topic: str) -> None:
        """Also keep every message of `topic`, from a volatile publisher (a transient-local
        subscription matches only transient-local publishers)."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self._subscribe(msg_type, topic, QoSProfile(depth=100_000, reliability=ReliabilityPolicy.RELIABLE,
                                                    durability=DurabilityPolicy.VOLATILE))

    def _subscribe(self, msg_type: type, topic: str, qos: Any = None) -> None:
        def keep(msg: Any) -> None:
            self.messages[topic].append(msg)
            self.arrivals += 1

        self.node.create_subscription(msg_type, topic, keep, qos or self._qos)

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def wait_quiet(self, quiet_s: float = 1.0, timeout_s: float = 30.0) -> None:
        """Wait until nothing has arrived for `quiet_s`."""
        deadline = time.monotonic() + timeout_s
        last, since = -1, time.monotonic()
        while time.monotonic() < deadline:
            if self.arrivals != last:
                last, since = self.arrivals, time.monotonic()
            elif time.monotonic() - since >= quiet_s:
                return
            time.sleep(0.05)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def fleet_listener(ros_domain: int) -> Iterator[type[FleetListener]]:
    """Make listeners (in this test's domain); each is closed at the end of the test."""
    made: list[FleetListener] = []

    def make(names: list[str]) -> FleetListener:
        listener = FleetListener(names)
        made.append(listener)
        return listener

    yield make  # type: ignore[misc]
    for listener in made:
        listener.close()
