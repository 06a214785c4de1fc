"""FleetStream: telemetry batches in any order become time-ordered publications (no ROS 2 needed)."""

from __future__ import annotations

import math

import numpy as np

from auvform.messages import CONTROLLER_DTYPE, MODEM_EVENT_DTYPE, TRUTH_DTYPE, ModemEventKind
from auvform.ros.fleet_stream import Clock, DeliveredPose, FleetStream, FormationMarkers, Odometry

DT = 0.1


def truth(k0: int, k1: int, x0: float = 0.0, y: float = 0.0) -> np.ndarray:
    """Truth rows of ticks k0..k1-1 of a vehicle going north at 1 m/s from (x0, y)."""
    rows = np.zeros(k1 - k0, dtype=TRUTH_DTYPE)
    rows["t"] = np.arange(k0, k1) * DT
    rows["x"] = x0 + rows["t"] * 1.0
    rows["y"] = y
    rows["z"] = 5.0
    rows["u"] = 1.0
    return rows


def controller(k0: int, k1: int, leader: int) -> np.ndarray:
    rows = np.zeros(k1 - k0, dtype=CONTROLLER_DTYPE)
    rows["t"] = np.arange(k0, k1) * DT
    rows["leader"] = leader
    rows["l_d"] = 4.0
    rows["alpha_d"] = math.pi / 2
    rows["des_z"] = 5.0
    return rows


def delivery(t: float, sender: int, receiver: int, t_tx: float) -> np.ndarray:
    rows = np.zeros(1, dtype=MODEM_EVENT_DTYPE)
    rows[0] = (t, ModemEventKind.DELIVERY, 0, sender, receiver, 0, t_tx, t - t_tx, 0.1)
    return rows


def stream(**kw) -> FleetStream:
    return FleetStream(["L", "f", "g"], {0: "L", 1: "f", 2: "g"}, {"f": "L", "g": "L"}, DT,
                       kw.get("rate", 2.0))


def times(pubs, kind) -> list[float]:
    return [p.t for p in pubs if isinstance(p, kind)]


def test_nothing_is_released_before_every_vehicle_has_completed_a_time() -> None:
    s = stream()
    s.add_truth("L", truth(0, 50))
    s.add_truth("f", truth(0, 50))
    assert s.release() == []  # g has said nothing: the stream waits for it
    s.add_truth("g", truth(0, 50))
    assert s.release() == []  # every vehicle's first flush may still have rows to come
    for vid in ("L", "f", "g"):
        s.add_truth(vid, truth(50, 100))
    pubs = s.release()
    assert times(pubs, Clock) == [k * DT for k in range(50)]  # up to the end of the first flush
    assert [p.vehicle for p in pubs if isinstance(p, Odometry)][:3] == ["L", "f", "g"]
    s.settle()
    assert times(s.release(), Clock)[-1] == 99 * DT


def test_publications_come_in_time_order_whatever_order_batches_arrive_in() -> None:
    s = stream(rate=1.0)
    s.add_truth("g", truth(0, 30))
    s.add_truth("g", truth(30, 60))
    s.add_truth("L", truth(0, 30))
    s.add_truth("f", truth(0, 30))
    first = s.release()
    s.add_truth("f", truth(30, 60))
    s.add_truth("L", truth(30, 60))
    s.settle()
    pubs = first + s.release()
    stamps = [p.t for p in pubs if isinstance(p, Clock | Odometry | FormationMarkers)]
    assert stamps == sorted(stamps)
    clocks = times(pubs, Clock)
    assert clocks == sorted(set(clocks)) and len(clocks) == 60
    assert sum(isinstance(p, Odometry) for p in pubs) == 3 * 60
    # Markers at 1 Hz of simulation time, after everything stamped at or before them.
    assert times(pubs, FormationMarkers) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_odometry_is_enu_with_flu_twist() -> None:
    s = stream()
    rows = truth(0, 1)
    rows["psi"], rows["v"], rows["r"] = 0.3, 0.2, 0.1
    for vid in ("L", "f", "g"):
        s.add_truth(vid, rows)
    s.settle()
    odom = next(p for p in s.release() if isinstance(p, Odometry))
    assert odom.position == (0.0, 0.0, -5.0)
    assert odom.linear == (1.0, -0.2, -0.0) and odom.angular == (0.0, -0.0, -0.1)
    yaw = 2 * math.atan2(odom.orientation[2], odom.orientation[3])
    assert math.isclose(yaw, math.pi / 2 - 0.3)


def test_a_delivered_pose_is_the_leaders_frame_from_its_leader_only() -> None:
    s = stream()
    s.add_truth("L", truth(0, 20, x0=0.123456789))
    s.add_truth("f", truth(0, 20, y=4.0))
    s.add_truth("g", truth(0, 20, y=-4.0))
    s.add_controller("f", controller(0, 20, leader=0))
    s.add_controller("g", controller(0, 20, leader=0))
    s.add_modem("f", np.concatenate([delivery(0.75, 0, 1, 0.4), delivery(0.8, 2, 1, 0.5)]))  # L's, g's
    s.settle()
    delivered = [p for p in s.release() if isinstance(p, DeliveredPose)]
    assert len(delivered) == 1
    d = delivered[0]
    assert (d.follower, d.leader, d.t_pose) == ("f", "L", 0.4)
    assert math.isclose(d.t_delivered, 0.75)
    # The leader's pose at 0.4 s in the frame's float32, in ENU.
    assert d.position == (0.0, float(np.float32(0.123456789 + 0.4)), -5.0)
    assert d.position[1] != 0.123456789 + 0.4


def test_a_lost_vehicle_is_not_waited_for_and_is_drawn_dropped() -> None:
    s = stream(rate=1.0)
    for vid in ("L", "f", "g"):
        s.add_truth(vid, truth(0, 20))
    s.add_controller("f", controller(0, 20, leader=0))
    s.add_controller("g", controller(0, 20, leader=0))
    s.settle()
    s.release()
    s.lost("g", 2.0)
    for vid in ("L", "f"):
        s.add_truth(vid, truth(20, 40))
    s.add_controller("f", controller(20, 40, leader=0))
    s.settle()
    pubs = s.release()
    assert times(pubs, Clock)[-1] == 39 * DT  # g, dropped, holds nothing up
    markers = [p for p in pubs if isinstance(p, FormationMarkers)]
    last = markers[-1]
    assert {(v.vehicle, v.dropped) for v in last.vehicles} == {("L", False), ("f", False), ("g", True)}
    assert [slot.follower for slot in last.slots] == ["f"]  # a dropped follower has no slot
    slot = last.slots[0]
    assert slot.leader == "L"
    # The slot is l_d = 4 m to starboard of the leader heading north: east of it (ENU x).
    assert math.isclose(slot.slot[0] - slot.leader_position[0], 4.0)
    assert math.isclose(slot.slot[1], slot.leader_position[1], abs_tol=1e-9)


def test_everything_is_released_at_the_end() -> None:
    s = stream()
    s.add_truth("L", truth(0, 10))
    s.add_truth("f", truth(0, 5))
    assert s.release() == []
    pubs = s.release(everything=True)
    assert times(pubs, Clock)[-1] == 9 * DT
    assert sum(isinstance(p, Odometry) for p in pubs) == 15
