"""Read vehicle tracks from ROS 2 bags and write ROS 2 bags (rosbags; no ROS installation).

A bag is a rosbag2 folder (`metadata.yaml` beside its storage files) or one `.mcap` / `.db3` storage
file; `rosbags` opens all three. Tracks come from topics of the types in `POSE_TYPES`, in ENU as
ROS writes them (REP 103), and leave this module in our NED/FRD (`auvform.ros.conventions`).

Decoding: rosbags' generic CDR deserializer costs some 50 us per Odometry message, which would make
a one-hour, 16-vehicle, 10 Hz bag (576 000 messages) take half a minute. The few fields a track needs
sit at offsets fixed by the message definition and the lengths of its strings (the frame ids), so
`decode_fields` reads them for all messages of a topic at once with numpy, following the CDR rules of
the OMG DDS-XTypes 1.3 standard, section 7.4.3 (XCDR version 1, which ROS 2 uses: little-endian, each
primitive aligned to its size relative to the start of the payload after its 4-byte encapsulation
header). Messages in any other encapsulation go through rosbags' deserializer instead; the tests check
both paths agree on messages written by rosbags.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import shutil
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auvform.errors import AuvsimError
from auvform.ros import conventions as rc

ODOMETRY = "nav_msgs/msg/Odometry"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
NAVSATFIX = "sensor_msgs/msg/NavSatFix"
FLOAT64 = "std_msgs/msg/Float64"
FLOAT32 = "std_msgs/msg/Float32"
CLOCK = "rosgraph_msgs/msg/Clock"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"

POSE_TYPES = (ODOMETRY, POSE_STAMPED, POSE_COV_STAMPED, NAVSATFIX)
"""Types a vehicle's track may have."""
DEPTH_TYPES = (FLOAT64, FLOAT32, ODOMETRY, POSE_STAMPED, POSE_COV_STAMPED)
"""Types a depth topic may have: Float64/Float32 hold depth (m, down positive), the pose types their
ENU up coordinate (depth = -z)."""

MIN_TRACK_S = 1.0
"""A track must span at least this long to be analysed."""

_CDR_LE = (0, 1)  # encapsulation kind CDR_LE (XCDR1 little-endian): what rosbag2 writes
_NAVSAT_NO_FIX = -1  # sensor_msgs/msg/NavSatStatus STATUS_NO_FIX


class BagError(AuvsimError):
    """A bag that cannot be analysed: names the bag and the topic."""

    exit_code = 2


class TopicError(BagError):
    """A topic of a readable bag that cannot be a track: missing, of another type, too short, or
    undecodable."""


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    # Jazzy's definitions (the current LTS, and the distribution of the ROS 2 wheels on PyPI). Reading
    # does not depend on it: the fields a track needs are laid out alike in every ROS 2 distribution,
    # and a bag carries its own definitions for readers such as Foxglove.
    return get_typestore(Stores.ROS2_JAZZY)


def _import_rosbags() -> None:
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise BagError("ROS 2 bags need the [bags] extra: pip install 'auvform[bags]'") from None


def is_ros2_bag(path: Path) -> bool:
    """Whether `path` is a ROS 2 bag rather than one of our logs: a rosbag2 folder (it holds
    metadata.yaml), a .db3 file, or an MCAP file with the `ros2` profile (rosbag2's; ours have none)."""
    if path.is_dir():
        return (path / "metadata.yaml").is_file()
    if path.suffix == ".db3":
        return True
    if path.suffix != ".mcap" or not path.is_file():
        return False
    import struct

    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            return make_reader(f).get_header().profile == "ros2"
    except (McapError, OSError, ValueError, struct.error):  # not MCAP: our loader says what it is
        return False


@dataclass(frozen=True)
class TopicMessages:
    """The raw messages of one topic: type, log times (ns) and CDR payloads, in log-time order."""

    topic: str
    msgtype: str
    log_ns: np.ndarray
    payloads: list[bytes]


@contextlib.contextmanager
def _reader(path: Path) -> Iterator[Any]:
    _import_rosbags()
    from rosbags.rosbag2 import Reader

    if not path.exists():
        raise BagError(f"{path}: no such bag (a rosbag2 folder or a .mcap / .db3 file)")
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises several types for unreadable input
        raise BagError(f"{path}: not a ROS 2 bag ({' '.join(str(exc).split())})") from None
    try:
        yield reader
    finally:
        reader.close()


def read_topics(path: Path, topics: Sequence[str], optional: Sequence[str] = ()) -> dict[str, TopicMessages]:
    """The raw messages of `topics` (BagError naming a topic the bag does not have) and of those of
    `optional` the bag has."""
    with _reader(path) as reader:
        available = reader.topics
        for topic in topics:
            if topic not in available:
                raise missing_topic(path, topic, {t: i.msgtype or "" for t, i in available.items()})
        topics = list(dict.fromkeys([*topics, *(t for t in optional if t in available)]))
        wanted = [c for c in reader.connections if c.topic in topics]
        times: dict[str, list[int]] = {t: [] for t in topics}
        payloads: dict[str, list[bytes]] = {t: [] for t in topics}
        for connection, timestamp, data in reader.messages(wanted):
            times[connection.topic].append(timestamp)
            payloads[connection.topic].append(bytes(data))
        out = {}
        for topic in topics:
            log_ns = np.array(times[topic], dtype=np.int64)
            order = np.argsort(log_ns, kind="stable")
            out[topic] = TopicMessages(topic, available[topic].msgtype or "", log_ns[order],
                                       [payloads[topic][i] for i in order])
        return out


# ------------------------------------------------------------------------------------------------
# Vectorised CDR decoding of the fields a track needs
# ------------------------------------------------------------------------------------------------

def _align(offset: np.ndarray, size: int) -> np.ndarray:
    return (offset + size - 1) // size * size


class _Payloads:
    """All payloads of a topic in one byte array; reads primitives at per-message offsets."""

    def __init__(self, payloads: list[bytes]) -> None:
        self.lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
        self.starts = np.concatenate([[0], np.cumsum(self.lengths)[:-1]]).astype(np.int64)
        self.buf = np.frombuffer(b"".join(payloads), dtype=np.uint8)
        self.body = self.starts + 4  # CDR alignment counts from the end of the encapsulation header

    def little_endian_cdr(self) -> bool:
        if len(self.lengths) == 0:
            return True
        if np.any(self.lengths < 8):
            return False
        head = self.buf[self.starts], self.buf[self.starts + 1]
        return bool(np.all(head[0] == _CDR_LE[0]) and np.all(head[1] == _CDR_LE[1]))

    def check(self, end: np.ndarray) -> bool:
        return bool(np.all(4 + end <= self.lengths))

    def read(self, offset: np.ndarray, dtype: str, count: int = 1) -> np.ndarray:
        """`count` values of `dtype` at body offset `offset` of each message: shape (n, count)."""
        size = np.dtype(dtype).itemsize
        idx = (self.body + offset)[:, None] + np.arange(size * count)
        return np.ascontiguousarray(self.buf[idx]).view(dtype).reshape(len(offset), count)

    def string_end(self, offset: np.ndarray) -> np.ndarray:
        """Body offset just past a CDR string (uint32 length including its NUL, then the bytes)."""
        offset = _align(offset, 4)
        return offset + 4 + self.read(offset, "<u4")[:, 0].astype(np.int64)


def decode_fields(msgs: TopicMessages) -> dict[str, np.ndarray]:
    """The fields of a topic's messages that tracks use, as arrays (one value per message).

    Keys: `stamp_ns` (header stamp, 0 for types without a header); for pose types `px py pz`
    (ENU) and `qx qy qz qw`; for Odometry also `vx vy vz wx wy wz` (twist in the child frame, FLU);
    for NavSatFix `lat lon alt status`; for Float64/Float32 `data`; for Clock, `stamp_ns` is the time
    it holds. BagError if they do not decode.
    """
    if msgs.msgtype == CLOCK:
        pass
    elif msgs.msgtype not in (*POSE_TYPES, FLOAT64, FLOAT32):
        raise TopicError(f"{msgs.topic}: cannot read type {msgs.msgtype or 'unknown'} (a track is one of "
                       f"{', '.join(POSE_TYPES)}; a depth topic one of {', '.join(DEPTH_TYPES)})")
    p = _Payloads(msgs.payloads)
    if len(msgs.payloads) and p.little_endian_cdr():
        try:
            out = _decode_fast(p, msgs.msgtype)
        except IndexError:
            out = None
        if out is not None:
            return out
    return _decode_generic(msgs)


def _decode_fast(p: _Payloads, msgtype: str) -> dict[str, np.ndarray] | None:
    n = len(p.lengths)
    zero = np.zeros(n, dtype=np.int64)
    if msgtype in (FLOAT64, FLOAT32):
        kind = "<f8" if msgtype == FLOAT64 else "<f4"
        if not p.check(zero + np.dtype(kind).itemsize):
            return None
        return {"stamp_ns": zero, "data": p.read(zero, kind)[:, 0].astype(np.float64)}
    if msgtype == CLOCK:  # builtin_interfaces/Time (int32 sec, uint32 nanosec) alone
        if not p.check(zero + 8):
            return None
        return {"stamp_ns": p.read(zero, "<i4")[:, 0].astype(np.int64) * 1_000_000_000
                + p.read(zero + 4, "<u4")[:, 0].astype(np.int64)}
    # std_msgs/Header: builtin_interfaces/Time (int32 sec, uint32 nanosec), string frame_id.
    if not p.check(zero + 12):
        return None
    sec = p.read(zero, "<i4")[:, 0].astype(np.int64)
    nanosec = p.read(zero + 4, "<u4")[:, 0].astype(np.int64)
    end = p.string_end(zero + 8)
    out: dict[str, np.ndarray] = {"stamp_ns": sec * 1_000_000_000 + nanosec}
    if not p.check(end):
        return None
    if msgtype == NAVSATFIX:
        # NavSatStatus (int8 status, uint16 service), float64 latitude, longitude, altitude, ...
        status = p.read(end, "<i1")[:, 0].astype(np.int64)
        geo = _align(_align(end + 1, 2) + 2, 8)
        if not p.check(geo + 24):
            return None
        values = p.read(geo, "<f8", 3)
        out.update(lat=values[:, 0], lon=values[:, 1], alt=values[:, 2], status=status)
        return out
    if msgtype == ODOMETRY:
        end = p.string_end(end)  # child_frame_id
    pose = _align(end, 8)
    size = {POSE_STAMPED: 56, POSE_COV_STAMPED: 56 + 288, ODOMETRY: 344 + 48}[msgtype]
    if not p.check(pose + size):
        return None
    values = p.read(pose, "<f8", 7)
    out.update(px=values[:, 0], py=values[:, 1], pz=values[:, 2],
               qx=values[:, 3], qy=values[:, 4], qz=values[:, 5], qw=values[:, 6])
    if msgtype == ODOMETRY:
        # PoseWithCovariance is Pose (7 float64) + float64[36]: the Twist starts 344 bytes on.
        twist = p.read(pose + 344, "<f8", 6)
        out.update(vx=twist[:, 0], vy=twist[:, 1], vz=twist[:, 2],
                   wx=twist[:, 3], wy=twist[:, 4], wz=twist[:, 5])
    return out


def _decode_generic(msgs: TopicMessages) -> dict[str, np.ndarray]:
    """The same fields through rosbags' deserializer (any encapsulation rosbags reads)."""
    ts = _typestore()
    rows: dict[str, list[float]] = {}
    try:
        for data in msgs.payloads:
            m = ts.deserialize_cdr(data, msgs.msgtype)
            for key, value in _fields_of(m, msgs.msgtype).items():
                rows.setdefault(key, []).append(value)
    except Exception as exc:  # a corrupt payload raises whatever the generated decoder hits
        raise TopicError(f"{msgs.topic}: messages do not decode as {msgs.msgtype} ({exc})") from None
    out = {k: np.array(v, dtype=np.int64 if k in ("stamp_ns", "status") else np.float64)
           for k, v in rows.items()}
    if not out:
        out["stamp_ns"] = np.zeros(0, dtype=np.int64)
    return out


def _fields_of(m: Any, msgtype: str) -> dict[str, float]:
    if msgtype in (FLOAT64, FLOAT32):
        return {"stamp_ns": 0, "data": float(m.data)}
    if msgtype == CLOCK:
        return {"stamp_ns": m.clock.sec * 1_000_000_000 + m.clock.nanosec}
    out: dict[str, float] = {"stamp_ns": m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec}
    if msgtype == NAVSATFIX:
        out.update(lat=m.latitude, lon=m.longitude, alt=m.altitude, status=m.status.status)
        return out
    pose = m.pose.pose if msgtype in (ODOMETRY, POSE_COV_STAMPED) else m.pose
    out.update(px=pose.position.x, py=pose.position.y, pz=pose.position.z, qx=pose.orientation.x,
               qy=pose.orientation.y, qz=pose.orientation.z, qw=pose.orientation.w)
    if msgtype == ODOMETRY:
        tw = m.twist.twist
        out.update(vx=tw.linear.x, vy=tw.linear.y, vz=tw.linear.z,
                   wx=tw.angular.x, wy=tw.angular.y, wz=tw.angular.z)
    return out


# ------------------------------------------------------------------------------------------------
# Tracks (NED)
# ------------------------------------------------------------------------------------------------

TRACK_FIELDS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
"""The NED/FRD quantities of a track (NaN where its messages do not carry them)."""


@dataclass(frozen=True)
class Track:
    """One vehicle's samples from a bag, in NED/FRD, sorted by time.

    `t_ns`: each message's time (`_times`: its header stamp, or its log time where the stamp is
    missing); the arrays of TRACK_FIELDS beside it. Heading `psi` is wrapped; a NavSatFix track's
    heading is its course over ground and its depth comes from its depth topic (or is zero).
    """

    topic: str
    msgtype: str
    t_ns: np.ndarray
    values: dict[str, np.ndarray]

    @property
    def duration_s(self) -> float:
        """Seconds from the first sample to the last (0 with fewer than two)."""
        return float(self.t_ns[-1] - self.t_ns[0]) / 1e9 if len(self.t_ns) > 1 else 0.0


@dataclass(frozen=True)
class Origin:
    """The geodetic point of the local NED origin (degrees, metres above the WGS84 ellipsoid)."""

    lat: float
    lon: float
    alt: float = 0.0


def in_simulation_time(raw: Mapping[str, TopicMessages], clock: TopicMessages) -> dict[str, TopicMessages]:
    """The topics of `raw` with each log time replaced by the simulation time `clock` (the bag's
    `/clock`) held when the message was logged: the last Clock logged at or before it (the first
    Clock's for a message logged before any), as a node with `use_sim_time` reads its clock.

    `ros2 bag record` during a simulation logs by the wall clock messages stamped in simulation
    time, so a log time (a delivery's, an unstamped depth's) would be decades from the stamps. A
    bag whose log times already are simulation time (every Clock logged at the time it holds, as
    `auvsim export` writes) is returned as it is.
    """
    clock_ns = decode_fields(clock)["stamp_ns"]
    if len(clock_ns) == 0 or np.array_equal(clock_ns, clock.log_ns):
        return dict(raw)
    out = {}
    for topic, msgs in raw.items():
        i = np.maximum(np.searchsorted(clock.log_ns, msgs.log_ns, side="right") - 1, 0)
        out[topic] = dataclasses.replace(msgs, log_ns=clock_ns[i])
    return out


# Stamps within this of their log times are wall-clock stamps (the clocks of one machine, or of
# machines kept in step by NTP); a simulation's stamps are seconds from its start, decades away.
_WALL_CLOCK_STAMP_NS = 86_400 * 10**9


def _times(msgs: TopicMessages, stamp_ns: np.ndarray) -> np.ndarray:
    """Each message's time: its header stamp, or its log time where the stamp is missing (zero).

    A zero stamp is missing in a topic stamped by the wall clock, and in a topic with no stamp at
    all. Beside stamps in simulation time it is simulation time 0, where `/clock` starts: its log
    time, by the recorder's wall clock, would put that sample decades after the others.
    """
    stamped = stamp_ns != 0
    if not np.any(stamped):
        return msgs.log_ns
    if np.all(stamped):
        return stamp_ns
    wall_clock = np.median(np.abs(stamp_ns[stamped] - msgs.log_ns[stamped])) < _WALL_CLOCK_STAMP_NS
    return np.where(stamped, stamp_ns, msgs.log_ns) if wall_clock else stamp_ns


def _sorted_unique(t_ns: np.ndarray,
                   values: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Samples in time order; of several with the same stamp the last one received is kept."""
    order = np.argsort(t_ns, kind="stable")
    t_sorted = t_ns[order]
    keep = np.append(t_sorted[1:] != t_sorted[:-1], True) if len(t_sorted) else np.zeros(0, dtype=bool)
    return t_sorted[keep], {k: v[order][keep] for k, v in values.items()}


def _depth_at(depth: TopicMessages | None, t_ns: np.ndarray) -> np.ndarray:
    """Depth (m, down positive) at `t_ns` from a depth topic (linear, held past its ends), or 0."""
    if depth is None:
        return np.zeros(len(t_ns))
    if depth.msgtype not in DEPTH_TYPES:
        raise BagError(f"{depth.topic}: cannot read type {depth.msgtype} as a depth "
                       f"(one of {', '.join(DEPTH_TYPES)})")
    if not depth.payloads:
        raise BagError(f"{depth.topic}: the depth topic has no messages")
    f = decode_fields(depth)
    d_ns = _times(depth, f["stamp_ns"])
    values = f["data"] if "data" in f else -f["pz"]
    d_ns, v = _sorted_unique(d_ns, {"d": values})
    return np.interp(t_ns.astype(np.float64), d_ns.astype(np.float64), v["d"])


def track_from_messages(msgs: TopicMessages, *, origin: Origin | None = None,
                        depth: TopicMessages | None = None) -> Track:
    """A vehicle's NED track from its topic's messages (module docstring for the conventions).

    A NavSatFix track needs `origin` (the caller picks it, e.g. the first fix of the bag); fixes
    with status NO_FIX are dropped.
    """
    if msgs.msgtype not in POSE_TYPES:
        raise TopicError(f"{msgs.topic}: cannot read type {msgs.msgtype or 'unknown'} as a track (one of "
                       f"{', '.join(POSE_TYPES)})")
    f = decode_fields(msgs)
    t_ns = _times(msgs, f["stamp_ns"])
    n = len(t_ns)
    nan = np.full(n, np.nan)
    v: dict[str, np.ndarray] = {k: nan.copy() for k in TRACK_FIELDS}
    if msgs.msgtype == NAVSATFIX:
        import pymap3d

        if origin is None:
            raise TopicError(f"{msgs.topic}: a NavSatFix track needs a local origin")
        fixed = f["status"] != _NAVSAT_NO_FIX
        t_ns = t_ns[fixed]
        # A fix without altitude has NaN there (the message's definition), which pymap3d would spread
        # to north and east: take the origin's altitude (a metre of altitude moves them by distance /
        # Earth radius, 35 um at 220 m from the origin).
        alt = f["alt"][fixed]
        alt = np.where(np.isfinite(alt), alt, origin.alt)
        e, nn, _u = pymap3d.geodetic2enu(f["lat"][fixed], f["lon"][fixed], alt,
                                         origin.lat, origin.lon, origin.alt)
        v = {k: a[fixed] for k, a in v.items()}
        v["x"], v["y"] = np.asarray(nn, dtype=float), np.asarray(e, dtype=float)
        v["z"] = _depth_at(depth, t_ns)
    else:
        v["x"], v["y"], v["z"] = rc.enu_to_ned(f["px"], f["py"], f["pz"])
        v["phi"], v["theta"], v["psi"] = rc.attitude_enu_to_ned_arrays(f["qx"], f["qy"], f["qz"], f["qw"])
        unset = np.flatnonzero(~np.isfinite(v["psi"]))
        if len(unset):
            i = int(unset[0])
            q = ", ".join(f"{f[k][i]:g}" for k in ("qx", "qy", "qz", "qw"))
            raise TopicError(f"{msgs.topic}: {len(unset)} message(s) have an orientation that is not a "
                           f"rotation (the first at t = {t_ns[i] / 1e9:.9g} s: quaternion ({q})); a track "
                           "needs every pose's orientation")
        if depth is not None:
            v["z"] = _depth_at(depth, t_ns)
        if msgs.msgtype == ODOMETRY:
            # REP 105: an Odometry's twist is in its child frame (the body, FLU).
            v["u"], v["v"], v["w"] = rc.body_frd_to_flu(f["vx"], f["vy"], f["vz"])
            v["p"], v["q"], v["r"] = rc.body_frd_to_flu(f["wx"], f["wy"], f["wz"])
    t_ns, v = _sorted_unique(t_ns, v)
    if msgs.msgtype == NAVSATFIX and len(t_ns) > 1:
        # No heading in a fix: the course over ground (central differences of the positions).
        ts = (t_ns - t_ns[0]) / 1e9
        v["psi"] = np.arctan2(np.gradient(v["y"], ts), np.gradient(v["x"], ts))
    v["psi"] = np.arctan2(np.sin(v["psi"]), np.cos(v["psi"]))
    track = Track(msgs.topic, msgs.msgtype, t_ns, v)
    if track.duration_s < MIN_TRACK_S:
        raise TopicError(f"{msgs.topic}: the track spans {track.duration_s:.3g} s ({len(t_ns)} sample(s)); "
                       f"at least {MIN_TRACK_S:g} s is needed")
    return track


def first_fix(msgs: Sequence[TopicMessages]) -> Origin | None:
    """The earliest valid fix of the NavSatFix topics among `msgs` (None without one)."""
    best: tuple[int, Origin] | None = None
    for m in msgs:
        if m.msgtype != NAVSATFIX or not m.payloads:
            continue
        f = decode_fields(m)
        ok = np.flatnonzero(f["status"] != _NAVSAT_NO_FIX)
        if len(ok) == 0:
            continue
        t = _times(m, f["stamp_ns"])[ok]
        i = ok[int(np.argmin(t))]
        if best is None or int(t.min()) < best[0]:
            alt = float(f["alt"][i])
            best = (int(t.min()), Origin(float(f["lat"][i]), float(f["lon"][i]),
                                         alt if math.isfinite(alt) else 0.0))
    return None if best is None else best[1]


def missing_topic(path: Path, topic: str, available: Mapping[str, str]) -> TopicError:
    """The error for a topic the bag does not have (listing its pose topics)."""
    have = ", ".join(sorted(t for t, kind in available.items() if kind in POSE_TYPES)) or "none"
    return TopicError(f"{path}: no topic {topic} in the bag (its pose topics: {have})")


def tracks_from_topics(path: Path, raw: Mapping[str, TopicMessages], tracks: Mapping[str, str],
                       depths: Mapping[str, str],
                       origin: Origin | None) -> tuple[dict[str, Track], Origin | None]:
    """Each vehicle's Track (vehicle id -> topic) from topics already read (`read_topics`, or a faster
    reader of the same messages), with optional depth topics per vehicle, and the geodetic origin used
    for NavSatFix tracks (`origin`, else the first fix)."""
    for vid, topic in tracks.items():
        if raw[topic].msgtype not in POSE_TYPES:
            raise TopicError(f"{path}: {topic} (the track of {vid}) has type {raw[topic].msgtype}, which is "
                           f"not a pose (one of {', '.join(POSE_TYPES)})")
        if not raw[topic].payloads:
            raise TopicError(f"{path}: {topic} (the track of {vid}) has no messages")
    if origin is None:
        origin = first_fix([raw[t] for t in tracks.values()])
    out = {vid: track_from_messages(raw[topic], origin=origin,
                                    depth=raw[depths[vid]] if vid in depths else None)
           for vid, topic in tracks.items()}
    return out, origin


# ------------------------------------------------------------------------------------------------
# Writing
# ------------------------------------------------------------------------------------------------

STORAGES = ("mcap", "sqlite3")
_SUFFIX = {"mcap": ".mcap", "sqlite3": ".db3"}


class BagWriter:
    """Writes a ROS 2 bag with rosbags: a rosbag2 folder, or one storage file when `path` ends in
    .mcap or .db3 (written as a folder beside it, then moved, so nothing half-written is left).

        with BagWriter(Path("out.mcap"), "mcap") as bag:
            bag.write(topic, msgtype, t_ns, message)
    """

    def __init__(self, path: Path, storage: str) -> None:
        _import_rosbags()
        from rosbags.rosbag2 import StoragePlugin, Writer

        if storage not in STORAGES:
            raise BagError(f"--storage: must be one of {', '.join(STORAGES)} (got {storage!r})")
        self.path = path
        self.single_file = path.suffix in (".mcap", ".db3")
        if self.single_file and path.suffix != _SUFFIX[storage]:
            raise BagError(f"{path}: a {storage} bag file ends in {_SUFFIX[storage]}")
        if path.exists():
            raise BagError(f"{path}: exists already; not overwriting")
        self.types = _typestore()
        self._tmp = Path(tempfile.mkdtemp(prefix=".bag-", dir=path.parent))
        self._folder = self._tmp / (path.stem if self.single_file else path.name)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self._writer = Writer(self._folder, version=9, storage_plugin=plugin)
        self._connections: dict[str, Any] = {}

    def __enter__(self) -> BagWriter:
        self._writer.open()
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        try:
            if exc_type is not None:
                self._writer.abort()
                return
            self._writer.close()
            if self.single_file:
                shutil.move(str(next(self._folder.glob(f"*{self.path.suffix}"))), self.path)
            else:
                shutil.move(str(self._folder), self.path)
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)

    def write(self, topic: str, msgtype: str, t_ns: int, message: Any) -> None:
        """Serialize `message` (a rosbags message object of `msgtype`) onto `topic` at log time `t_ns`."""
        connection = self._connections.get(topic)
        if connection is None:
            connection = self._writer.add_connection(topic, msgtype, typestore=self.types)
            self._connections[topic] = connection
        self._writer.write(connection, int(t_ns), self.types.serialize_cdr(message, msgtype))


# ------------------------------------------------------------------------------------------------
# Messages of an exported run (NED/FRD in, ROS 2 ENU/FLU out)
# ------------------------------------------------------------------------------------------------

def _time(types: Any, t_ns: int) -> Any:
    return types.types["builtin_interfaces/msg/Time"](sec=int(t_ns // 1_000_000_000),
                                                      nanosec=int(t_ns % 1_000_000_000))


def _header(types: Any, t_ns: int, frame: str = rc.MAP_FRAME) -> Any:
    return types.types["std_msgs/msg/Header"](stamp=_time(types, t_ns), frame_id=frame)


def _pose(types: Any, x: float, y: float, z: float, phi: float, theta: float, psi: float) -> Any:
    g = types.types
    e, n, u = rc.ned_to_enu(x, y, z)
    qx, qy, qz, qw = rc.attitude_ned_to_enu(phi, theta, psi)
    return g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=e, y=n, z=u),
                                       orientation=g["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw))


def odometry(types: Any, t_ns: int, child_frame: str, pose: tuple[float, ...], velocity: tuple[float, ...],
             rates: tuple[float, ...], position_variance: float = 0.0) -> Any:
    """nav_msgs/msg/Odometry in `map` of a NED pose (x, y, z, phi, theta, psi) with body-frame (FRD)
    velocity (u, v, w) and rates (p, q, r); the twist is in the child frame, FLU (REP 105).
    `position_variance` fills the horizontal position variances (m^2) of the pose covariance."""
    g = types.types
    vec = g["geometry_msgs/msg/Vector3"]
    covariance = np.zeros(36)
    covariance[0] = covariance[7] = position_variance
    twist = g["geometry_msgs/msg/Twist"](linear=vec(*map(float, rc.body_frd_to_flu(*velocity))),
                                         angular=vec(*map(float, rc.body_frd_to_flu(*rates))))
    return g[ODOMETRY](
        header=_header(types, t_ns), child_frame_id=child_frame,
        pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(types, *map(float, pose)),
                                                       covariance=covariance),
        twist=g["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))


def pose_stamped(types: Any, t_ns: int, x: float, y: float, z: float, psi: float) -> Any:
    """geometry_msgs/msg/PoseStamped in `map` of a NED position and heading, stamped `t_ns`."""
    return types.types[POSE_STAMPED](header=_header(types, t_ns),
                                     pose=_pose(types, float(x), float(y), float(z), 0.0, 0.0, float(psi)))


def clock(types: Any, t_ns: int) -> Any:
    """rosgraph_msgs/msg/Clock at `t_ns`."""
    return types.types[CLOCK](clock=_time(types, t_ns))


def formation_markers(types: Any, t_ns: int, links: Sequence[tuple[str, tuple[float, float, float],
                                                                   tuple[float, float, float],
                                                                   tuple[float, float, float]]]) -> Any:
    """visualization_msgs/msg/MarkerArray of the formation at `t_ns`: per follower (name, leader
    position, slot, follower position; NED) a sphere at its slot (namespace `slots`) and a line from
    its leader through the slot to the follower (namespace `links`)."""
    g = types.types
    point = g["geometry_msgs/msg/Point"]
    color = g["std_msgs/msg/ColorRGBA"]
    markers = []

    def marker(ns: str, i: int, kind: int, scale: float, rgba: tuple[float, ...], pose: Any,
               points: list[Any]) -> Any:
        return g["visualization_msgs/msg/Marker"](
            header=_header(types, t_ns), ns=ns, id=i, type=kind, action=0, pose=pose,
            scale=g["geometry_msgs/msg/Vector3"](x=scale, y=scale, z=scale), color=color(*rgba),
            lifetime=g["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
            points=points, colors=[], texture_resource="",
            texture=g["sensor_msgs/msg/CompressedImage"](header=_header(types, 0), format="",
                                                         data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=g["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False)

    for i, (_name, leader, slot, follower) in enumerate(links):
        at_slot = _pose(types, *slot, 0.0, 0.0, 0.0)
        markers.append(marker("slots", i, 2, 1.0, (0.2, 0.8, 0.2, 0.8), at_slot, []))
        pts = [point(*map(float, rc.ned_to_enu(*p))) for p in (leader, slot, follower)]
        identity = _pose(types, 0.0, 0.0, 0.0, 0.0, 0.0, math.pi / 2)  # ENU identity (yaw 0)
        markers.append(marker("links", i, 4, 0.2, (0.9, 0.9, 0.9, 0.6), identity, pts))
    return g[MARKER_ARRAY](markers=markers)
