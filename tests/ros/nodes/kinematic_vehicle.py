"""A small kinematic vehicle as a ROS 2 node, written against the ROS 2 vehicle interface alone
(docs/ros2.md, part 2), as a team's own simulator would be: no auvsim code.

It takes `NS/cmd` (geometry_msgs/TwistStamped: surge speed, yaw rate, REP 103) and `NS/cmd_depth`
(std_msgs/Float64, m, positive down), and follows simulation time from `/clock`: at each clock tick it
moves by the time elapsed (surge towards the command at most MAX_ACCEL, yaw at the commanded rate, depth
as a first-order lag) and publishes `NS/odom` (nav_msgs/Odometry, frame `map` ENU, child FLU, twist in
the child frame) stamped with that time. A wall-clock timer also publishes the current state, so the
simulator sees the vehicle before its clock starts.

    python kinematic_vehicle.py NS EAST NORTH DEPTH YAW SPEED [QUATERNION_SCALE]

QUATERNION_SCALE (default 1) multiplies the orientation quaternion, to play a driver whose quaternion
is off unit length (or, with 0, one that leaves the orientation unset).
"""

from __future__ import annotations

import math
import sys

import rclpy
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

MAX_ACCEL = 0.5  # m/s^2
DEPTH_TAU_S = 5.0


def main() -> None:
    ns, east, north, depth, yaw, speed = sys.argv[1], *map(float, sys.argv[2:7])
    q_scale = float(sys.argv[7]) if len(sys.argv) > 7 else 1.0
    rclpy.init()
    node = rclpy.create_node("kinematic_vehicle")
    state = {"x": east, "y": north, "z": -depth, "yaw": yaw, "u": speed, "w": 0.0, "t": None,
             "u_cmd": speed, "r_cmd": 0.0, "z_cmd": depth}
    odom_pub = node.create_publisher(Odometry, f"{ns}/odom", 10)

    def publish(stamp) -> None:
        msg = Odometry()
        msg.header.frame_id = "map"
        msg.child_frame_id = f"{ns.strip('/')}/base_link"
        if stamp is not None:
            msg.header.stamp = stamp
        msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (
            state["x"], state["y"], state["z"])
        msg.pose.pose.orientation.z = q_scale * math.sin(state["yaw"] / 2)
        msg.pose.pose.orientation.w = q_scale * math.cos(state["yaw"] / 2)
        msg.twist.twist.linear.x = state["u"]
        msg.twist.twist.linear.z = state["w"]
        msg.twist.twist.angular.z = state["r_cmd"]
        odom_pub.publish(msg)

    def on_cmd(msg: TwistStamped) -> None:
        state["u_cmd"], state["r_cmd"] = msg.twist.linear.x, msg.twist.angular.z

    def on_depth(msg: Float64) -> None:
        state["z_cmd"] = msg.data

    def on_clock(msg: Clock) -> None:
        t = msg.clock.sec + msg.clock.nanosec * 1e-9
        last = state["t"]
        state["t"] = t
        dt = 0.0 if last is None else t - last
        if 0.0 < dt < 1.0:
            du = max(-MAX_ACCEL * dt, min(MAX_ACCEL * dt, state["u_cmd"] - state["u"]))
            state["u"] += du
            state["yaw"] += state["r_cmd"] * dt
            state["x"] += state["u"] * math.cos(state["yaw"]) * dt
            state["y"] += state["u"] * math.sin(state["yaw"]) * dt
            dz_up = (-state["z_cmd"] - state["z"]) * (1.0 - math.exp(-dt / DEPTH_TAU_S))
            state["z"] += dz_up
            state["w"] = dz_up / dt
        publish(msg.clock)

    node.create_subscription(TwistStamped, f"{ns}/cmd", on_cmd, 10)
    node.create_subscription(Float64, f"{ns}/cmd_depth", on_depth, 10)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Clock, "/clock", on_clock, best_effort)
    node.create_timer(0.1, lambda: publish(None) if state["t"] is None else None)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C or SIGTERM: rclpy's own handlers shut the context down
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
