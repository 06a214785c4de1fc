"""What a run looks like from ROS 2, in simulation-time order, from the telemetry the recorder reads (pure).

The live ROS 2 gateway (`auvsim ros2`, `auvsim run --ros2`) feeds `FleetStream` the telemetry batches of
every vehicle as they come (agents run up to a lockstep window apart, and each batch covers
`telemetry_batch_ticks` ticks), and `release` hands back what to publish, in time order: a `Clock`
before anything stamped at a new time, then that time's `Odometry` (true, and believed where the
vehicle's navigation is modelled), the leader poses followers' modems delivered then (`DeliveredPose`,
stamped with the pose's own time) and, at every marker tick, the formation (`FormationMarkers`).
Everything is already ENU/FLU (REP 103) via `auvform.ros.conventions`; turning it into ROS 2 messages
is `auvform.transport.ros2`'s business.

A time is released once every vehicle still expected has sent everything up to it. A vehicle's
batches of one flush (truth first, then controller, modem and navigation rows) come one after the
other on one key, in order: so once its next truth batch has come, the previous flush is complete;
`settle` says the inbox has been quiet, so the latest flush is complete too. Vehicles the mission
dropped, and those that reported their end, are no longer waited for.

A delivered pose is the pose the sender's frame carried: its believed pose at the frame's time of
transmission where its navigation is modelled, its true pose otherwise, in the frame's float32
precision (`auvform.messages.AcousticFrame`). The frame's bytes are not read (only modems listen to
the medium); the sender's telemetry says the same thing.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from auvform.geometry import slot_position
from auvform.messages import BatchKind, ModemEventKind
from auvform.ros.conventions import attitude_ned_to_enu, body_frd_to_flu, ned_to_enu

Vector = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
"""(x, y, z, w)"""

# Frames are in flight for seconds at most (range / sound speed, plus airtime): a sender's poses are
# kept this long (simulation time) behind the released time for the deliveries still to come.
POSE_HISTORY_S = 120.0
# Times closer than this are one time (ticks are k * dt; marker ticks k / rate do not always hit them
# exactly in binary).
TIME_EPS = 1e-9


@dataclass(frozen=True, slots=True)
class Clock:
    """Simulation time has reached `t` (s): a `rosgraph_msgs/msg/Clock`."""

    t: float


@dataclass(frozen=True, slots=True)
class Odometry:
    """A vehicle's pose and velocity at `t`: position (ENU, m) and orientation (FLU body in ENU) in the
    map frame, linear and angular velocity (m/s, rad/s) in the FLU body frame. `believed`: what its
    navigation believes (yaw only, no velocity), with `position_sigma` its 1-sigma error per horizontal
    axis."""

    vehicle: str
    t: float
    position: Vector
    orientation: Quaternion
    linear: Vector = (0.0, 0.0, 0.0)
    angular: Vector = (0.0, 0.0, 0.0)
    believed: bool = False
    position_sigma: float = 0.0


@dataclass(frozen=True, slots=True)
class DeliveredPose:
    """A leader pose `follower`'s modem delivered at `t_delivered`, as the frame carried it: `leader`'s
    pose at `t_pose` (its time of transmission), ENU (yaw only)."""

    follower: str
    leader: str
    t_delivered: float
    t_pose: float
    position: Vector
    orientation: Quaternion


@dataclass(frozen=True, slots=True)
class VehicleMark:
    """A vehicle as drawn at a marker tick (where it was last seen; `dropped` once the mission lost it)."""

    vehicle: str
    position: Vector
    orientation: Quaternion
    dropped: bool


@dataclass(frozen=True, slots=True)
class SlotMark:
    """A follower's slot (ENU) in the formation it holds, with its own and its leader's positions."""

    follower: str
    leader: str
    slot: Vector
    follower_position: Vector
    leader_position: Vector


@dataclass(frozen=True, slots=True)
class FormationMarkers:
    """The formation at `t`: every vehicle seen so far, and every follower's slot and leader link."""

    t: float
    vehicles: tuple[VehicleMark, ...]
    slots: tuple[SlotMark, ...]


Publication = Clock | Odometry | DeliveredPose | FormationMarkers

# Order of items at one time: state first (truth, navigation, held formation, losses), then what
# depends on it.
_TRUTH, _BELIEVED, _HELD, _LOST, _DELIVERY = range(5)


@dataclass
class _Vehicle:
    """What the stream knows of one vehicle."""

    complete_t: float = -math.inf  # its telemetry is complete up to here
    latest_t: float = -math.inf  # its newest truth row
    pending_t: float = -math.inf  # the end of its latest truth batch
    done: bool = False  # lost, or reported its end: not waited for
    dropped: bool = False
    # Poses a frame of it would carry, by tick: truth, overridden by the believed pose where modelled.
    frame_poses: dict[int, tuple[float, float, float, float]] = field(default_factory=dict)
    believed_ticks: set[int] = field(default_factory=set)
    last_pose: tuple[float, float, float, float, float, float] | None = None  # x y z phi theta psi
    leader: str | None = None  # the leader its controller reports following
    held: tuple[float, float, float] | None = None  # l_d, alpha_d, desired depth


class FleetStream:
    """Telemetry in, time-ordered ROS 2 publications out (module docstring).

    `leaders` gives each follower's leader at the start (its controller's rows say it from then on);
    `addresses` maps modem addresses to vehicle ids; `dt` is the control period and `marker_rate_hz`
    the rate of the formation markers (simulation time).
    """

    def __init__(self, vehicles: Sequence[str], addresses: Mapping[int, str], leaders: Mapping[str, str],
                 dt: float, marker_rate_hz: float) -> None:
        self.ids = list(vehicles)
        self.id_by_address = dict(addresses)
        self._address = {vid: a for a, vid in self.id_by_address.items()}
        self.dt = dt
        self.marker_rate_hz = marker_rate_hz
        self._v = {vid: _Vehicle(leader=leaders.get(vid)) for vid in self.ids}
        self._followers = [vid for vid in self.ids if vid in leaders]
        self._heap: list[tuple[float, int, int, object]] = []
        self._order = itertools.count()
        self._clock = -math.inf
        self._next_marker = 0
        self._pruned_at = -math.inf
        self.unresolved = 0  # deliveries whose sender's pose was not known (sender lost early)
        # What the stream takes of each kind of telemetry (nothing of the others).
        self._take = {BatchKind.TRUTH: self.add_truth, BatchKind.CONTROLLER: self.add_controller,
                      BatchKind.MODEM: self.add_modem, BatchKind.NAVIGATION: self.add_navigation}

    @property
    def clock(self) -> float:
        """The simulation time released so far (-inf before anything)."""
        return self._clock

    # -- input -------------------------------------------------------------------------------------

    def _push(self, t: float, kind: int, item: object) -> None:
        heapq.heappush(self._heap, (t, kind, next(self._order), item))

    def _tick(self, t: float) -> int:
        return round(t / self.dt)

    def add(self, kind: BatchKind, vid: str, rows: np.ndarray) -> None:
        """Telemetry rows of one vehicle (one batch of `kind`, in time order)."""
        take = self._take.get(kind)
        if take is not None:
            take(vid, rows)

    def add_truth(self, vid: str, rows: np.ndarray) -> None:
        """TRUTH_DTYPE rows of one vehicle (one batch, in time order)."""
        v = self._v[vid]
        if len(rows) == 0:
            return
        v.complete_t = max(v.complete_t, v.pending_t)  # its previous flush is complete now
        for r in rows.tolist():
            t, x, y, z, phi, theta, psi, u, sway, w, p, q, r_ = r[:13]
            k = self._tick(t)
            if k not in v.believed_ticks:
                v.frame_poses[k] = (x, y, z, psi)
            if all(map(math.isfinite, r[:13])):
                odom = Odometry(vid, t, ned_to_enu(x, y, z), attitude_ned_to_enu(phi, theta, psi),
                                body_frd_to_flu(u, sway, w), body_frd_to_flu(p, q, r_))
                self._push(t, _TRUTH, (odom, (x, y, z, phi, theta, psi)))
        v.pending_t = max(v.pending_t, float(rows["t"][-1]))
        v.latest_t = max(v.latest_t, v.pending_t)

    def add_navigation(self, vid: str, rows: np.ndarray) -> None:
        """NAVIGATION_DTYPE rows of one vehicle: what it believes, and so what its frames carry."""
        v = self._v[vid]
        for t, x, y, z, psi, sigma, _fix in rows.tolist():
            k = self._tick(t)
            v.believed_ticks.add(k)
            v.frame_poses[k] = (x, y, z, psi)
            if all(map(math.isfinite, (t, x, y, z, psi))):
                self._push(t, _BELIEVED, Odometry(vid, t, ned_to_enu(x, y, z),
                                                  attitude_ned_to_enu(0.0, 0.0, psi),
                                                  believed=True, position_sigma=sigma))

    def add_controller(self, vid: str, rows: np.ndarray) -> None:
        """CONTROLLER_DTYPE rows of one follower: whom it follows and the formation it holds."""
        for t, leader, l_d, alpha_d, des_z in zip(rows["t"].tolist(), rows["leader"].tolist(),
                                                  rows["l_d"].tolist(), rows["alpha_d"].tolist(),
                                                  rows["des_z"].tolist(), strict=True):
            self._push(t, _HELD, (vid, self.id_by_address.get(leader), l_d, alpha_d, des_z))

    def add_modem(self, vid: str, rows: np.ndarray) -> None:
        """MODEM_EVENT_DTYPE rows of one vehicle's modem: its deliveries."""
        rows = rows[(rows["kind"] == ModemEventKind.DELIVERY) & (rows["receiver"] == self._address[vid])]
        for t, sender, t_tx in zip(rows["t"].tolist(), rows["sender"].tolist(), rows["t_tx"].tolist(),
                                   strict=True):
            sender_id = self.id_by_address.get(sender)
            if sender_id is not None:
                self._push(t, _DELIVERY, (vid, sender_id, t_tx))

    def lost(self, vid: str, t: float) -> None:
        """The mission dropped `vid` at `t`: no longer waited for, drawn as dropped from then on."""
        if vid in self._v:
            self._v[vid].done = True
            self._push(t, _LOST, vid)

    def finished(self, vid: str) -> None:
        """`vid` reported its end: no longer waited for (what it still sends is released with the rest)."""
        if vid in self._v:
            self._v[vid].done = True

    def settle(self) -> None:
        """Nothing has come for a while: every vehicle's latest flush is complete."""
        for v in self._v.values():
            v.complete_t = max(v.complete_t, v.latest_t)

    # -- output ------------------------------------------------------------------------------------

    def frontier(self) -> float:
        """Up to when everything has come: the oldest complete time of the vehicles still waited for
        (once none is, the newest complete time of any)."""
        waited = [v.complete_t for v in self._v.values() if not v.done]
        if waited:
            return min(waited)
        return max((v.complete_t for v in self._v.values()), default=-math.inf)

    def release(self, everything: bool = False) -> list[Publication]:
        """The publications due, in time order (`everything`: the run is over, release all)."""
        heap = self._heap
        end = max([self._clock, *(item[0] for item in heap)]) if everything else self.frontier()
        out: list[Publication] = []
        while True:
            next_t = heap[0][0] if heap else math.inf
            tm = self._next_marker / self.marker_rate_hz
            if tm <= end + TIME_EPS and tm < next_t - TIME_EPS:
                # Every item up to this marker tick is out: draw the formation as it stands.
                self._advance_clock(tm, out)
                out.append(self._markers(tm))
                self._next_marker += 1
            elif next_t <= end + TIME_EPS:
                self._advance_clock(next_t, out)
                _, kind, _, item = heapq.heappop(heap)
                self._apply(kind, item, out)
            else:
                break
        if self._clock - self._pruned_at > POSE_HISTORY_S:
            self._prune()
        return out

    def _advance_clock(self, t: float, out: list[Publication]) -> None:
        if t > self._clock + TIME_EPS:
            self._clock = t
            out.append(Clock(t))

    def _apply(self, kind: int, item: object, out: list[Publication]) -> None:
        # Each kind's item is what its `add_*` pushed.
        if kind == _TRUTH:
            odom, ned = cast(tuple[Odometry, tuple[float, float, float, float, float, float]], item)
            out.append(odom)
            self._v[odom.vehicle].last_pose = ned
        elif kind == _BELIEVED:
            out.append(cast(Odometry, item))
        elif kind == _HELD:
            vid, leader, l_d, alpha_d, des_z = cast(tuple[str, str | None, float, float, float], item)
            v = self._v[vid]
            v.leader = leader
            v.held = (l_d, alpha_d, des_z) if math.isfinite(l_d) and math.isfinite(alpha_d) else None
        elif kind == _LOST:
            self._v[cast(str, item)].dropped = True
        else:
            follower, sender, t_tx = cast(tuple[str, str, float], item)
            if sender != self._v[follower].leader:
                return  # heard, but not from its leader: not what its controller takes
            pose = self._v[sender].frame_poses.get(self._tick(t_tx))
            if pose is None:
                self.unresolved += 1
                return
            x, y, z, psi = (float(np.float32(c)) for c in pose)
            out.append(DeliveredPose(follower, sender, self._clock, t_tx, ned_to_enu(x, y, z),
                                     attitude_ned_to_enu(0.0, 0.0, psi)))

    def _markers(self, t: float) -> FormationMarkers:
        vehicles = []
        for vid in self.ids:
            v = self._v[vid]
            if v.last_pose is not None:
                x, y, z, phi, theta, psi = v.last_pose
                vehicles.append(VehicleMark(vid, ned_to_enu(x, y, z), attitude_ned_to_enu(phi, theta, psi),
                                            v.dropped))
        slots = []
        for fid in self._followers:
            f = self._v[fid]
            leader = self._v.get(f.leader) if f.leader is not None else None
            if (f.dropped or f.held is None or f.last_pose is None or leader is None
                    or leader.last_pose is None):
                continue
            l_d, alpha_d, des_z = f.held
            lx, ly, lz, _, _, lpsi = leader.last_pose
            sx, sy, sz = slot_position(lx, ly, lz, lpsi, l_d, alpha_d, 0.0)
            slot_z = des_z if math.isfinite(des_z) else float(sz)
            slots.append(SlotMark(fid, str(f.leader), ned_to_enu(float(sx), float(sy), slot_z),
                                  ned_to_enu(*f.last_pose[:3]), ned_to_enu(lx, ly, lz)))
        return FormationMarkers(t, tuple(vehicles), tuple(slots))

    def _prune(self) -> None:
        """Forget the poses of frames too old to be delivered still."""
        self._pruned_at = self._clock
        oldest = self._tick(self._clock - POSE_HISTORY_S)
        for v in self._v.values():
            for k in [k for k in v.frame_poses if k < oldest]:
                del v.frame_poses[k]
            v.believed_ticks = {k for k in v.believed_ticks if k >= oldest}
