"""A follower whose formation controller is a team's ROS 2 node (`controller: {kind: ros2, namespace:
NAMESPACE}`; the `ros2` extra; docs/ros2.md). The vehicle stays ours (its FMU, its modem).

`Ros2Controller` is a follower controller as the agent drives one (`auvform.control.base`), whose
decisions come from outside. It publishes what the follower knows, and nothing else:

- `NAMESPACE/leader_pose`, geometry_msgs/PoseStamped: every leader pose its modem delivered (frames
  the link lost never come), stamped with the pose's own time, in `map` (ENU, yaw only);
- `NAMESPACE/odom`, nav_msgs/Odometry: its own pose as it believes it at each tick (frame `map`,
  child `NAMESPACE/base_link`; pose only, the twist is zero);
- `NAMESPACE/formation`, geometry_msgs/PoseStamped (transient local, so a node that starts later gets
  it): its slot in the leader's body frame: header.frame_id `<leader>/base_link`, position
  (l_d cos alpha_d, -l_d sin alpha_d, -depth_offset) in FLU (alpha_d is from the bow, positive to
  starboard, which is -y in FLU), published at the start and at every change;
- `/clock` at each tick, when this vehicle keeps the run's clock.

It takes the newest `NAMESPACE/cmd` (geometry_msgs/TwistStamped: surge speed, yaw rate positive
left) and `NAMESPACE/cmd_depth` (std_msgs/Float64, m down) at each tick as the autopilot's references.
The agent joins the run only once the node subscribes to `NAMESPACE/leader_pose` (START_GRACE_S at
most), so the node hears every delivery from the first. Until the node's first reference the follower
holds its course at `hold_speed` and its depth (for START_GRACE_S of wall time at most: the node needs
leader poses first); once it has sent some, a node silent for `cmd_timeout_s` (wall clock) raises
ControllerGone, which ends the agent as a death would. At the end, what was published is given
ACK_TIMEOUT_S to be acknowledged.
"""

from __future__ import annotations

import math
import threading
import time

from auvform.control.base import ControllerInternals, ControlOutput, FormationParams
from auvform.errors import VehicleLost
from auvform.geometry import slot_xy
from auvform.messages import ControllerMode
from auvform.ros.conventions import (
    CLOCK_TOPIC,
    MAP_FRAME,
    absolute_namespace,
    attitude_ned_to_enu,
    ned_to_enu,
    ros_name,
)
from auvform.state import AutopilotCommand, Pose

_NAN = math.nan
# How long (wall clock, from the first tick) a node may take to send its first references.
START_GRACE_S = 30.0
ACK_TIMEOUT_S = 2.0


class ControllerGone(VehicleLost):
    """A ROS 2 formation controller stopped sending references."""


def _stamp(t: float):
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class Ros2Controller:
    """A follower controller whose node is outside the simulator (module docstring)."""

    def __init__(self, namespace: str, *, vehicle_id: str, leader_id: str, formation: FormationParams,
                 hold_speed: float, cmd_timeout_s: float, clock: bool) -> None:
        import rclpy
        from geometry_msgs.msg import PoseStamped, TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64

        ns = absolute_namespace(namespace)
        self.namespace = ns
        self.vehicle_id = vehicle_id
        self.formation = formation
        self.leader_id = leader_id
        self.hold_speed = hold_speed
        self.cmd_timeout_s = cmd_timeout_s
        self.estimator = None  # no estimator of ours: range fusion does not apply
        self._last_sample: Pose | None = None
        self._cmd: tuple[float, float] | None = None
        self._depth: float | None = None
        self._cmd_at = -math.inf
        self._first_step_at: float | None = None
        self._lock = threading.Lock()
        self._pose_type, self._odom_type, self._clock_type = PoseStamped, Odometry, Clock
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(f"auvsim_{ros_name(vehicle_id)}_controller", context=self.context,
                                      start_parameter_services=False)
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._leader_pub = self.node.create_publisher(PoseStamped, f"{ns}/leader_pose", reliable)
        self._odom_pub = self.node.create_publisher(Odometry, f"{ns}/odom", reliable)
        self._formation_pub = self.node.create_publisher(PoseStamped, f"{ns}/formation", latched)
        self._clock_pub = self.node.create_publisher(Clock, CLOCK_TOPIC, reliable) if clock else None
        best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(TwistStamped, f"{ns}/cmd", self._on_cmd, best_effort)
        self.node.create_subscription(Float64, f"{ns}/cmd_depth", self._on_depth, best_effort)
        self._odom = Odometry()
        self._odom.header.frame_id = MAP_FRAME
        self._odom.child_frame_id = f"{ns.strip('/')}/base_link"
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._spinner = threading.Thread(target=self._spin, name=f"ros2-{vehicle_id}", daemon=True)
        self._spinner.start()
        self._publish_formation(0.0)
        try:
            self._wait_for_node()
        except BaseException:
            self.close()
            raise

    def _wait_for_node(self) -> None:
        deadline = time.monotonic() + START_GRACE_S
        while self._leader_pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise ControllerGone(f"{self.vehicle_id}: nobody subscribes to {self.namespace}/leader_pose "
                                     f"within {START_GRACE_S:g} s: is the controller's node running (same "
                                     "ROS_DOMAIN_ID)?")
            time.sleep(0.02)

    # -- ROS 2 side ---------------------------------------------------------------------------------

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_cmd(self, msg) -> None:
        with self._lock:
            self._cmd = (msg.twist.linear.x, msg.twist.angular.z)
            self._cmd_at = time.monotonic()

    def _on_depth(self, msg) -> None:
        with self._lock:
            self._depth = msg.data

    def _publish_formation(self, t: float) -> None:
        f = self.formation
        msg = self._pose_type()
        msg.header.stamp = _stamp(t)
        msg.header.frame_id = f"{ros_name(self.leader_id)}/base_link"
        p = msg.pose.position
        p.x, p.y, p.z = f.l_d * math.cos(f.alpha_d), -f.l_d * math.sin(f.alpha_d), -f.depth_offset
        msg.pose.orientation.w = 1.0
        self._formation_pub.publish(msg)

    # -- the agent's follower-controller interface --------------------------------------------------

    def observe_leader(self, sample: Pose) -> None:
        """A leader pose the modem delivered: on to the node, stamped with its own time."""
        self._last_sample = sample
        msg = self._pose_type()
        msg.header.stamp = _stamp(sample.t)
        msg.header.frame_id = MAP_FRAME
        p, q = msg.pose.position, msg.pose.orientation
        p.x, p.y, p.z = ned_to_enu(sample.x, sample.y, sample.z)
        q.x, q.y, q.z, q.w = attitude_ned_to_enu(0.0, 0.0, sample.psi)
        self._leader_pub.publish(msg)

    def set_formation(self, params: FormationParams) -> None:
        """A new slot: told to the node at once."""
        self.formation = params
        self._publish_formation(self._last_sample.t if self._last_sample is not None else 0.0)

    def reset_leader(self) -> None:
        """A new leader: its samples start afresh."""
        self._last_sample = None

    def set_leader(self, leader_id: str) -> None:
        """Whom it follows now: the formation message names it."""
        self.leader_id = leader_id
        self._publish_formation(0.0)

    def step(self, own: Pose, t: float) -> ControlOutput:
        """Publish the clock and the believed own pose, and take the node's newest references."""
        stamp = _stamp(t)
        if self._clock_pub is not None:
            self._clock_pub.publish(self._clock_type(clock=stamp))
        odom = self._odom
        odom.header.stamp = stamp
        pp, q = odom.pose.pose.position, odom.pose.pose.orientation
        pp.x, pp.y, pp.z = ned_to_enu(own.x, own.y, own.z)
        q.x, q.y, q.z, q.w = attitude_ned_to_enu(own.phi, own.theta, own.psi)
        self._odom_pub.publish(odom)
        with self._lock:
            cmd, depth, cmd_at = self._cmd, self._depth, self._cmd_at
        if cmd is None:
            now = time.monotonic()
            if self._first_step_at is None:
                self._first_step_at = now
            elif now - self._first_step_at > START_GRACE_S:
                raise ControllerGone(f"{self.vehicle_id}: no references on {self.namespace}/cmd within "
                                     f"{START_GRACE_S:g} s of the start: is the controller's node running?")
            command = AutopilotCommand(self.hold_speed, 0.0, own.z if depth is None else depth)
            mode = ControllerMode.NO_LEADER_DATA
        else:
            if time.monotonic() - cmd_at > self.cmd_timeout_s:
                raise ControllerGone(f"{self.vehicle_id}: no references on {self.namespace}/cmd for "
                                     f"{self.cmd_timeout_s:g} s: the formation controller is gone")
            command = AutopilotCommand(cmd[0], -cmd[1], own.z if depth is None else depth)
            mode = ControllerMode.TRACKING
        return ControlOutput(command, self._internals(t, mode, command))

    def _internals(self, t: float, mode: int, command: AutopilotCommand) -> ControllerInternals:
        """What the log records: the newest leader sample (not extrapolated: the node does that), its
        slot, the formation held and the references taken."""
        f = self.formation
        s = self._last_sample
        if s is None:
            est = (_NAN, _NAN, _NAN, _NAN, _NAN)
            des = (_NAN, _NAN, _NAN)
        else:
            est = (s.x, s.y, s.z, s.psi, t - s.t)
            des = (*slot_xy(s.x, s.y, s.psi, f.l_d, f.alpha_d), s.z + f.depth_offset)
        return ControllerInternals(t, mode, *est, *des, _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, f.l_d, f.alpha_d,
                                   *command)

    def close(self) -> None:
        """Stop spinning, destroy the node and shut its context down; safe to call twice."""
        if self._stop.is_set():
            return
        from rclpy.duration import Duration

        self._leader_pub.wait_for_all_acked(Duration(nanoseconds=round(ACK_TIMEOUT_S * 1e9)))
        self._stop.set()
        self._spinner.join(timeout=5)
        self._executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
