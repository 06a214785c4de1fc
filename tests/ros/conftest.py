"""ROS 2 test fixtures: a DDS domain of its own per test (on this host only), a listener node, and a
run flown with a node the test started (to the end, or until the node is killed).

The listener is written here, against the ROS 2 interface alone (topic names, message types, QoS),
not with the product's ROS 2 code: it is what any ROS 2 user's node would do. It asks for
transient-local durability so that it also gets what was published before discovery matched it.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from auvform.analysis.load import Run, load_run
from auvform.messages import EventKind

# Domain ids 1..100: valid for Fast DDS's default port mapping on Linux (their ports stay below the
# ephemeral range the tests' free ports come from), and kept apart per test. In a parallel run
# (pytest -n) each worker takes its own block of them, so two tests running at once never share one.
_WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
_BLOCK = 100 // max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
_DOMAINS = itertools.count((os.getpid() * 7) % _BLOCK)


@pytest.fixture
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A ROS 2 domain for this test alone, discovery on this host only (inherited by the children)."""
    domain = 1 + _WORKER * _BLOCK + next(_DOMAINS) % _BLOCK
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


@pytest.fixture
def fly_with_node(auvsim) -> Callable[..., Run]:
    """`fly_with_node(MISSION, NODE, OUT, timeout=…)`: `auvsim run` of the mission into OUT while the
    node the test started serves it, the node stopped after; asserts the run succeeded and returns
    its log."""

    def fly(mission: Path, node: subprocess.Popen, out: Path, *, timeout: float) -> Run:
        try:
            res = auvsim("run", str(mission), "--out", str(out), "--quiet", timeout=timeout)
        finally:
            _stop_node(node)
        assert res.returncode == 0, res.stderr
        return load_run(out / "run.mcap")

    return fly


@pytest.fixture
def kill_node_mid_run(fleet_listener) -> Callable[..., str]:
    """`kill_node_mid_run(MISSION, START_NODE, CMD_TOPIC, VEHICLE)`: `auvsim run` of the mission (into
    `run` beside it) with the node START_NODE() starts; once the node has sent 50 commands on
    CMD_TOPIC, it is killed. Asserts that the run still ended well, with VEHICLE (alone) lost and the
    leader flying on; returns the run's stderr."""

    def run(mission: Path, start_node: Callable[[], subprocess.Popen], cmd_topic: str, vehicle: str) -> str:
        from geometry_msgs.msg import TwistStamped

        listener = fleet_listener([])
        listener.listen(TwistStamped, cmd_topic)
        node = start_node()
        out = mission.parent / "run"
        argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(out), "--quiet"]
        run_proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 120
            while len(listener.messages[cmd_topic]) < 50 and time.monotonic() < deadline:
                time.sleep(0.1)
            assert len(listener.messages[cmd_topic]) >= 50  # the run is under way
            node.kill()
            node.wait()
            _, err = run_proc.communicate(timeout=240)
        finally:
            _stop_node(node)
            if run_proc.poll() is None:
                run_proc.kill()
                run_proc.wait()
        assert run_proc.returncode == 0, err
        log = load_run(out / "run.mcap")
        lost = [ev for ev in log.mission_events if ev.kind is EventKind.VEHICLE_LOST]
        assert [ev.vehicle for ev in lost] == [vehicle]
        assert log.truth["leader"]["t"][-1] > lost[0].t  # the leader flew on
        return err

    return run
