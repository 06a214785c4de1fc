"""Foxglove display messages (ENU) built from NED truth, decimated to a display rate of simulation time.

Poses and transforms of a vehicle come from its own truth alone. The scene draws every vehicle and
every follower's slot at one display tick, so it needs every vehicle's truth and every follower's
controller row for that tick; batches of different vehicles arrive in any order, so samples wait in
a small buffer until the tick is complete (or `SCENE_LAG_S` of simulation time behind the newest
sample, so that a vehicle that stopped reporting does not freeze the scene). The scene is thus a
function of the telemetry alone, whatever order it arrived in.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auvform.formation import FormationSchedule
from auvform.geometry import slot_position
from auvform.messages import BatchKind
from auvform.recording import topics
from auvform.recording.encode import dumps_finite
from auvform.recording.frames import ned_euler_to_enu_quaternion, ned_to_enu
from auvform.recording.schemas import LOG_LEVELS

# A REMUS 100: 1.6 m long, 0.19 m in diameter.
BODY_LENGTH_M = 1.6
BODY_DIAMETER_M = 0.19
SLOT_DIAMETER_M = 0.5
# How far (simulation time) behind the newest truth a scene waits for vehicles still to report.
SCENE_LAG_S = 30.0
# Tolerance on tick boundaries: 0.1 s ticks do not add up to exact multiples of 0.5 s in binary.
_TICK_EPS = 1e-6

Json = dict[str, Any]
Sample = tuple[float, float, float, float, float, float, float]
"""(t, x, y, z, phi, theta, psi) of one vehicle, NED."""


@dataclass(frozen=True, slots=True)
class DisplayMessage:
    """One encoded message for a Foxglove display topic."""

    topic: str
    schema: str
    log_time_ns: int
    data: bytes


def to_ns(t: float) -> int:
    """Simulation seconds as integer nanoseconds (MCAP log time)."""
    return round(t * 1e9)


def stamp(t: float) -> Json:
    """Foxglove time {sec, nsec} of simulation time `t` (s)."""
    sec, nsec = divmod(to_ns(t), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def enu_pose(x: float, y: float, z: float, phi: float, theta: float, psi: float) -> Json:
    """A foxglove.Pose (ENU position, ENU/FLU orientation) of a NED pose."""
    e, n, u = ned_to_enu(x, y, z)
    qx, qy, qz, qw = ned_euler_to_enu_quaternion(phi, theta, psi)
    return {"position": {"x": e, "y": n, "z": u}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}


def pose_in_frame(t: float, pose: Json) -> Json:
    """A foxglove.PoseInFrame in the world frame."""
    return {"timestamp": stamp(t), "frame_id": topics.WORLD_FRAME, "pose": pose}


def frame_transform(t: float, vehicle_id: str, pose: Json) -> Json:
    """A foxglove.FrameTransform placing the vehicle's frame in the world frame."""
    return {"timestamp": stamp(t), "parent_frame_id": topics.WORLD_FRAME, "child_frame_id": vehicle_id,
            "translation": pose["position"], "rotation": pose["orientation"]}


def log_entry(t: float, level: str, message: str, name: str) -> Json:
    """A foxglove.Log; `level` is a foxglove.LogLevel name ("INFO", "WARNING", ...)."""
    return {"timestamp": stamp(t), "level": LOG_LEVELS[level], "message": message, "name": name,
            "file": "", "line": 0}


def _color(rgb: tuple[float, float, float], alpha: float = 1.0) -> Json:
    return {"r": rgb[0], "g": rgb[1], "b": rgb[2], "a": alpha}


def _entity(entity_id: str, t: float, **primitives: list[Json]) -> Json:
    entity: Json = {"timestamp": stamp(t), "frame_id": topics.WORLD_FRAME, "id": entity_id,
                    "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        entity[kind] = primitives.get(kind, [])
    return entity


def vehicle_entity(vehicle_id: str, t: float, pose: Json, rgb: tuple[float, float, float]) -> Json:
    """A vehicle drawn as a REMUS-sized box with its id as a label."""
    p = pose["position"]
    label_pose = {"position": {"x": p["x"], "y": p["y"], "z": p["z"] + 1.0},
                  "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    return _entity(
        vehicle_id, t,
        cubes=[{"pose": pose, "size": {"x": BODY_LENGTH_M, "y": BODY_DIAMETER_M, "z": BODY_DIAMETER_M},
                "color": _color(rgb)}],
        texts=[{"pose": label_pose, "billboard": True, "font_size": 14.0, "scale_invariant": True,
                "color": _color(rgb), "text": vehicle_id}],
    )


def slot_entity(follower_id: str, t: float, follower: Sample, slot: tuple[float, float, float],
                rgb: tuple[float, float, float]) -> Json:
    """A follower's slot as a translucent ball, with a line from the follower to it."""
    se, sn, su = ned_to_enu(*slot)
    fe, fn, fu = ned_to_enu(follower[1], follower[2], follower[3])
    identity = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
    return _entity(
        f"{follower_id}/slot", t,
        spheres=[{"pose": {"position": {"x": se, "y": sn, "z": su}, "orientation": identity},
                  "size": {"x": SLOT_DIAMETER_M, "y": SLOT_DIAMETER_M, "z": SLOT_DIAMETER_M},
                  "color": _color(rgb, 0.4)}],
        lines=[{"type": 0, "pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": identity},
                "thickness": 2.0, "scale_invariant": True,
                "points": [{"x": fe, "y": fn, "z": fu}, {"x": se, "y": sn, "z": su}],
                "color": _color(rgb, 0.8), "colors": [], "indices": []}],
    )


# Arrow length per m/s of current in the scene's current layer.
CURRENT_ARROW_M_PER_MPS = 10.0


def current_entity(vehicle_id: str, t: float, x: float, y: float, z: float, north: float, east: float,
                   rgb: tuple[float, float, float]) -> Json:
    """The current at a vehicle: an arrow from its position (NED) along the water's motion, 10 m long
    per m/s (an empty entity in still water)."""
    speed = math.hypot(north, east)
    if speed == 0.0:
        return _entity(f"{vehicle_id}/current", t)
    e, n, u = ned_to_enu(x, y, z)
    yaw = math.atan2(north, east)  # ENU: counter-clockwise from east
    length = CURRENT_ARROW_M_PER_MPS * speed
    pose = {"position": {"x": e, "y": n, "z": u},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}}
    return _entity(f"{vehicle_id}/current", t, arrows=[{
        "pose": pose, "shaft_length": 0.8 * length, "shaft_diameter": 0.1, "head_length": 0.2 * length,
        "head_diameter": 0.3, "color": _color(rgb, 0.7)}])


Held = tuple[str | None, float, float, float]
"""(leader id, l_d, alpha_d, desired depth) a follower's controller reports for one tick."""


@dataclass
class _Tick:
    """What has arrived for one display tick."""

    truth: dict[str, Sample] = field(default_factory=dict)
    held: dict[str, Held] = field(default_factory=dict)


def display_channels(kind: BatchKind, vehicle_id: str) -> list[tuple[str, str, bool]]:
    """The display channels (topic, schema, per vehicle) that the rows of one vehicle bring with
    them, of a kind whose channels a log has only once written (so that they come and go together)."""
    if kind is BatchKind.NAVIGATION:
        return [(topics.believed_pose_topic(vehicle_id), topics.POSE_SCHEMA, True)]
    if kind is BatchKind.CURRENT:
        return [(topics.CURRENT_SCENE_TOPIC, topics.SCENE_SCHEMA, False)]
    return []


class DisplayDecimator:
    """Turns truth and controller batches into decimated pose, transform and scene messages.

    A follower's slot is drawn for the formation its own controller reports at that tick (leader,
    l_d, alpha_d; at the controller's desired depth): that comes in the follower's own telemetry, so
    the scene does not depend on whether a formation command reached the recorder before or after
    the telemetry of the same tick. Followers that record no controller rows fall back on the
    formation commands (`schedule`).

    Each display tick gets one scene, once every vehicle has reported it, or once it is `lag_s`
    of simulation time older than the newest truth (a vehicle still missing is drawn where it
    was last seen, and what it reports for that tick later is not drawn).
    """

    def __init__(self, vehicle_ids: Sequence[str], follower_ids: Sequence[str],
                 id_by_address: Mapping[int, str], rate_hz: float, schedule: FormationSchedule,
                 colors: Mapping[str, tuple[float, float, float]], lag_s: float = SCENE_LAG_S) -> None:
        self.vehicle_ids = list(vehicle_ids)
        self.follower_ids = list(follower_ids)
        self.id_by_address = dict(id_by_address)
        self.rate_hz = rate_hz
        self.schedule = schedule
        self.colors = dict(colors)
        self._next_truth: dict[str, int] = {}
        self._next_believed: dict[str, int] = {}
        self._next_held: dict[str, int] = {}
        self._next_current: dict[str, int] = {}
        self._pending: dict[int, _Tick] = {}
        self._order: list[int] = []  # the pending ticks, as a heap
        self._newest_complete = -1  # the newest tick that has been complete
        self._newest_tick = -1
        self._drawn = -1  # the newest tick whose scene has been written
        self._last_truth: dict[str, Sample] = {}
        self._last_held: dict[str, Held] = {}
        self._lag_ticks = max(1, math.ceil(lag_s * rate_hz))
        # What is drawn of each kind of telemetry (nothing of the others).
        self._draw = {BatchKind.TRUTH: self.add_truth, BatchKind.CONTROLLER: self.add_controller,
                      BatchKind.NAVIGATION: self.add_believed, BatchKind.CURRENT: self.add_current}

    def add(self, kind: BatchKind, vehicle_id: str, rows: np.ndarray) -> list[DisplayMessage]:
        """Display messages due for these rows of one vehicle (of `kind`, in time order)."""
        draw = self._draw.get(kind)
        return draw(vehicle_id, rows) if draw is not None else []

    def _first_of_each_tick(self, rows: np.ndarray, next_tick: dict[str, int], vehicle_id: str) -> list[int]:
        """Indices of the first row of each display tick not taken yet (and advance the vehicle's tick)."""
        if len(rows) == 0:
            return []
        ticks = np.floor(rows["t"] * self.rate_hz + _TICK_EPS).astype(np.int64)
        nxt = next_tick.get(vehicle_id, 0)
        picked = []
        for i in np.flatnonzero(np.diff(ticks, prepend=nxt - 1) > 0).tolist():
            if ticks[i] >= nxt:
                picked.append(i)
                nxt = int(ticks[i]) + 1
        next_tick[vehicle_id] = nxt
        return picked

    def add_truth(self, vehicle_id: str, rows: np.ndarray) -> list[DisplayMessage]:
        """Display messages due for these truth rows of one vehicle (TRUTH_DTYPE, in time order)."""
        out: list[DisplayMessage] = []
        for i in self._first_of_each_tick(rows, self._next_truth, vehicle_id):
            r = rows[i]
            sample: Sample = (float(r["t"]), float(r["x"]), float(r["y"]), float(r["z"]),
                              float(r["phi"]), float(r["theta"]), float(r["psi"]))
            if not all(math.isfinite(v) for v in sample):
                continue  # nothing sensible to draw; the truth topic keeps the row
            pose = enu_pose(*sample[1:])
            t_ns = to_ns(sample[0])
            out.append(DisplayMessage(topics.pose_topic(vehicle_id), topics.POSE_SCHEMA, t_ns,
                                      dumps_finite(pose_in_frame(sample[0], pose))))
            out.append(DisplayMessage(topics.TF_TOPIC, topics.TRANSFORM_SCHEMA, t_ns,
                                      dumps_finite(frame_transform(sample[0], vehicle_id, pose))))
            k = self._tick(sample[0])
            self._newest_tick = max(self._newest_tick, k)
            if k <= self._drawn:
                continue  # its scene is written (without this vehicle's pose): once per tick
            tick = self._at(k)
            tick.truth[vehicle_id] = sample
            self._check_complete(k, tick)
        return out + self._due_scenes()

    def add_believed(self, vehicle_id: str, rows: np.ndarray) -> list[DisplayMessage]:
        """Believed-pose messages due for these navigation rows of one vehicle (NAVIGATION_DTYPE, in
        time order), decimated like the true pose; yaw only (the vehicle reports no roll or pitch)."""
        out: list[DisplayMessage] = []
        for i in self._first_of_each_tick(rows, self._next_believed, vehicle_id):
            r = rows[i]
            t, x, y, z, psi = float(r["t"]), float(r["x"]), float(r["y"]), float(r["z"]), float(r["psi"])
            if not all(math.isfinite(v) for v in (t, x, y, z, psi)):
                continue
            out.append(DisplayMessage(topics.believed_pose_topic(vehicle_id), topics.POSE_SCHEMA, to_ns(t),
                                      dumps_finite(pose_in_frame(t, enu_pose(x, y, z, 0.0, 0.0, psi)))))
        return out

    def add_current(self, vehicle_id: str, rows: np.ndarray) -> list[DisplayMessage]:
        """Current-layer scene updates for these current rows of one vehicle (CURRENT_DTYPE, in time
        order), decimated like its pose: one arrow entity per vehicle, replaced at each display tick."""
        out: list[DisplayMessage] = []
        for i in self._first_of_each_tick(rows, self._next_current, vehicle_id):
            r = rows[i]
            values = tuple(float(r[n]) for n in ("t", "x", "y", "z", "north", "east"))
            if not all(math.isfinite(v) for v in values):
                continue
            t, x, y, z, north, east = values
            entity = current_entity(vehicle_id, t, x, y, z, north, east, self._rgb(vehicle_id))
            out.append(DisplayMessage(topics.CURRENT_SCENE_TOPIC, topics.SCENE_SCHEMA, to_ns(t),
                                      dumps_finite({"deletions": [], "entities": [entity]})))
        return out

    def add_controller(self, vehicle_id: str, rows: np.ndarray) -> list[DisplayMessage]:
        """Scenes due once these controller rows (CONTROLLER_DTYPE, in time order) are known."""
        for i in self._first_of_each_tick(rows, self._next_held, vehicle_id):
            r = rows[i]
            l_d, alpha_d, des_z = float(r["l_d"]), float(r["alpha_d"]), float(r["des_z"])
            leader = self.id_by_address.get(int(r["leader"]))
            if not (math.isfinite(l_d) and math.isfinite(alpha_d)):
                leader = None
            k = self._tick(float(r["t"]))
            if k <= self._drawn:
                continue
            tick = self._at(k)
            tick.held[vehicle_id] = (leader, l_d, alpha_d, des_z)
            self._check_complete(k, tick)
        return self._due_scenes()

    def finish(self) -> list[DisplayMessage]:
        """Scenes of every tick still waiting (at the end of the run)."""
        return self._scenes_until(math.inf)

    def _tick(self, t: float) -> int:
        return math.floor(t * self.rate_hz + _TICK_EPS)

    def _at(self, k: int) -> _Tick:
        tick = self._pending.get(k)
        if tick is None:
            tick = self._pending[k] = _Tick()
            heapq.heappush(self._order, k)
        return tick

    def _check_complete(self, k: int, tick: _Tick) -> None:
        if (k > self._newest_complete and all(v in tick.truth for v in self.vehicle_ids)
                and all(f in tick.held for f in self.follower_ids)):
            self._newest_complete = k

    def _due_scenes(self) -> list[DisplayMessage]:
        # Once a tick is complete, no vehicle reports an earlier one: everything up to it can go;
        # and a tick SCENE_LAG_S older than the newest goes even if incomplete. (Checked as data
        # comes: with 16 vehicles far apart in the log, scanning every pending tick at every batch
        # took the recorder most of its time.)
        return self._scenes_until(max(self._newest_complete, self._newest_tick - self._lag_ticks))

    def _scenes_until(self, last: float) -> list[DisplayMessage]:
        out = []
        while self._order and self._order[0] <= last:
            k = heapq.heappop(self._order)
            out.append(self._scene(k))
            self._drawn = k
        return out

    def _scene(self, k: int) -> DisplayMessage:
        tick = self._pending.pop(k)
        self._last_truth.update(tick.truth)
        self._last_held.update(tick.held)
        t = k / self.rate_hz
        entities = [vehicle_entity(vid, t, enu_pose(*self._last_truth[vid][1:]), self._rgb(vid))
                    for vid in self.vehicle_ids if vid in self._last_truth]
        for fid in dict.fromkeys([*self.follower_ids, *self.schedule.followers()]):
            slot = self._slot(fid, t)
            if slot is not None:
                entities.append(slot_entity(fid, t, self._last_truth[fid], slot, self._rgb(fid)))
        return DisplayMessage(topics.SCENE_TOPIC, topics.SCENE_SCHEMA, to_ns(t),
                              dumps_finite({"deletions": [], "entities": entities}))

    def _slot(self, fid: str, t: float) -> tuple[float, float, float] | None:
        """NED slot of a follower at display time t, from its controller's formation or the commands."""
        if fid not in self._last_truth:
            return None
        held = self._last_held.get(fid)
        if held is not None:
            leader, l_d, alpha_d, des_z = held
            depth_offset = 0.0  # the desired depth says it (the leader's depth until it has one)
        else:
            formation = self.schedule.at(fid, t)
            if formation is None:
                return None
            leader, l_d, alpha_d, des_z = formation.leader, formation.l_d, formation.alpha_d, math.nan
            depth_offset = formation.depth_offset
        if leader is None or leader not in self._last_truth:
            return None
        _, x, y, z, _, _, psi = self._last_truth[leader]
        sx, sy, sz = slot_position(x, y, z, psi, l_d, alpha_d, depth_offset)
        return float(sx), float(sy), float(des_z) if math.isfinite(des_z) else float(sz)

    def _rgb(self, vehicle_id: str) -> tuple[float, float, float]:
        return self.colors.get(vehicle_id, (0.5, 0.5, 0.5))
