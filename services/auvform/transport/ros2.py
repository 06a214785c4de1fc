"""The ROS 2 wire (rclpy, needs the `ros2` extra): the fleet's publications as ROS 2 messages.

`FleetPublisher` is one rclpy node that publishes what `auvform.ros.fleet_stream.FleetStream` releases,
with the topics, frames and units of `auvform.ros.conventions` (REP 103, REP 105), stamped in
simulation time:

- `/<id>/odom`, `/<id>/believed/odom`: `nav_msgs/msg/Odometry`, frame `map`, child `<id>/base_link`,
  twist in the child frame (the believed one carries the pose, yaw only, with its filter's position
  variance as the horizontal variances of the covariance, and no twist);
- `/<id>/leader_pose`: `geometry_msgs/msg/PoseStamped`, a leader pose the follower's modem delivered,
  stamped with the pose's own time (published when it was delivered: `/clock` minus the stamp is the
  age of that information);
- `/clock`: `rosgraph_msgs/msg/Clock`;
- `/formation/markers`: `visualization_msgs/msg/MarkerArray` (module `_markers`).

Every topic is reliable and transient-local with a deep history (`HISTORY_DEPTH`): a lockstep run
publishes its whole flight in seconds, and a subscriber asking for transient-local durability gets
what it missed while discovery matched it. Volatile and best-effort subscribers (RViz, rclpy's own
`/clock` subscription for `use_sim_time`) are compatible with it.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Odometry as OdometryMsg
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from auvform.ros.conventions import CLOCK_TOPIC, MAP_FRAME, MARKERS_TOPIC, ros_names, topics_for
from auvform.ros.fleet_stream import (
    Clock,
    DeliveredPose,
    FormationMarkers,
    Odometry,
    Publication,
    Quaternion,
    Vector,
)

# Messages each topic keeps for late (transient-local) subscribers: some 100 s of one vehicle at 10 Hz.
HISTORY_DEPTH = 1000
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=HISTORY_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Marker namespaces: live vehicles, dropped ones (where they were lost), followers' slots, and the
# leader-follower links.
NS_VEHICLES, NS_LABELS, NS_DROPPED, NS_SLOTS, NS_LINKS = "vehicles", "labels", "dropped", "slots", "links"
DROPPED_RGB = (0.5, 0.5, 0.5)
LINK_WIDTH_M = 0.05
LABEL_HEIGHT_M = 0.6


@dataclass(frozen=True)
class MarkerStyle:
    """How the markers look: each vehicle's colour (r, g, b in 0..1), the body's length and diameter
    and the slot's diameter (m). The gateway gives the log's (`auvform.recording`)."""

    colors: Mapping[str, tuple[float, float, float]] = field(default_factory=dict)
    body_length_m: float = 1.0
    body_diameter_m: float = 0.2
    slot_diameter_m: float = 0.5


def stamp(t: float) -> Time:
    """Simulation time `t` (s) as a ROS 2 time (whole nanoseconds, as in the MCAP log)."""
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def init_context(args: Sequence[str] = ()) -> Context:
    """A ROS 2 context of our own (not rclpy's global one), so that its shutdown is ours too."""
    context = Context()
    rclpy.init(args=list(args), context=context)
    return context


def _set_pose(target, position: Vector, orientation: Quaternion) -> None:
    target.position.x, target.position.y, target.position.z = position
    q = target.orientation
    q.x, q.y, q.z, q.w = orientation


def _color(rgb_: tuple[float, float, float], alpha: float) -> ColorRGBA:
    return ColorRGBA(r=float(rgb_[0]), g=float(rgb_[1]), b=float(rgb_[2]), a=alpha)


class FleetPublisher:
    """One rclpy node putting a run's publications on ROS 2 (module docstring).

    `vehicle_ids` are the mission's ids in mission order (their ROS 2 names by `ros_name`); `style`
    is how the markers look. `without_odom` are vehicles whose `/<id>/odom` someone else publishes (a
    ROS 2 vehicle whose namespace is its id); without `clock`, someone else publishes `/clock`.
    """

    def __init__(self, vehicle_ids: Sequence[str], *, node_name: str = "auvsim_gateway",
                 without_odom: Iterable[str] = (), clock: bool = True,
                 style: MarkerStyle | None = None) -> None:
        names = ros_names(vehicle_ids)  # ValueError if two ids would share a ROS 2 name
        self.context = init_context()
        self.node = rclpy.create_node(node_name, context=self.context, start_parameter_services=False)
        skip = set(without_odom)
        self._ids = list(vehicle_ids)
        self._index = {vid: i for i, vid in enumerate(self._ids)}
        self._style = style or MarkerStyle()
        self._names = names
        self._odom = {}
        self._odom_msg = {}
        self._believed: dict[str, Publisher] = {}  # made when a vehicle's first believed pose comes
        self._leader_pose: dict[str, Publisher] = {}  # made at a follower's first delivery
        for vid in self._ids:
            topics = topics_for(vid)
            msg = OdometryMsg()
            msg.header.frame_id = MAP_FRAME
            msg.child_frame_id = topics.base_link
            self._odom_msg[vid] = msg
            if vid not in skip:
                self._odom[vid] = self.node.create_publisher(OdometryMsg, topics.odom, QOS)
        self._clock = self.node.create_publisher(ClockMsg, CLOCK_TOPIC, QOS) if clock else None
        self._markers = self.node.create_publisher(MarkerArray, MARKERS_TOPIC, QOS)
        self.published = 0

    def publish(self, publications: Iterable[Publication]) -> None:
        """Publish each, in the order given."""
        for pub in publications:
            if isinstance(pub, Odometry):
                self._publish_odometry(pub)
            elif isinstance(pub, Clock):
                if self._clock is not None:
                    self._clock.publish(ClockMsg(clock=stamp(pub.t)))
            elif isinstance(pub, DeliveredPose):
                self._publish_delivered(pub)
            elif isinstance(pub, FormationMarkers):
                self._markers.publish(self._marker_array(pub))
            self.published += 1

    def _publish_odometry(self, odom: Odometry) -> None:
        vid = odom.vehicle
        if odom.believed:
            publisher = self._believed.get(vid)
            if publisher is None:
                publisher = self._believed[vid] = self.node.create_publisher(
                    OdometryMsg, topics_for(vid).believed_odom, QOS)
        else:
            publisher = self._odom.get(vid)
            if publisher is None:
                return
        msg = self._odom_msg[vid]  # reused: rclpy serialises at publish
        msg.header.stamp = stamp(odom.t)
        _set_pose(msg.pose.pose, odom.position, odom.orientation)
        lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
        lin.x, lin.y, lin.z = odom.linear
        ang.x, ang.y, ang.z = odom.angular
        variance = odom.position_sigma ** 2
        cov = msg.pose.covariance
        cov[0] = cov[7] = variance  # x and y: the navigation filter's sigma is per horizontal axis
        publisher.publish(msg)

    def _publish_delivered(self, pose: DeliveredPose) -> None:
        publisher = self._leader_pose.get(pose.follower)
        if publisher is None:
            publisher = self._leader_pose[pose.follower] = self.node.create_publisher(
                PoseStamped, topics_for(pose.follower).leader_pose, QOS)
        msg = PoseStamped()
        msg.header.stamp = stamp(pose.t_pose)
        msg.header.frame_id = MAP_FRAME
        _set_pose(msg.pose, pose.position, pose.orientation)
        publisher.publish(msg)

    def _marker(self, ns: str, vid: str, kind: int, t: float, rgb_: tuple[float, float, float],
                alpha: float = 1.0) -> Marker:
        m = Marker()
        m.header.frame_id = MAP_FRAME
        m.header.stamp = stamp(t)
        m.ns = ns
        m.id = self._index[vid]
        m.type = kind
        m.action = Marker.ADD
        m.color = _color(rgb_, alpha)
        m.pose.orientation.w = 1.0
        return m

    def _color_of(self, vid: str) -> tuple[float, float, float]:
        return self._style.colors.get(vid, DROPPED_RGB)

    def _marker_array(self, fm: FormationMarkers) -> MarkerArray:
        """The formation at one time: a DELETEALL, then every vehicle (body and label; dropped ones
        grey, in their own namespace), every follower's slot and its leader-follower link."""
        clear = Marker()
        clear.header.frame_id = MAP_FRAME
        clear.header.stamp = stamp(fm.t)
        clear.action = Marker.DELETEALL
        markers = [clear]
        for v in fm.vehicles:
            color = DROPPED_RGB if v.dropped else self._color_of(v.vehicle)
            body = self._marker(NS_DROPPED if v.dropped else NS_VEHICLES, v.vehicle, Marker.CUBE, fm.t, color)
            _set_pose(body.pose, v.position, v.orientation)
            style = self._style
            body.scale.x, body.scale.y = style.body_length_m, style.body_diameter_m
            body.scale.z = style.body_diameter_m
            label = self._marker(NS_LABELS, v.vehicle, Marker.TEXT_VIEW_FACING, fm.t, color)
            e, n, u = v.position
            label.pose.position.x, label.pose.position.y, label.pose.position.z = e, n, u + 1.0
            label.scale.z = LABEL_HEIGHT_M
            label.text = f"{v.vehicle} (dropped)" if v.dropped else v.vehicle
            markers += [body, label]
        for s in fm.slots:
            color = self._color_of(s.follower)
            slot = self._marker(NS_SLOTS, s.follower, Marker.SPHERE, fm.t, color, 0.4)
            slot.pose.position.x, slot.pose.position.y, slot.pose.position.z = s.slot
            slot.scale.x = slot.scale.y = slot.scale.z = self._style.slot_diameter_m
            link = self._marker(NS_LINKS, s.follower, Marker.LINE_LIST, fm.t, color, 0.8)
            link.scale.x = LINK_WIDTH_M
            link.points = [Point(x=p[0], y=p[1], z=p[2]) for p in (s.leader_position, s.follower_position)]
            markers += [slot, link]
        return MarkerArray(markers=markers)

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Wait until every vehicle's odometry has a subscriber, and every subscriber the graph knows
        of is matched to its publisher (False if not within `timeout_s`). A lockstep run can end
        before discovery has matched a subscriber that was there from the start, or one of a
        publisher created late in the run (a follower's first delivered pose); once matched, it gets
        the transient-local history."""
        deadline = time.monotonic() + timeout_s
        publishers = [*self._odom.values(), *self._believed.values(), *self._leader_pose.values(),
                      self._markers]
        while (any(p.get_subscription_count() == 0 for p in self._odom.values())
               or any(p.get_subscription_count() < self.node.count_subscribers(p.topic_name)
                      for p in publishers)):
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)
        return True

    def wait_for_acks(self, timeout_s: float) -> bool:
        """Wait until every reliable subscriber has acknowledged everything published (False if some
        had not within `timeout_s` in all)."""
        deadline = time.monotonic() + timeout_s
        publishers = [*self._odom.values(), *self._believed.values(), *self._leader_pose.values(),
                      self._markers, *([self._clock] if self._clock is not None else [])]
        for publisher in publishers:
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=round(left * 1e9))):
                return False
        return True

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.node.destroy_node()
        self.context.try_shutdown()
