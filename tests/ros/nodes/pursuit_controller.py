"""A small pursuit formation controller as a ROS 2 node, written against the ROS 2 controller
interface alone (docs/ros2.md, part 3): no auvsim code.

It hears the leader poses the follower's modem delivered (`NS/leader_pose`, stamped with their own
time), the follower's own pose (`NS/odom`) and its slot in the leader's body frame (`NS/formation`,
frame `<leader>/base_link`, FLU). At each own pose it predicts the leader to that pose's time from its
last two samples (constant velocity), places the slot, and steers at a point LOOKAHEAD_M ahead of
the slot along the leader's heading, at the leader's speed plus a gain on the along-track error;
it publishes `NS/cmd` (TwistStamped: surge, yaw rate positive left) and `NS/cmd_depth`.

    python pursuit_controller.py NS U_MIN U_MAX R_MAX [HEARD]

On SIGINT it writes the stamps (ns) of every leader pose it heard to HEARD, one a line.
"""

from __future__ import annotations

import math
import sys

import rclpy
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

LOOKAHEAD_M = 8.0
K_YAW = 1.0
K_ALONG = 0.2


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def main() -> None:
    ns = sys.argv[1]
    u_min, u_max, r_max = map(float, sys.argv[2:5])
    heard_path = sys.argv[5] if len(sys.argv) > 5 else None
    heard: list[int] = []
    rclpy.init()
    node = rclpy.create_node("pursuit_controller")
    leader: list[tuple[float, float, float, float, float]] = []  # t, x, y, z, yaw (ENU)
    slot = {"offset": None}
    cmd_pub = node.create_publisher(TwistStamped, f"{ns}/cmd", 10)
    depth_pub = node.create_publisher(Float64, f"{ns}/cmd_depth", 10)

    def on_leader(msg: PoseStamped) -> None:
        p = msg.pose.position
        heard.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        leader.append((_t(msg.header.stamp), p.x, p.y, p.z, _yaw(msg.pose.orientation)))
        del leader[:-2]

    def on_formation(msg: PoseStamped) -> None:
        p = msg.pose.position
        slot["offset"] = (p.x, p.y, p.z)

    def on_odom(msg: Odometry) -> None:
        if len(leader) < 2 or slot["offset"] is None:
            return
        (t0, x0, y0, _, _), (t1, x1, y1, z1, yaw_l) = leader
        now = _t(msg.header.stamp)
        vx, vy = ((x1 - x0) / (t1 - t0), (y1 - y0) / (t1 - t0)) if t1 > t0 else (0.0, 0.0)
        lx, ly = x1 + vx * (now - t1), y1 + vy * (now - t1)
        ox, oy, oz = slot["offset"]
        c, s = math.cos(yaw_l), math.sin(yaw_l)
        sx, sy = lx + c * ox - s * oy, ly + s * ox + c * oy
        p = msg.pose.pose.position
        yaw = _yaw(msg.pose.pose.orientation)
        tx, ty = sx + LOOKAHEAD_M * c, sy + LOOKAHEAD_M * s
        err = math.remainder(math.atan2(ty - p.y, tx - p.x) - yaw, 2 * math.pi)
        along = (sx - p.x) * c + (sy - p.y) * s
        cmd = TwistStamped()
        cmd.header.stamp = msg.header.stamp
        cmd.twist.linear.x = max(u_min, min(u_max, math.hypot(vx, vy) + K_ALONG * along))
        cmd.twist.angular.z = max(-r_max, min(r_max, K_YAW * err))
        cmd_pub.publish(cmd)
        depth_pub.publish(Float64(data=-(z1 + oz)))

    node.create_subscription(PoseStamped, f"{ns}/leader_pose", on_leader, 100)
    node.create_subscription(Odometry, f"{ns}/odom", on_odom, 10)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(PoseStamped, f"{ns}/formation", on_formation, latched)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # Ctrl-C or SIGTERM: rclpy's own handlers shut the context down
    finally:
        if heard_path is not None:
            with open(heard_path, "w") as f:
                f.writelines(f"{stamp}\n" for stamp in heard)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
