"""Every message format of the system, in one place.

Three families:

* The acoustic frame: the only thing vehicles learn about each other. Compact binary, like a real
  modem frame; its size sets its airtime on the channel.
* Telemetry batches: ground truth, controller internals, modem events and the other kinds of
  `BatchKind` (the one registry of them), packed as numpy structured arrays (one batch per agent per
  time window). They feed the recorder only; no controller reads them.
* Control-plane messages (time grants, window reports, formation commands, mission events, the
  realtime start): small JSON objects, every field checked by its declared type on decode, so that
  garbage on a key is rejected with `MessageError`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import struct
import types
import typing
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum, IntEnum, StrEnum, nonmember
from typing import Any, TypeVar

import numpy as np
import orjson

from auvform.state import Pose

_M = TypeVar("_M")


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
# A sender that does not know its position exactly sends what it believes; the simulated medium also
# needs where the sound really left from. That travels in a trailer (true x, y, z) of a version-2
# frame: simulation bookkeeping, not bits on the water (the airtime is still FRAME_BITS).
FRAME_VERSION_WITH_ORIGIN = 2
_FRAME_ORIGIN = struct.Struct("<fff")
FRAME_WITH_ORIGIN_BYTES = _FRAME_BODY.size + _FRAME_ORIGIN.size + 2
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
    (carried in milliseconds), and the pose is NED with float32 precision. `origin` is where the
    sender really was when its pose is only an estimate (None: the pose is the truth); the modem
    computes propagation from it.
    """

    sender: int
    seq: int
    t_tx: float
    x: float
    y: float
    z: float
    psi: float
    origin: tuple[float, float, float] | None = None

    def encode(self) -> bytes:
        """Pack into the wire format (FRAME_BYTES bytes)."""
        if not 0 <= self.sender <= 255:
            raise MessageError(f"frame sender address {self.sender} outside 0..255")
        if not 0.0 <= self.t_tx <= MAX_FRAME_TIME_S:
            raise MessageError(f"frame time {self.t_tx} s outside the frame's range")
        body = _FRAME_BODY.pack(
            FRAME_VERSION if self.origin is None else FRAME_VERSION_WITH_ORIGIN,
            self.sender,
            self.seq & 0xFFFF,
            round(self.t_tx * 1000.0),
            self.x,
            self.y,
            self.z,
            self.psi,
        )
        if self.origin is not None:
            body += _FRAME_ORIGIN.pack(*self.origin)
        return body + struct.pack("<H", _crc16(body))

    @staticmethod
    def decode(data: bytes) -> AcousticFrame:
        """Unpack a frame; raises MessageError on a wrong size, version, checksum or non-finite value."""
        if len(data) != FRAME_BYTES and len(data) != FRAME_WITH_ORIGIN_BYTES:
            raise MessageError(f"acoustic frame of {len(data)} bytes, expected {FRAME_BYTES}")
        body, (crc,) = data[:-2], struct.unpack("<H", data[-2:])
        if _crc16(body) != crc:
            raise MessageError("acoustic frame checksum mismatch")
        version, sender, seq, t_ms, x, y, z, psi = _FRAME_BODY.unpack_from(body)
        expected = FRAME_VERSION if len(data) == FRAME_BYTES else FRAME_VERSION_WITH_ORIGIN
        if version != expected:
            raise MessageError(f"acoustic frame version {version}, expected {expected}")
        if not all(math.isfinite(v) for v in (x, y, z, psi)):
            raise MessageError("acoustic frame carries a non-finite pose")
        if version == FRAME_VERSION:
            return AcousticFrame(sender, seq, t_ms / 1000.0, x, y, z, psi)
        origin = _FRAME_ORIGIN.unpack_from(body, _FRAME_BODY.size)
        if not all(math.isfinite(v) for v in origin):
            raise MessageError("acoustic frame carries a non-finite origin")
        return AcousticFrame(sender, seq, t_ms / 1000.0, x, y, z, psi, origin)

    def pose(self) -> Pose:
        """The pose the frame carries, stamped with its time of transmission."""
        return Pose(t=self.t_tx, x=self.x, y=self.y, z=self.z, psi=self.psi)


# Several frames in one message: a lockstep sender's frames held to the end of a window
# (`transport.zenoh_medium`), and a replay's answer (`transport.frame_replay`). A marker byte that no
# frame starts with (a frame starts with its version), then each frame as its length in one byte and
# its bytes. A lone frame travels as itself.
FRAME_BATCH_MARKER = 0xFB


def encode_frames(frames: Sequence[bytes]) -> bytes:
    """One message carrying `frames` (wire-format frames, in send order): a lone frame is itself."""
    if len(frames) == 1:
        return frames[0]
    return bytes([FRAME_BATCH_MARKER]) + b"".join(bytes([len(f)]) + f for f in frames)


def split_frames(data: bytes) -> list[bytes]:
    """The frames a message carries (`encode_frames`), undecoded: a batch's frames, or the message
    itself. A batch whose lengths run past its end gives its frames up to there and the rest as one
    payload, which no frame decoder accepts: it is counted as malformed, like any other."""
    if not data or data[0] != FRAME_BATCH_MARKER:
        return [data]
    out: list[bytes] = []
    i, n = 1, len(data)
    while i < n:
        end = i + 1 + data[i]
        if end > n:
            out.append(data[i:])
            break
        out.append(data[i + 1:end])
        i = end
    return out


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


LINK_DTYPE = np.dtype(
    [
        ("t", "<f8"),          # delivery or drop time (the end of the reception)
        ("sender", "<i2"),
        ("receiver", "<i2"),
        ("seq", "<u4"),
        ("reason", "u1"),      # DropReason (NONE: delivered), as in the matching modem event
        ("range_m", "<f8"),    # sender-receiver distance the reception was computed for
        ("snr_db", "<f8"),     # signal (with this frame's fading) over the band's ambient noise
        ("sinr_db", "<f8"),    # worst SINR over the frame's overlaps (= snr_db without overlap; NaN if
                               # never evaluated: out of range, half duplex)
    ]
)
"""Link quality of one reception on a physical channel (only physical channels write these rows)."""


class LabelledEnum(IntEnum):
    """Codes of a telemetry column, written to logs, schemas and tables by their labels: the member's
    name in lower case."""

    @property
    def label(self) -> str:
        """The name the logs give this code."""
        return self.name.lower()

    @classmethod
    def labels(cls) -> dict[int, str]:
        """Code -> label of every member, in code order."""
        return {int(m): m.label for m in cls}


class ModemEventKind(LabelledEnum):
    """Values of MODEM_EVENT_DTYPE['kind']."""

    TX = 0
    DELIVERY = 1
    DROP = 2


class DropReason(LabelledEnum):
    """Why a frame did not reach a receiver (MODEM_EVENT_DTYPE['reason'])."""

    NONE = 0
    LOSS = 1          # Bernoulli loss
    BURST_LOSS = 2    # Gilbert-Elliott loss
    BURST = 2         # the same (an alias)
    COLLISION = 3     # overlapping arrivals at the receiver
    HALF_DUPLEX = 4   # the receiver was transmitting
    OUT_OF_RANGE = 5  # beyond the channel's maximum range
    LATE = 6          # realtime only: reached the receiver's process after it was due
    # Physical channel only (channel.propagation.model: physical):
    BELOW_THRESHOLD = 7  # its SNR was below the modem's detection threshold: not detected
    BIT_ERRORS = 8       # detected, lost to bit errors at its SNR (the frame error rate)
    INTERFERENCE = 9     # lost because overlapping receptions lowered its SINR (no overlap: decoded)
    STATISTICAL = nonmember((0, 1, 2, 3, 4, 5, 6))
    """The reasons a statistical channel can give (the modem-event schema of its logs lists these)."""


class ControllerMode(LabelledEnum):
    """Values of CONTROLLER_DTYPE['mode']: what the follower controller could do at that tick."""

    NO_LEADER_DATA = 0   # nothing received yet: hold course and speed
    ONE_SAMPLE = 1       # one leader sample: no velocity estimate yet
    TRACKING = 2         # normal operation


NAVIGATION_DTYPE = np.dtype(
    [(name, "<f8") for name in ("t", "x", "y", "z", "psi", "sigma")] + [("fix", "u1")]
)
"""What a vehicle with modelled navigation believes at one control tick: its pose (NED), its filter's
1-sigma position error per axis (m), and the fix applied at that tick (a FixKind value). Only
vehicles whose navigation is not perfect record it."""

RANGE_DTYPE = np.dtype(
    [("t", "<f8"), ("sender", "<i2"), ("seq", "<u4"), ("t_tx", "<f8"), ("range", "<f8"),
     ("true_range", "<f8")]
)
"""A one-way-travel-time range measured from a delivered frame: delivery time, the frame's sender,
seq and time of transmission, the range the receiver measured (m) and the true distance from the
sender at transmission to the receiver at arrival (m)."""


CURRENT_DTYPE = np.dtype([(name, "<f8") for name in ("t", "x", "y", "z", "north", "east")])
"""The ocean current (north, east; m/s) at a vehicle's true position (x, y, z; NED, m) at one control
tick, which its FMU feels over the step from there. Recorded only in a mission with an
`environment.current`."""


class FixKind(LabelledEnum):
    """Values of NAVIGATION_DTYPE['fix']: the position fix applied at that tick, if any."""

    NONE = 0
    GPS = 1
    USBL_STATION = 2
    USBL_VEHICLE = 3


_NO_CODES: Mapping[str, type[LabelledEnum]] = types.MappingProxyType({})


class Recorded(Enum):
    """When a run log has the per-vehicle channels of a kind of telemetry."""

    ALWAYS = "always"
    """Registered when the log opens."""
    PHYSICAL = "physical"
    """Registered when the log of a run on a physical channel opens."""
    WHEN_WRITTEN = "when_written"
    """Registered when first written, so that the logs of runs without such rows stay as they were."""


class BatchKind(IntEnum):
    """The kinds of telemetry, and every name each goes by: the one registry of them.

    The value is the kind byte of a batch's header. A member also gives its rows' `dtype`; its
    `stem`, which names its topic (`/<id>/<stem>`), its CSV table (`<stem>.csv`) and its attribute of a
    loaded run; the `schema` of its messages in a run log; its `codes` (columns of integer codes
    written by their labels); when a log has its channels (`recorded`); and the first column of its
    CSV table (`table_key`; None: no table), a table written only when the run has rows of the kind
    named `table_with` (None: always). The batch codec, the run log's writer, encoders and schemas,
    the loader and the CSV tables loop over the members, so a new kind is one member here, beside
    what only a person can write: its schema's descriptions (`recording.schemas`), a `Run` attribute
    of its stem (`analysis.load`), and a drawing (`recording.display`) if it is drawn.
    """

    _value_: int
    stem: str
    dtype: np.dtype
    schema: str
    codes: Mapping[str, type[LabelledEnum]]
    recorded: Recorded
    table_key: str | None
    table_with: str | None

    def __new__(cls, code: int, stem: str, dtype: np.dtype, schema: str,
                codes: Mapping[str, type[LabelledEnum]], recorded: Recorded, table_key: str | None = None,
                table_with: str | None = None) -> BatchKind:
        member = int.__new__(cls, code)
        member._value_ = code
        member.stem, member.dtype, member.schema = stem, dtype, schema
        member.codes = types.MappingProxyType(dict(codes))
        member.recorded, member.table_key, member.table_with = recorded, table_key, table_with
        return member

    # code, stem, dtype, schema, codes, recorded, table_key, table_with
    TRUTH = 1, "truth", TRUTH_DTYPE, "auvsim.Truth", _NO_CODES, Recorded.ALWAYS, "vehicle"
    CONTROLLER = (2, "controller", CONTROLLER_DTYPE, "auvsim.Controller", {"mode": ControllerMode},
                  Recorded.ALWAYS, "vehicle")
    MODEM = (3, "modem", MODEM_EVENT_DTYPE, "auvsim.ModemEvent",
             {"kind": ModemEventKind, "reason": DropReason}, Recorded.ALWAYS, "recorded_by")
    # Physical channels only.
    LINK = (4, "link", LINK_DTYPE, "auvsim.LinkQuality", {"reason": DropReason}, Recorded.PHYSICAL,
            "recorded_by", "link")
    # Only from vehicles whose navigation is not perfect.
    NAVIGATION = (5, "navigation", NAVIGATION_DTYPE, "auvsim.Navigation", {"fix": FixKind},
                  Recorded.WHEN_WRITTEN, "vehicle", "navigation")
    RANGE = (6, "ranges", RANGE_DTYPE, "auvsim.Range", _NO_CODES, Recorded.WHEN_WRITTEN, "measured_by",
             "navigation")
    # Only in a mission with an ocean current; no CSV table.
    CURRENT = 7, "current", CURRENT_DTYPE, "auvsim.Current", _NO_CODES, Recorded.WHEN_WRITTEN

    def topic(self, vehicle_id: str) -> str:
        """The kind's topic of one vehicle in a run log."""
        return f"/{vehicle_id}/{self.stem}"

    def column_labels(self) -> dict[str, dict[int, str]]:
        """Per coded column, code -> the label the logs and tables write."""
        return {column: enum.labels() for column, enum in self.codes.items()}


_BATCH_KINDS: dict[int, BatchKind] = {int(k): k for k in BatchKind}


def batch_kind(code: int) -> BatchKind:
    """The kind of telemetry whose kind byte is `code`; MessageError if there is none."""
    kind = _BATCH_KINDS.get(code)
    if kind is None:
        raise MessageError(f"no kind of telemetry has the code {code}")
    return kind

_BATCH_HEADER = struct.Struct("<4sBBHI")  # magic, kind, version, vehicle address, row count
# A batch ends with the CRC-32 of everything before it: a corrupted batch must be refused, not written
# into a log as rows that look like data (what Zenoh was seen to deliver: `processes.recorder_process.Inbox`).
_BATCH_CRC = struct.Struct("<I")
_BATCH_MAGIC = b"AUVB"
_BATCH_RAW = 1  # version 1: the rows as they are
_BATCH_ZLIB = 2  # version 2: the rows zlib-compressed
# zlib level of compressed batches: 1 packs a window of modem events about 12 times (16 vehicles on
# a perfect channel) in under a millisecond; higher levels gain little for several times the CPU.
_BATCH_ZLIB_LEVEL = 1


def encode_batch(kind: int, vehicle: int, rows: np.ndarray, *, compress: bool = False) -> bytes:
    """Pack telemetry rows of one vehicle (a structured array of the kind's dtype), zlib-compressed
    with `compress` (`decode_batch` reads either)."""
    dtype = batch_kind(kind).dtype
    if rows.dtype != dtype:
        raise MessageError(f"batch rows have dtype {rows.dtype}, expected {dtype}")
    if compress:
        data = _BATCH_HEADER.pack(_BATCH_MAGIC, kind, _BATCH_ZLIB, vehicle, len(rows)) + zlib.compress(
            rows.tobytes(), _BATCH_ZLIB_LEVEL)
    else:
        data = _BATCH_HEADER.pack(_BATCH_MAGIC, kind, _BATCH_RAW, vehicle, len(rows)) + rows.tobytes()
    return data + _BATCH_CRC.pack(zlib.crc32(data))


def decode_batch(data: bytes) -> tuple[BatchKind, int, np.ndarray]:
    """Unpack a telemetry batch into (kind, vehicle address, rows); MessageError if malformed."""
    if len(data) < _BATCH_HEADER.size + _BATCH_CRC.size:
        raise MessageError("telemetry batch shorter than its header")
    magic, kind, version, vehicle, count = _BATCH_HEADER.unpack_from(data)
    batch_kind = _BATCH_KINDS.get(kind)
    if magic != _BATCH_MAGIC or version not in (_BATCH_RAW, _BATCH_ZLIB) or batch_kind is None:
        raise MessageError("not a telemetry batch")
    end = len(data) - _BATCH_CRC.size
    if zlib.crc32(memoryview(data)[:end]) != _BATCH_CRC.unpack_from(data, end)[0]:
        raise MessageError("telemetry batch fails its checksum")
    dtype = batch_kind.dtype
    size = count * dtype.itemsize
    offset = _BATCH_HEADER.size
    if version == _BATCH_ZLIB:
        # At most the rows' size is inflated: a corrupt or hostile payload cannot make us allocate more.
        inflate = zlib.decompressobj()
        try:
            data = inflate.decompress(memoryview(data)[offset:end], max(size, 1))  # 0 would not bound it
        except zlib.error as exc:
            raise MessageError(f"telemetry batch does not decompress: {exc}") from None
        if not inflate.eof or inflate.unconsumed_tail or inflate.unused_data:
            raise MessageError(f"telemetry batch size does not match its {count} rows")
        offset, end = 0, len(data)
    if end - offset != size:
        raise MessageError(f"telemetry batch size does not match its {count} rows")
    rows = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    return batch_kind, vehicle, rows


# --------------------------------------------------------------------------------------------------
# Control plane (JSON)
# --------------------------------------------------------------------------------------------------
#
# Every control-plane message is a frozen dataclass whose annotations are its wire types: decoding
# checks every field against its annotation (containers and optionals included) and raises only
# MessageError, so a receiver can count and drop what it cannot use. A field marked `_OMITTED_IF_DEFAULT`
# is left out of the JSON while it holds its default (a field added later keeps older messages' bytes).

_OMITTED_IF_DEFAULT = {"wire": "omitted_if_default"}


class EventKind(StrEnum):
    """What a mission event reports (its value is the `kind` string of the log)."""

    JOINED = "joined"
    FORMATION_CHANGE = "formation_change"
    VEHICLE_LOST = "vehicle_lost"
    FALLBACK_LEADER = "fallback_leader"
    MISSION_END = "mission_end"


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

    `frames_sent` gives, per sender address, how many frames it had reported sent before tick_start
    (on the wire the addresses are decimal strings, JSON's only kind of key).
    When the schedule cannot tell receivers which frames to expect (see
    auvform.comms.lookahead.schedule_predictable), a receiver admits exactly those before starting
    the window (determinism); otherwise it counts them from the schedule itself. `commands` are the
    formation changes that take effect at tick_start. `stop` ends the run.
    """

    window: int
    tick_start: int
    tick_end: int
    frames_sent: dict[int, int] = field(default_factory=dict)
    commands: list[FormationCommand] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)
    stop: bool = False


@dataclass(frozen=True, slots=True)
class WindowReport:
    """Lockstep: an agent finished a window. Carries its pose at the window's end and frame count.

    An agent's final report (`window` -1) also says how many telemetry batches it published
    (`telemetry_batches`; -1 in the others), so that the recorder can tell a log that misses some.
    """

    window: int
    vehicle: str
    tick: int
    frames_sent: int
    x: float
    y: float
    z: float
    psi: float
    telemetry_batches: int = field(default=-1, metadata=_OMITTED_IF_DEFAULT)


@dataclass(frozen=True, slots=True)
class MissionEvent:
    """Something the mission service observed or did (formation change, join, loss, fallback, end).

    `detail` is for people. The end of the mission (`kind` MISSION_END) says whether the run was
    `interrupted` and, from the mission service, how long the stepping took in wall-clock seconds
    (`stepping_s`; None where not measured).
    """

    t: float
    kind: EventKind
    vehicle: str = ""
    detail: str = ""
    wall_time: float = 0.0
    interrupted: bool = field(default=False, metadata=_OMITTED_IF_DEFAULT)
    stepping_s: float | None = field(default=None, metadata=_OMITTED_IF_DEFAULT)


@dataclass(frozen=True, slots=True)
class ProcessExit:
    """A vehicle's agent process is known to have exited (`control/exited/<id>`, from whoever started it
    and saw it end): `code` is its exit status, negative for the signal that killed it."""

    vehicle: str
    code: int


@dataclass(frozen=True, slots=True)
class StartMessage:
    """Realtime: the wall-clock time (s since the Unix epoch) at which simulation time 0 begins."""

    epoch: float


_DECIMAL = re.compile(r"0|[1-9][0-9]{0,2}")
_Check = Callable[[Any, str], Any]


def _fail(path: str, expected: str, value: Any) -> MessageError:
    shown = repr(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    return MessageError(f"{path}: expected {expected}, got {shown}")


def _check_float(value: Any, path: str) -> Any:
    # An integer is a number too, and is kept as it came: what the recorder writes back is then
    # the JSON number it received.
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _fail(path, "a finite number", value)
    return value


def _check_int(value: Any, path: str) -> Any:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(path, "an integer", value)
    return value


def _check_str(value: Any, path: str) -> Any:
    if not isinstance(value, str):
        raise _fail(path, "a string", value)
    return value


def _check_bool(value: Any, path: str) -> Any:
    if not isinstance(value, bool):
        raise _fail(path, "true or false", value)
    return value


def _address_key(key: str, path: str) -> int:
    """A modem address written as a JSON key: a decimal number 0..255 without sign or leading zeros."""
    if not (_DECIMAL.fullmatch(key) and int(key) <= 255):
        raise _fail(path, "a modem address (decimal 0..255) as key", key)
    return int(key)


def _checker(tp: Any, where: str) -> _Check:
    """The check (and conversion from JSON) of a value annotated `tp`; TypeError for an annotation
    the control plane does not use (a programming error, found when the class is first decoded)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        if len(inner) != 1 or len(args) != 2:
            raise TypeError(f"{where}: only `X | None` unions are supported")
        check = _checker(inner[0], where)
        return lambda v, path: None if v is None else check(v, path)
    if origin is list:
        item = _checker(args[0], where)

        def check_list(v: Any, path: str) -> list[Any]:
            if not isinstance(v, list):
                raise _fail(path, "a list", v)
            return [item(x, f"{path}[{i}]") for i, x in enumerate(v)]

        return check_list
    if origin is dict:
        if args[0] is str:
            key: Callable[[str, str], Any] = lambda k, path: k  # noqa: E731 (JSON keys are strings)
        elif args[0] is int:
            key = _address_key
        else:
            raise TypeError(f"{where}: dict keys must be str or int (addresses)")
        value = _checker(args[1], where)

        def check_dict(v: Any, path: str) -> dict[Any, Any]:
            if not isinstance(v, dict):
                raise _fail(path, "an object", v)
            return {key(k, f"{path}.{k}"): value(x, f"{path}.{k}") for k, x in v.items()}

        return check_dict
    if isinstance(tp, type) and issubclass(tp, StrEnum):
        members = {m.value: m for m in tp}
        expected = f"one of {', '.join(members)}"

        def check_enum(v: Any, path: str) -> Any:
            member = members.get(v) if isinstance(v, str) else None
            if member is None:
                raise _fail(path, expected, v)
            return member

        return check_enum
    if dataclasses.is_dataclass(tp):
        return lambda v, path: _from_object(tp, v, path)  # type: ignore[arg-type]
    simple = {float: _check_float, int: _check_int, str: _check_str, bool: _check_bool}
    if tp in simple:
        return simple[tp]
    raise TypeError(f"{where}: unsupported control-plane type {tp!r}")


@dataclass(frozen=True, slots=True)
class _Field:
    name: str
    check: _Check
    required: bool
    omitted_if_default: bool
    default: Any


_FIELDS: dict[type, tuple[_Field, ...]] = {}


def _fields(cls: type) -> tuple[_Field, ...]:
    fields = _FIELDS.get(cls)
    if fields is None:
        hints = typing.get_type_hints(cls)
        fields = tuple(
            _Field(f.name, _checker(hints[f.name], f"{cls.__name__}.{f.name}"),
                   f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING,
                   f.metadata.get("wire") == "omitted_if_default", f.default)
            for f in dataclasses.fields(cls))
        _FIELDS[cls] = fields
    return fields


def _from_object(cls: type, obj: Any, path: str) -> Any:
    if not isinstance(obj, dict):
        raise _fail(path, "an object", obj)
    fields = _fields(cls)
    names = {f.name for f in fields}
    unknown = [k for k in obj if k not in names]
    if unknown:
        raise MessageError(f"{path}: unknown field {unknown[0][:40]!r}")
    values: dict[str, Any] = {}
    for f in fields:
        if f.name in obj:
            values[f.name] = f.check(obj[f.name], f"{path}.{f.name}")
        elif f.required:
            raise MessageError(f"{path}.{f.name}: missing")
    return cls(**values)


def message_from(cls: type[_M], obj: Any) -> _M:
    """A control-plane message of class `cls` from an already parsed JSON value (MessageError if it is
    not one): for readers of logs, which parse many messages at once."""
    return typing.cast(_M, _from_object(cls, obj, cls.__name__))


def decode_json(cls: type[_M], data: bytes) -> _M:
    """Decode a control-plane message of class `cls`; MessageError for anything that is not one."""
    try:
        obj = orjson.loads(data)
    except orjson.JSONDecodeError as exc:
        raise MessageError(f"{cls.__name__}: not JSON ({exc})") from None
    return message_from(cls, obj)


def to_wire(msg: Any) -> dict[str, Any]:
    """A control-plane message as the JSON object it is sent as (fields in declaration order)."""
    out: dict[str, Any] = {}
    for f in _fields(type(msg)):
        value = getattr(msg, f.name)
        if f.omitted_if_default and value == f.default:
            continue
        if isinstance(value, list):
            value = [to_wire(v) if dataclasses.is_dataclass(v) else v for v in value]
        out[f.name] = value
    return out


def encode_json(msg: Any) -> bytes:
    """Encode a control-plane message as compact JSON."""
    return orjson.dumps(to_wire(msg), option=orjson.OPT_NON_STR_KEYS)


def decode_grant(data: bytes) -> Grant:
    """A time grant (`clock/grant`)."""
    return decode_json(Grant, data)


def decode_report(data: bytes) -> WindowReport:
    """A window report (`clock/report/<id>`)."""
    return decode_json(WindowReport, data)


def decode_formation_command(data: bytes) -> FormationCommand:
    """A formation command (`formation/<id>`)."""
    return decode_json(FormationCommand, data)


def decode_mission_event(data: bytes) -> MissionEvent:
    """A mission event (`events`)."""
    return decode_json(MissionEvent, data)


def decode_start(data: bytes) -> StartMessage:
    """The realtime start message (`clock/start`)."""
    return decode_json(StartMessage, data)


def decode_process_exit(data: bytes) -> ProcessExit:
    """A process exit notice (`control/exited/<id>`)."""
    return decode_json(ProcessExit, data)
