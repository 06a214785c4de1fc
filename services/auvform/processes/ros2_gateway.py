"""`auvsim ros2`: a run seen from ROS 2. Joins a running fleet from any host, as the recorder does.

It subscribes to what the recorder reads (telemetry, mission events, grants and final reports; never the
acoustic medium, so a lockstep run waits for it no more than for the recorder) and publishes, with
`auvform.transport.ros2`, every vehicle's true and believed odometry, the leader poses each
follower's modem delivered, `/clock` and the formation markers, in simulation-time order
(`auvform.ros.fleet_stream`). Odometry goes out at the control rate (every truth row), markers at the
mission's `recording.display_rate_hz`. Like the recorder, its work runs at background priority; in
a lockstep run it publishes only while the stepping pauses and after it has ended. It ends on its
own once the run has ended, after its subscribers have acknowledged everything (up to
ACK_TIMEOUT_S).

`auvsim run --ros2` starts one first, and the mission service (which starts the run) only once it is
subscribed (`start_gateway`, `wait_subscribed`), so a lockstep run is seen from its first tick.
"""

from __future__ import annotations

import argparse
import subprocess
import time

from auvform.config.schema import Mission
from auvform.errors import ConfigError
from auvform.messages import (
    EventKind,
    MessageError,
    decode_grant,
    decode_mission_event,
    decode_report,
)
from auvform.onboard.factory import ros2_namespace
from auvform.processes.common import (
    STOP_DEADLINE_S,
    StopFlag,
    announce_ready,
    log,
    read_ready_line,
    service_mission,
)
from auvform.processes.recorder_process import (
    QUIET_S,
    Inbox,
    RunEnd,
    background_priority,
    decode_telemetry,
    normal_priority,
)
from auvform.ros.conventions import ros_name
from auvform.ros.fleet_stream import FleetStream
from auvform.ros.install import require_rclpy
from auvform.subprocesses import CHILD_PREEXEC
from auvform.transport.zenoh_session import open_session
from auvform.vehicle.model_spec import Ros2Model

# The line the gateway prints on stdout once it is subscribed (`spawn_gateway` waits for it).
READY_LINE = "subscribed"
# Wall-clock bound on the gateway's start-up (importing rclpy, creating the node, subscribing).
START_TIMEOUT_S = 60.0
# At the end, how long to wait for subscribers to acknowledge what was published.
ACK_TIMEOUT_S = 5.0
# At the end, how long to wait for a subscriber of every vehicle's odometry that discovery has not
# matched yet (Fast DDS matches participants on one host within a second or so, but a loaded machine
# can take longer than a whole lockstep run).
DISCOVERY_LINGER_S = 5.0
# The most (payload bytes, undecoded) a lockstep run's gateway holds while the stepping goes: about
# 20 simulated minutes of 16 vehicles (10 Hz truth and controller rows, some 3 kB per vehicle-second);
# a longer run is published in bursts of that much.
HOLD_LIMIT_BYTES = 64 * 1024 * 1024


def ros2_sides(mission: Mission) -> list[str]:
    """The ids of the mission's vehicles with a ROS 2 side (a ROS 2 vehicle or formation controller)."""
    return [v.id for v in mission.vehicles if ros2_namespace(v) is not None]


def check_run(mission: Mission, args: argparse.Namespace) -> None:
    """What `auvsim run` needs for `--ros2` and for ROS 2 vehicles and controllers (ConfigError naming
    the problem)."""
    ros2 = ros2_sides(mission)
    if ros2 and not (args.realtime or mission.timing.mode == "realtime"):
        spec = mission.vehicle(ros2[0])
        where = "model.ros2" if isinstance(spec.model, Ros2Model) else "controller.kind"
        raise ConfigError(f"vehicles[{spec.id}].{where}", "a ROS 2 node runs in real time: run with "
                          "--realtime (and --rtf), or timing.mode: realtime")
    if ros2 and getattr(args, "ray_address", None):
        raise ConfigError("--ray-address", f"vehicles[{ros2[0]}] has a ROS 2 side: its agent runs on this "
                          "machine's ROS 2 graph, not on a Ray node")
    if getattr(args, "ros2", False):
        if args.transport == "inproc" or getattr(args, "ray_address", None):
            raise ConfigError("--ros2", "publishes a zenoh run on this machine: not with --transport inproc "
                              "or --ray-address")
        require_rclpy("--ros2")


def make_stream(mission: Mission) -> FleetStream:
    """The fleet stream of a mission: its vehicles, modem addresses, initial leaders and rates."""
    leaders = {f.id: f.leader for f in mission.followers if f.leader is not None}  # all (the schema)
    return FleetStream(mission.ids, {mission.address(v): v for v in mission.ids}, leaders,
                       mission.timing.control_dt_s, mission.recording.display_rate_hz)


def main(args: argparse.Namespace) -> int:
    """Entry point of `auvsim ros2`."""
    stop = StopFlag(exit_after_s=STOP_DEADLINE_S, role="ros2")
    mission, keys = service_mission(args)
    require_rclpy("auvsim ros2")
    from auvform.recording.display import BODY_DIAMETER_M, BODY_LENGTH_M, SLOT_DIAMETER_M
    from auvform.recording.style import rgb, vehicle_colors
    from auvform.transport.ros2 import FleetPublisher, MarkerStyle

    # The node first: DDS's threads start with it and keep normal priority (background_priority
    # lowers only the thread that calls it, and threads started later inherit it).
    # A ROS 2 vehicle publishes its own odometry, under its id when that is its namespace; and one
    # of them keeps the run's /clock, which this gateway, a batch of telemetry behind, must not.
    # (A ROS 2 formation controller's agent publishes NAMESPACE/odom too: what the vehicle believes.)
    own_odom = [v.id for v in mission.vehicles if ros2_namespace(v) == "/" + ros_name(v.id)]
    try:
        # The markers look like the log's scene: its colours and sizes.
        style = MarkerStyle({vid: rgb(c) for vid, c in vehicle_colors(mission.ids).items()},
                            BODY_LENGTH_M, BODY_DIAMETER_M, SLOT_DIAMETER_M)
        publisher = FleetPublisher(mission.ids, without_odom=own_odom, clock=not ros2_sides(mission),
                                   style=style)
    except ValueError as exc:  # two ids with one ROS 2 name
        raise ConfigError("vehicles", str(exc)) from None
    session = open_session("client", connect=args.connect, config_file=args.zenoh_config)
    inbox = Inbox(session, {"telemetry": keys.telemetry_all(), "events": keys.events(), "grant": keys.grant(),
                            "final": keys.final_all()},
                  recovering=frozenset({"telemetry", "events"}))
    ids_by_address = dict(enumerate(mission.ids))
    stream = make_stream(mission)
    end = RunEnd(set(mission.ids), mission.timing.rejoin_grace_s)
    rejected = 0
    # While a lockstep run steps (grants keep coming), what arrives is held as it came, undecoded, and
    # nothing is published: on a machine with no core to spare, every CPU second the gateway takes
    # is one the agents lack. It is taken in order once the stepping pauses for QUIET_S, once it
    # has ended, or once HOLD_LIMIT_BYTES are held. A realtime run is taken and published as it goes.
    lockstep = mission.timing.mode == "lockstep"
    held: list[tuple[str, str, bytes]] = []
    held_bytes = 0
    last_grant = time.monotonic()
    announce_ready([READY_LINE])
    background_priority()

    def handle(topic: str, key: str, data: bytes) -> None:
        nonlocal rejected
        try:
            if topic == "telemetry":
                stream.add(*decode_telemetry(data, key, ids_by_address))
            elif topic == "events":
                ev = decode_mission_event(data)
                end.on_event(ev)
                if ev.kind is EventKind.VEHICLE_LOST:
                    stream.lost(ev.vehicle, ev.t)
            elif topic == "grant":
                end.on_grant(decode_grant(data))
            elif topic == "final":
                rep = decode_report(data)
                if end.on_report(rep):
                    stream.finished(rep.vehicle)
        except MessageError:
            rejected += 1

    quiet_since = time.monotonic()
    try:
        while not stop.is_set and not end.done():
            item = inbox.get(timeout=0.05)
            now = time.monotonic()
            if item is not None:
                quiet_since = now
                if item[0] == "grant":
                    last_grant = now
                held.append(item)
                held_bytes += len(item[2])
            if lockstep and now - last_grant < QUIET_S and held_bytes < HOLD_LIMIT_BYTES:
                continue
            for taken in held:
                handle(*taken)
            held.clear()
            held_bytes = 0
            if item is None and now - quiet_since >= QUIET_S:
                stream.settle()
            publisher.publish(stream.release())
        normal_priority()
        for taken in held:
            handle(*taken)
        while (item := inbox.get(timeout=0.0 if stop.is_set else QUIET_S)) is not None:
            handle(*item)
        stream.settle()
        publisher.publish(stream.release(everything=True))
        publisher.wait_for_subscribers(DISCOVERY_LINGER_S)
        if not publisher.wait_for_acks(ACK_TIMEOUT_S):
            log("ros2", f"some subscribers did not acknowledge everything within {ACK_TIMEOUT_S:g} s")
    finally:
        normal_priority()
        inbox.close()
        session.close()
        publisher.close()
    if rejected:
        log("ros2", f"dropped {rejected} malformed message(s)")
    if stream.unresolved:
        log("ros2", f"{stream.unresolved} delivered pose(s) whose sender's telemetry never came")
    return 0


def start_gateway(argv: list[str], *, stderr=None) -> subprocess.Popen:
    """Start `auvsim ros2` (`argv`), in a session of its own, dying with the caller; `wait_subscribed`
    waits for it (importing rclpy takes seconds: the rest of the run can start meanwhile)."""
    return subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=stderr,
                            start_new_session=True, preexec_fn=CHILD_PREEXEC)


def wait_subscribed(proc: subprocess.Popen, *, timeout_s: float = START_TIMEOUT_S) -> None:
    """Wait until a gateway from `start_gateway` is subscribed. AuvsimError (and the gateway killed)
    if it exits or stays silent at start-up."""
    read_ready_line(proc, READY_LINE, name="the ROS 2 gateway", ready="subscribe", timeout_s=timeout_s)
