"""A vehicle whose body is outside the simulator, driven over ROS 2 (the `ros2` extra; docs/ros2.md).

`Ros2Vehicle` offers what the agent needs of a vehicle, as `FmuVehicle` does, over the ROS 2
interface of `auvform.vehicle.model_spec.Ros2Model`:

- `set_inputs(u_ref, r_ref, z_ref)` at each control tick publishes `/clock` (simulation time, if
  this vehicle keeps the clock), then `NAMESPACE/cmd` (geometry_msgs/TwistStamped: twist.linear.x
  the surge speed in m/s, twist.angular.z the yaw rate in rad/s, REP 103: positive turns left, so
  -r_ref of our NED rate) and `NAMESPACE/cmd_depth` (std_msgs/Float64, m, positive down), stamped
  with the tick's simulation time;
- `state_tuple()` and `pose()` are the newest `NAMESPACE/odom` (nav_msgs/Odometry, frame `map` ENU,
  child FLU, twist in the child frame) in NED/FRD, as an FMU's outputs are;
- `step(dt)` advances simulation time only: the body moves by itself, in real time.

The node is spun on a thread of its own, so the newest odometry is always at hand. No odometry for
the model's `odom_timeout_s` (wall clock) raises `VehicleGone`: the agent process ends, and the run
drops the vehicle as it drops one whose process died. Subscriptions are best-effort (they match
reliable and best-effort publishers alike); what we publish is reliable, which any subscriber matches.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any

from auvform.errors import VehicleLost
from auvform.ros.conventions import (
    CLOCK_TOPIC,
    MAP_FRAME,
    attitude_enu_to_ned,
    body_frd_to_flu,
    enu_to_ned,
    ros_name,
)
from auvform.state import BodyVelocity, Pose
from auvform.vehicle.model_spec import Ros2Model

# A ROS 2 vehicle reports no actuator positions: the truth rows' rudder, stern and rpm are 0.
_NO_ACTUATORS = (0.0, 0.0, 0.0)
# How far (m) the first odometry may be from the mission's `initial` before a warning says so.
INITIAL_TOLERANCE_M = 1.0


class VehicleGone(VehicleLost):
    """A ROS 2 vehicle stopped publishing its odometry, never started, or publishes one it cannot read."""


def _stamp(t: float) -> Any:  # a builtin_interfaces/Time (ROS messages are untyped)
    from builtin_interfaces.msg import Time

    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


class Ros2Vehicle:
    """One vehicle outside the simulator, behind ROS 2 topics (module docstring).

    Waits (up to the model's `start_timeout_s`) for the vehicle's first odometry. `clock`: this one
    publishes `/clock` (one vehicle of a run does). `initial` is the NED (x, y, z) where the mission
    expects it (a warning if it is not there).
    """

    def __init__(self, model: Ros2Model, *, instance_name: str, clock: bool = True,
                 initial: tuple[float, float, float] | None = None) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64

        self.model = model
        self.instance_name = instance_name
        ns = model.namespace
        self._time = 0.0
        self._newest = None
        self._received_at = -math.inf
        self._lock = threading.Lock()
        self.context = Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node(f"auvsim_{ros_name(instance_name)}", context=self.context,
                                      start_parameter_services=False)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._cmd_pub = self.node.create_publisher(TwistStamped, f"{ns}/cmd", reliable)
        self._depth_pub = self.node.create_publisher(Float64, f"{ns}/cmd_depth", reliable)
        self._clock_pub = self.node.create_publisher(Clock, CLOCK_TOPIC, reliable) if clock else None
        self._cmd = TwistStamped()
        self._cmd.header.frame_id = f"{ns.strip('/')}/base_link"
        self._depth = Float64()
        self._clock_msg = Clock()
        self.node.create_subscription(Odometry, f"{ns}/odom", self._on_odom,
                                      QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._stop = threading.Event()
        self._spinner = threading.Thread(target=self._spin, name=f"ros2-{instance_name}", daemon=True)
        self._spinner.start()
        try:
            self._wait_first(initial)
        except BaseException:
            self.close()
            raise

    # -- ROS 2 side ---------------------------------------------------------------------------------

    def _spin(self) -> None:
        while not self._stop.is_set():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_odom(self, msg: Any) -> None:  # a nav_msgs/Odometry
        with self._lock:
            self._newest = msg
            self._received_at = time.monotonic()

    def _wait_first(self, initial: tuple[float, float, float] | None) -> None:
        topic = f"{self.model.namespace}/odom"
        deadline = time.monotonic() + self.model.start_timeout_s
        while self._newest is None:
            if time.monotonic() > deadline:
                raise VehicleGone(f"{self.instance_name}: no odometry on {topic} within "
                                  f"{self.model.start_timeout_s:g} s: is the vehicle's node running (same "
                                  "ROS_DOMAIN_ID)?")
            time.sleep(0.02)
        frame = self._newest.header.frame_id
        if frame != MAP_FRAME:
            raise VehicleGone(f"{self.instance_name}: {topic} is in frame {frame!r}: expected {MAP_FRAME!r} "
                              "(ENU, REP 105)")
        if initial is not None:
            x, y, z = self.state_tuple()[:3]
            off = math.dist((x, y, z), initial)
            if off > INITIAL_TOLERANCE_M:
                print(f"[{self.instance_name}] warning: the vehicle is {off:.1f} m from the mission's "
                      f"initial position (NED {initial[0]:g}, {initial[1]:g}, {initial[2]:g})",
                      file=sys.stderr, flush=True)

    # -- the agent's vehicle interface ---------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulation time (s) of the vehicle's next tick."""
        return self._time

    def set_inputs(self, u_ref: float, r_ref: float, z_ref: float) -> None:
        """Publish this tick's clock and references (module docstring)."""
        stamp = _stamp(self._time)
        if self._clock_pub is not None:
            self._clock_msg.clock = stamp
            self._clock_pub.publish(self._clock_msg)
        cmd = self._cmd
        cmd.header.stamp = stamp
        cmd.twist.linear.x = float(u_ref)
        cmd.twist.angular.z = float(-r_ref)  # NED yaw rate (clockwise) as REP 103's (counter-clockwise)
        self._cmd_pub.publish(cmd)
        self._depth.data = float(z_ref)
        self._depth_pub.publish(self._depth)

    def step(self, dt: float) -> None:
        """Advance simulation time by `dt` (the body moves in real time by itself)."""
        self._time += dt

    def _odometry(self) -> Any:  # the newest nav_msgs/Odometry
        with self._lock:
            msg, received_at = self._newest, self._received_at
        if time.monotonic() - received_at > self.model.odom_timeout_s:
            raise VehicleGone(f"{self.instance_name}: no odometry on {self.model.namespace}/odom for "
                              f"{self.model.odom_timeout_s:g} s: the vehicle is gone")
        return msg

    def state_tuple(self) -> tuple[float, ...]:
        """x y z phi theta psi u v w p q r (NED/FRD, SI) of the newest odometry, then 0 for the actuators."""
        msg = self._odometry()
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        x, y, z = enu_to_ned(p.x, p.y, p.z)
        try:
            phi, theta, psi = attitude_enu_to_ned(q.x, q.y, q.z, q.w)
        except ValueError as e:
            raise VehicleGone(f"{self.instance_name}: {self.model.namespace}/odom: {e}: the driver must "
                              "publish the vehicle's orientation") from None
        psi = math.atan2(math.sin(psi), math.cos(psi))
        u, v, w = body_frd_to_flu(lin.x, lin.y, lin.z)
        rp, rq, rr = body_frd_to_flu(ang.x, ang.y, ang.z)
        return (x, y, z, phi, theta, psi, u, v, w, rp, rq, rr, *_NO_ACTUATORS)

    def pose(self) -> Pose:
        """The newest NED pose, at the vehicle's simulation time."""
        x, y, z, phi, theta, psi = self.state_tuple()[:6]
        return Pose(self._time, x, y, z, psi, phi, theta)

    def velocity(self) -> BodyVelocity:
        """The newest body-frame velocity (forward-right-down)."""
        return BodyVelocity(*self.state_tuple()[6:12])

    def close(self) -> None:
        """Stop spinning, destroy the node and shut its context down; safe to call twice."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._spinner.join(timeout=5)
        self._executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
