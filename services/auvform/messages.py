"""Every message format of the system, in one place.

Three families:

* The acoustic frame: the only thing vehicles learn about each other. Compact binary, like a real
  modem frame; its size sets its airtime on the channel.
* Telemetry batches: ground truth, controller internals and modem events, packed as numpy structured
  arrays (one batch per agent per time window). They feed the recorder only; no controller reads them.
* Control-plane messages (time grants, window reports, formation commands, mission events): small JSON
  objects, validated on decode so that garbage on a key is rejected with `MessageError`.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import orjson

from auvform.state import Pose


class MessageError(ValueError):
    """A payload that is not a valid message of the expected kind (dropped and counted by receivers)."""


# --------------------------------------------------------------------------------------------------
# Acoustic frame
# --------------------------------------------------------------------------------------------------

FRAME_VERSION = 1
# version, sender address, sequence number, time of transmission (ms), x, y, z (m), psi (rad), CRC-16.
_FRAME_BODY = struct.Struct("<BBHIffff")
FRAME_BYTES = _FRAME_BODY.size + 2
FRAME_BITS = FRAME_BYTES * 8
MAX_FRAME_TIME_S = (2**32 - 1) / 1000.0


def _crc16(data: bytes) -> int:
    # CRC-32 folded to 16 bits: cheap, in the standard library, and catches the corruption we inject.
    c = zlib.crc32(data)
    return (c ^ (c >> 16)) & 0xFFFF


@dataclass(frozen=True, slots=True)
class AcousticFrame:
    """A pose broadcast by one vehicle's modem.

    `sender` is the vehicle's modem address (its index in the mission's vehicle list), `seq` counts
    its transmissions (wrapping at 2**16), `t_tx` is the simulation time of transmission in seconds
    (carried in milliseconds), and the pose is NED with float32 precision.
    """

    sender: int
    seq: int
    t_tx: float
    x: float
    y: float
    z: float
    psi: float

    def encode(self) -> bytes:
        """Pack into the wire format (FRAME_BYTES bytes)."""
        if not 0 <= self.sender <= 255:
            raise MessageError(f"frame sender address {self.sender} outside 0..255")
        if not 0.0 <= self.t_tx <= MAX_FRAME_TIME_S:
            raise MessageError(f"frame time {self.t_tx} s outside the frame's range")
        body = _FRAME_BODY.pack(
            FRAME_VERSION,
            self.sender,
            self.seq & 0xFFFF,
            round(self.t_tx * 1000.0),
            self.x,
            self.y,
            self.z,
            self.psi,
        )
        return body + struct.pack("<H", _crc16(body))

    @staticmethod
    def decode(data: bytes) -> AcousticFrame:
        """Unpack a frame; raises MessageError on a wrong size, version, checksum or non-finite value."""
        if len(data) != FRAME_BYTES:
            raise MessageError(f"acoustic frame of {len(data)} bytes, expected {FRAME_BYTES}")
        body, (crc,) = data[:-2], struct.unpack("<H", data[-2:])
        if _crc16(body) != crc:
            raise MessageError("acoustic frame checksum mismatch")
        version, sender, seq, t_ms, x, y, z, psi = _FRAME_BODY.unpack(body)
        if version != FRAME_VERSION:
            raise MessageError(f"acoustic frame version {version}, expected {FRAME_VERSION}")
        if not all(math.isfinite(v) for v in (x, y, z, psi)):
            raise MessageError("acoustic frame carries a non-finite pose")
        return AcousticFrame(sender, seq, t_ms / 1000.0, x, y, z, psi)

    def pose(self) -> Pose:
        """The pose the frame carries, stamped with its time of transmission."""
        return Pose(t=self.t_tx, x=self.x, y=self.y, z=self.z, psi=self.psi)


# --------------------------------------------------------------------------------------------------
# Telemetry batches (recorder only)
# --------------------------------------------------------------------------------------------------

TRUTH_DTYPE = np.dtype(
    [(name, "<f8") for name in (
        "t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
        "rudder", "stern", "rpm", "u_ref", "r_ref", "z_ref",
    )]
)
"""Ground truth of one vehicle at one control tick, with the autopilot command applied at that tick."""

CONTROLLER_DTYPE = np.dtype(
    [("t", "<f8"), ("leader", "<i2"), ("mode", "<i2")]
    + [(name, "<f8") for name in (
        "est_x", "est_y", "est_z", "est_psi", "est_age",
        "des_x", "des_y", "des_z", "drv_x", "drv_y",
        "d_driven", "d_desired", "psi_driven", "psi_desired",
        "l_d", "alpha_d", "u_ref", "r_ref", "z_ref",
    )]
)
"""A follower controller's own view at one tick (estimated leader pose and age, desired and driven
points, the quantities of eqs. 7-12, the formation it is holding and the command it issued).
`leader` is the leader's address (-1 if none); `mode` is a ControllerMode value."""

MODEM_EVENT_DTYPE = np.dtype(
    [
        ("t", "<f8"),          # event time: start of transmission, delivery time, or drop time
        ("kind", "u1"),        # ModemEventKind
        ("reason", "u1"),      # DropReason (0 unless kind == DROP)
        ("sender", "<i2"),
        ("receiver", "<i2"),   # -1 for a transmission (a broadcast)
        ("seq", "<u4"),
        ("t_tx", "<f8"),
        ("latency", "<f8"),    # delivery time - t_tx (NaN unless delivered)
        ("airtime", "<f8"),
    ]
)


class ModemEventKind:
    """Values of MODEM_EVENT_DTYPE['kind']."""

    TX = 0
    DELIVERY = 1
    DROP = 2
    NAMES: ClassVar[dict[int, str]] = {0: "tx", 1: "delivery", 2: "drop"}


class DropReason:
    """Why a frame did not reach a receiver (MODEM_EVENT_DTYPE['reason'])."""

    NONE = 0
    LOSS = 1          # Bernoulli loss
    BURST = 2         # Gilbert-Elliott loss
    COLLISION = 3     # overlapping arrivals at the receiver
    HALF_DUPLEX = 4   # the receiver was transmitting
    OUT_OF_RANGE = 5  # beyond the channel's maximum range
    LATE = 6          # realtime only: reached the receiver's process after it was due
    NAMES: ClassVar[dict[int, str]] = {
        0: "none", 1: "loss", 2: "burst_loss", 3: "collision", 4: "half_duplex",
        5: "out_of_range", 6: "late",
    }


class ControllerMode:
    """Values of CONTROLLER_DTYPE['mode']: what the follower controller could do at that tick."""

    NO_LEADER_DATA = 0   # nothing received yet: hold course and speed
    ONE_SAMPLE = 1       # one leader sample: no velocity estimate yet
    TRACKING = 2         # normal operation
    NAMES: ClassVar[dict[int, str]] = {0: "no_leader_data", 1: "one_sample", 2: "tracking"}


class BatchKind:
    TRUTH = 1
    CONTROLLER = 2
    MODEM = 3


_BATCH_DTYPES = {BatchKind.TRUTH: TRUTH_DTYPE, BatchKind.CONTROLLER: CONTROLLER_DTYPE,
                 BatchKind.MODEM: MODEM_EVENT_DTYPE}
_BATCH_HEADER = struct.Struct("<4sBBHI")  # magic, kind, version, vehicle address, row count
_BATCH_MAGIC = b"AUVB"


def encode_batch(kind: int, vehicle: int, rows: np.ndarray) -> bytes:
    """Pack telemetry rows of one vehicle (a structured array of the kind's dtype)."""
    dtype = _BATCH_DTYPES[kind]
    if rows.dtype != dtype:
        raise MessageError(f"batch rows have dtype {rows.dtype}, expected {dtype}")
    return _BATCH_HEADER.pack(_BATCH_MAGIC, kind, 1, vehicle, len(rows)) + rows.tobytes()


def decode_batch(data: bytes) -> tuple[int, int, np.ndarray]:
    """Unpack a telemetry batch into (kind, vehicle address, rows); MessageError if malformed."""
    if len(data) < _BATCH_HEADER.size:
        raise MessageError("telemetry batch shorter than its header")
    magic, kind, version, vehicle, count = _BATCH_HEADER.unpack_from(data)
    if magic != _BATCH_MAGIC or version != 1 or kind not in _BATCH_DTYPES:
        raise MessageError("not a telemetry batch")
    dtype = _BATCH_DTYPES[kind]
    if len(data) != _BATCH_HEADER.size + count * dtype.itemsize:
        raise MessageError(f"telemetry batch size does not match its {count} rows")
    rows = np.frombuffer(data, dtype=dtype, count=count, offset=_BATCH_HEADER.size)
    return kind, vehicle, rows


# --------------------------------------------------------------------------------------------------
# Control plane (JSON)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class FormationCommand:
    """A formation change for one follower, effective from simulation time `t`.

    `leader` is the id of the vehicle to follow (unchanged if None).
    """

    t: float
    follower: str
    l_d: float
    alpha_d: float
    depth_offset: float = 0.0
    leader: str | None = None
    label: str = ""


@dataclass(frozen=True, slots=True)
class Grant:
    """Lockstep: agents may advance through control ticks [tick_start, tick_end).

    `frames_sent` gives, per sender address, how many frames it had reported sent before tick_start.
    When the schedule cannot tell receivers which frames to expect (see
    auvform.comms.lookahead.schedule_predictable), a receiver admits exactly those before starting
    the window (determinism); otherwise it counts them from the schedule itself. `commands` are the
    formation changes that take effect at tick_start. `stop` ends the run.
    """

    window: int
    tick_start: int
    tick_end: int
    frames_sent: dict[str, int] = field(default_factory=dict)
    commands: list[FormationCommand] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    stop: bool = False


@dataclass(frozen=True, slots=True)
class WindowReport:
    """Lockstep: an agent finished a window. Carries its pose at the window's end and frame count."""

    window: int
    vehicle: str
    tick: int
    frames_sent: int
    x: float
    y: float
    z: float
    psi: float


@dataclass(frozen=True, slots=True)
class MissionEvent:
    """Something the mission service observed or did (formation change, join, loss, fallback)."""

    t: float
    kind: str
    vehicle: str = ""
    detail: str = ""
    wall_time: float = 0.0


def _from_json(cls: type, data: bytes) -> Any:
    try:
        obj = orjson.loads(data)
    except orjson.JSONDecodeError as exc:
        raise MessageError(f"{cls.__name__}: not JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise MessageError(f"{cls.__name__}: expected a JSON object")
    try:
        if cls is Grant:
            commands = obj.get("commands", [])
            if not isinstance(commands, list) or not all(isinstance(c, dict) for c in commands):
                raise MessageError("Grant.commands: expected a list of objects")
            obj["commands"] = [_checked(FormationCommand(**c)) for c in commands]
        msg = cls(**obj)
    except TypeError as exc:
        raise MessageError(f"{cls.__name__}: {exc}") from None
    return _checked(msg)


# Field checks per message class, computed once: (name, kind) with kind in float, int, str.
_FIELD_KINDS: dict[type, list[tuple[str, str]]] = {}


def _checked(msg: Any) -> Any:
    cls = type(msg)
    kinds = _FIELD_KINDS.get(cls)
    if kinds is None:
        kinds = [(f.name, f.type) for f in cls.__dataclass_fields__.values()
                 if f.type in ("float", "int", "str")]
        _FIELD_KINDS[cls] = kinds
    for name, kind in kinds:
        value = getattr(msg, name)
        if kind == "float":
            ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        elif kind == "int":
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            raise MessageError(f"{cls.__name__}.{name}: expected {kind}, got {value!r}")
    return msg


def encode_json(msg: Any) -> bytes:
    """Encode a control-plane dataclass message as compact JSON."""
    return orjson.dumps(msg)


def decode_grant(data: bytes) -> Grant:
    return _from_json(Grant, data)


def decode_report(data: bytes) -> WindowReport:
    return _from_json(WindowReport, data)


def decode_formation_command(data: bytes) -> FormationCommand:
    return _from_json(FormationCommand, data)


def decode_mission_event(data: bytes) -> MissionEvent:
    return _from_json(MissionEvent, data)
