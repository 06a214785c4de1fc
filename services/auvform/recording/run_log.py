"""The MCAP run log: writer, and the run information needed to repeat a run.

One file per run, zstd-compressed chunks, summary section and indexes. Every message's log time and
publish time are its simulation time in nanoseconds, so the file plays back in simulation time; each
channel numbers its messages from 0. The file is written in place (no temporary file, no user-space
buffer), so after a `kill -9` it holds every chunk completed so far: at most one chunk (`chunk_size`
bytes of messages, or `flush_interval_s` of wall time) is lost.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, cast

import numpy as np
from mcap.writer import CompressionType, Writer

from auvform import __version__
from auvform.errors import AuvsimError, ConfigError, InputError
from auvform.formation import FormationSchedule
from auvform.messages import (
    BatchKind,
    FormationCommand,
    MessageError,
    MissionEvent,
    Recorded,
    message_from,
    to_wire,
)
from auvform.recording import topics
from auvform.recording.display import (
    SCENE_LAG_S,
    DisplayDecimator,
    DisplayMessage,
    display_channels,
    log_entry,
    to_ns,
)
from auvform.recording.encode import ENCODERS, dumps
from auvform.recording.log_reader import read_log
from auvform.recording.schemas import PHYSICAL_SCHEMAS, SCHEMAS, WHEN_WRITTEN_SCHEMAS, schema_bytes
from auvform.recording.style import rgb, vehicle_colors

if TYPE_CHECKING:
    from auvform.recording.live import LiveSink

# Large enough for good zstd ratios, small enough that a killed run loses little: about 1700
# messages, some 5 s of simulation time of 16 vehicles at 10 Hz. In slow (realtime) runs the wall-clock
# flush bounds the loss instead.
DEFAULT_CHUNK_SIZE = 512 * 1024
DEFAULT_FLUSH_INTERVAL_S = 5.0

# MCAP log times are unsigned 64-bit nanoseconds; a simulation time must fit with room to spare.
MAX_TIME_S = 2.0**62 / 1e9
_ID_PATTERN = re.compile(r"[A-Za-z0-9_.-]+")
_WARNING_WORDS = ("lost", "loss", "fault", "fallback", "fail", "timeout", "error", "abort", "interrupt")


class MetadataKeys:
    """Keys of the "auvsim" metadata record (all values are strings)."""

    MISSION_NAME = "mission_name"
    SEED = "seed"
    OVERRIDES = "overrides"  # JSON list of "path=value" strings
    VERSION = "version"
    COMMIT = "git_commit"
    CONFIG = "resolved_config"  # JSON of the resolved mission
    MISSION_FILE = "mission_file"
    MISSION_TEXT = "mission_text"  # optional: the mission text also travels as the mission.yaml attachment


@dataclass(frozen=True, slots=True)
class VehicleInfo:
    """A vehicle of the run as the log describes it: id, modem address, role and dynamics model."""

    id: str
    address: int
    role: str
    model: str

    def __post_init__(self) -> None:
        if not _ID_PATTERN.fullmatch(self.id):
            raise ConfigError("id", f"must be letters, digits, '_', '.' or '-' (got {self.id!r})")
        if not 0 <= self.address <= 255:
            raise ConfigError("address", f"must be in 0..255 (got {self.address})")
        if self.role not in ("leader", "follower"):
            raise ConfigError("role", f"must be 'leader' or 'follower' (got {self.role!r})")

    @staticmethod
    def to_metadata(vehicles: Sequence[VehicleInfo]) -> dict[str, str]:
        """The "auvsim.vehicles" metadata record of a run's vehicles."""
        return {"vehicles": json.dumps([asdict(v) for v in vehicles])}

    @staticmethod
    def from_metadata(metadata: Mapping[str, Mapping[str, str]]) -> tuple[VehicleInfo, ...] | None:
        """The vehicles of a log's "auvsim.vehicles" record; None without one, AuvsimError if malformed."""
        record = metadata.get(topics.VEHICLES_METADATA_NAME)
        if record is None:
            return None
        try:
            items = json.loads(record["vehicles"])
            if not isinstance(items, list):
                raise MessageError("not a list")
            return tuple(message_from(VehicleInfo, item) for item in items)
        except (KeyError, ValueError, AuvsimError) as exc:  # MessageError and JSON errors are ValueErrors
            raise AuvsimError(f"the vehicle list in the metadata is malformed ({exc})") from None


@dataclass(frozen=True, slots=True)
class RunInfo:
    """What a run log records about how the run was made: enough to repeat it.

    The one vocabulary of the "auvsim" metadata record: the recording writes it with `to_metadata`
    (and the mission text as the mission.yaml attachment) and readers get it back with
    `from_metadata`.
    """

    mission_text: str
    config_json: str
    seed: int
    overrides: tuple[str, ...]
    version: str
    commit: str
    mission_name: str = ""
    mission_file: str = ""

    def to_metadata(self) -> dict[str, str]:
        """The "auvsim" metadata record (string to string, see MetadataKeys)."""
        return {
            MetadataKeys.MISSION_NAME: self.mission_name,
            MetadataKeys.SEED: str(self.seed),
            MetadataKeys.OVERRIDES: json.dumps(list(self.overrides)),
            MetadataKeys.VERSION: self.version,
            MetadataKeys.COMMIT: self.commit,
            MetadataKeys.CONFIG: self.config_json,
            MetadataKeys.MISSION_FILE: self.mission_file,
        }

    def to_attachments(self) -> dict[str, bytes]:
        """The attachments that carry the rest of the run information (the mission text)."""
        return {topics.MISSION_ATTACHMENT: self.mission_text.encode()}

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, Mapping[str, str]],
                      attachments: Mapping[str, bytes]) -> RunInfo | None:
        """RunInfo from a log's metadata records and attachments; None without an "auvsim" record.

        Raises AuvsimError if the record is there but its seed or overrides are malformed.
        """
        meta = metadata.get(topics.RUN_METADATA_NAME)
        if meta is None:
            return None
        attachment = attachments.get(topics.MISSION_ATTACHMENT)
        if attachment:
            text = attachment.decode("utf-8", errors="replace")
        else:
            text = meta.get(MetadataKeys.MISSION_TEXT, "")
        try:
            seed = int(meta.get(MetadataKeys.SEED, ""))
        except ValueError:
            seed_text = meta.get(MetadataKeys.SEED)
            raise AuvsimError(f"the recorded seed {seed_text!r} is not an integer") from None
        try:
            overrides = json.loads(meta.get(MetadataKeys.OVERRIDES, "[]"))
        except json.JSONDecodeError:
            overrides = None
        if not (isinstance(overrides, list) and all(isinstance(o, str) for o in overrides)):
            raise AuvsimError("the recorded overrides are not a JSON list of strings")
        config_json = meta.get(MetadataKeys.CONFIG, "")
        if config_json:  # its readers (analysis, reruns) take it as a JSON object
            try:
                config = json.loads(config_json)
            except json.JSONDecodeError:
                config = None
            if not isinstance(config, dict):
                raise AuvsimError("the recorded configuration is not a JSON object")
        return cls(mission_text=text, config_json=config_json, seed=seed,
                   overrides=tuple(overrides), version=meta.get(MetadataKeys.VERSION, ""),
                   commit=meta.get(MetadataKeys.COMMIT, ""),
                   mission_name=meta.get(MetadataKeys.MISSION_NAME, ""),
                   mission_file=meta.get(MetadataKeys.MISSION_FILE, ""))


class _DirectFile:
    """A write-only file with no user-space buffer: each write reaches the OS at once.

    The mcap writer hands over whole chunks, so this costs nothing; what it buys is that a killed
    process leaves every finished chunk in the file instead of losing a Python-side buffer.
    """

    def __init__(self, path: Path) -> None:
        self._path = path
        self._f = open(path, "wb", buffering=0)  # noqa: SIM115 (closed by RunLogWriter.close)

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        done = 0
        try:
            while done < len(view):
                done += self._f.write(view[done:]) or 0
        except OSError as exc:  # a full disk or a file size limit: named, not a traceback
            raise AuvsimError(f"{self._path}: cannot write the log: {exc.strerror or exc}") from None
        return done

    def tell(self) -> int:
        return self._f.tell()

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._f.close()


class RunLogWriter:
    """Writes one run's MCAP log: NED telemetry, mission topics and the Foxglove display topics.

    `metadata` (string to string, see MetadataKeys) becomes the "auvsim" metadata record; each of
    `attachments` becomes an MCAP attachment (e.g. "mission.yaml"). Display topics (poses, /tf, the
    scene) are decimated to `display_rate_hz` of simulation time and also go to `live` if given; the
    writer owns `live` and closes it. A scene waits up to `scene_lag_s` of simulation time for
    vehicles whose telemetry comes later than others'. Invalid telemetry (unknown vehicle, wrong
    dtype, bad times) raises MessageError, as for any malformed message. Not thread-safe: call from
    one thread.
    """

    def __init__(self, path: Path, vehicles: Sequence[VehicleInfo], *, metadata: Mapping[str, str],
                 attachments: Mapping[str, bytes] | None = None, display_rate_hz: float = 2.0,
                 live: LiveSink | None = None, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 flush_interval_s: float | None = DEFAULT_FLUSH_INTERVAL_S,
                 scene_lag_s: float = SCENE_LAG_S, physical: bool = False) -> None:
        if not (math.isfinite(display_rate_hz) and display_rate_hz > 0):
            raise ConfigError("display_rate_hz", f"must be a positive number (got {display_rate_hz})")
        ids = [v.id for v in vehicles]
        if len(set(ids)) != len(ids) or len({v.address for v in vehicles}) != len(ids):
            raise ConfigError("vehicles", f"ids and addresses must be unique (got {ids})")
        self.path = Path(path)
        self.vehicles = tuple(vehicles)
        self._vehicle_ids = set(ids)
        self._live = live
        self._flush_interval_s = flush_interval_s
        self._last_flush = time.monotonic()
        self._closed = False
        try:
            self._file = _DirectFile(self.path)
        except OSError as exc:
            raise AuvsimError(f"cannot create the run log {self.path}: {exc.strerror}") from None
        # The writer only writes and asks for the position (what _DirectFile implements of a file).
        self._mcap = Writer(cast(IO[bytes], self._file), chunk_size=chunk_size,
                            compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"auvsim {__version__}")
        # Metadata and attachments go first, outside the chunks: a truncated file still has them.
        self._mcap.add_metadata(topics.RUN_METADATA_NAME, {str(k): str(v) for k, v in metadata.items()})
        self._mcap.add_metadata(topics.VEHICLES_METADATA_NAME, VehicleInfo.to_metadata(self.vehicles))
        for name, data in (attachments or {}).items():
            self._mcap.add_attachment(create_time=time.time_ns(), log_time=0, name=name,
                                      media_type=_media_type(name), data=bytes(data))
        # A physical channel's log has every drop reason and a link-quality topic per vehicle.
        self._schema_ids = {name: self._mcap.register_schema(name, topics.SCHEMA_ENCODING,
                                                             schema_bytes(name, physical))
                            for name in (PHYSICAL_SCHEMAS if physical else SCHEMAS)}
        self._channel_ids: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        opened = [k for k in BatchKind if k.recorded is Recorded.ALWAYS]
        opened_physical = [k for k in BatchKind if k.recorded is Recorded.PHYSICAL] if physical else []
        for v in self.vehicles:
            per_vehicle = {topics.VEHICLE_KEY: v.id}
            for kind in opened:
                self._register(kind.topic(v.id), kind.schema, per_vehicle)
            self._register(topics.pose_topic(v.id), topics.POSE_SCHEMA, per_vehicle)
            for kind in opened_physical:
                self._register(kind.topic(v.id), kind.schema, per_vehicle)
        for topic, schema in ((topics.FORMATION_TOPIC, topics.FORMATION_SCHEMA),
                              (topics.MISSION_EVENTS_TOPIC, topics.MISSION_EVENT_SCHEMA),
                              (topics.SUMMARY_TOPIC, topics.SUMMARY_SCHEMA),
                              (topics.TF_TOPIC, topics.TRANSFORM_SCHEMA),
                              (topics.SCENE_TOPIC, topics.SCENE_SCHEMA),
                              (topics.LOG_TOPIC, topics.LOG_SCHEMA)):
            self._register(topic, schema, {})
        leaders = [v.id for v in self.vehicles if v.role == "leader"]
        self._schedule = FormationSchedule(leaders[0] if leaders else None)
        colors = {vid: rgb(c) for vid, c in vehicle_colors(ids).items()}
        self._display = DisplayDecimator(ids, [v.id for v in self.vehicles if v.role == "follower"],
                                         {v.address: v.id for v in self.vehicles}, display_rate_hz,
                                         self._schedule, colors, scene_lag_s)
        self._last_time_ns = 0

    # --- public API ------------------------------------------------------------------------------

    def write_rows(self, kind: BatchKind, vehicle_id: str, rows: np.ndarray) -> None:
        """Telemetry rows of one vehicle (of `kind`'s dtype; sorted by time here if they are not),
        and the display messages they are due for. The channels of a kind recorded only when
        written are registered with its first rows, so that logs of runs without it do not change;
        rows of a physical channel's kind in a log without one raise MessageError."""
        rows = self._rows(vehicle_id, rows, kind.dtype)
        topic = kind.topic(vehicle_id)
        if topic not in self._channel_ids:
            if kind.recorded is not Recorded.WHEN_WRITTEN:
                raise MessageError(f"{kind.name.lower()} rows of {vehicle_id} in a log without a "
                                   f"{kind.recorded.value} channel")
            metadata = {topics.VEHICLE_KEY: vehicle_id}
            self._ensure_channel(topic, kind.schema, metadata)
            for display_topic, schema, per_vehicle in display_channels(kind, vehicle_id):
                self._ensure_channel(display_topic, schema, metadata if per_vehicle else {})
        self._write_rows(topic, rows, kind)
        for msg in self._display.add(kind, vehicle_id, rows):
            self._write_display(msg)
        self._maybe_flush()

    def write_formation_command(self, cmd: FormationCommand) -> None:
        """A formation command (the initial formation at t=0 included); also logged to /log."""
        t_ns = self._time_ns(cmd.t)
        if not all(math.isfinite(v) for v in (cmd.l_d, cmd.alpha_d, cmd.depth_offset)):
            raise MessageError(f"formation command for {cmd.follower} has a non-finite value")
        self._write(topics.FORMATION_TOPIC, t_ns, dumps(asdict(cmd)))
        self._schedule.add(cmd)
        leader = f", following {cmd.leader}" if cmd.leader else ""
        label = f" '{cmd.label}'" if cmd.label else ""
        text = (f"{cmd.follower}: formation{label} l_d={cmd.l_d:g} m "
                f"alpha_d={math.degrees(cmd.alpha_d):g} deg depth_offset={cmd.depth_offset:g} m{leader}")
        self._write_display(DisplayMessage(topics.LOG_TOPIC, topics.LOG_SCHEMA, t_ns,
                                           dumps(log_entry(cmd.t, "INFO", text, "mission"))))

    def write_mission_event(self, ev: MissionEvent) -> None:
        """A mission event; also logged to /log (as a warning for losses, faults and fallbacks)."""
        t_ns = self._time_ns(ev.t)
        self._write(topics.MISSION_EVENTS_TOPIC, t_ns, dumps(to_wire(ev)))
        level = "WARNING" if any(w in ev.kind.lower() for w in _WARNING_WORDS) else "INFO"
        text = " ".join(part for part in (ev.kind, ev.vehicle, ev.detail) if part)
        self._write_display(DisplayMessage(topics.LOG_TOPIC, topics.LOG_SCHEMA, t_ns,
                                           dumps(log_entry(ev.t, level, text, "mission"))))

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """The run summary (a JSON object), stamped with the latest simulation time written."""
        if not isinstance(summary, Mapping):
            raise TypeError(f"the run summary must be a mapping (got {type(summary).__name__})")
        self._write(topics.SUMMARY_TOPIC, self._last_time_ns, dumps(dict(summary)))

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (bounds what a crash can lose)."""
        self._check_open()
        self._mcap.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Write the pending scenes, the summary section and indexes, and close the file (idempotent)."""
        if self._closed:
            return
        try:
            for msg in self._display.finish():
                self._write_display(msg)
            self._mcap.finish()
        finally:
            self._closed = True
            self._file.close()
            if self._live is not None:
                self._live.close()

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # --- internals -------------------------------------------------------------------------------

    def _register(self, topic: str, schema: str, metadata: dict[str, str]) -> None:
        cid = self._mcap.register_channel(topic, topics.MESSAGE_ENCODING, self._schema_ids[schema], metadata)
        self._channel_ids[topic] = cid
        self._sequence[cid] = 0
        if self._live is not None and schema.startswith("foxglove."):
            self._live.advertise(topic, schema, SCHEMAS.get(schema) or WHEN_WRITTEN_SCHEMAS[schema])

    def _ensure_channel(self, topic: str, schema: str, metadata: dict[str, str]) -> None:
        if topic in self._channel_ids:
            return
        if schema not in self._schema_ids:
            self._schema_ids[schema] = self._mcap.register_schema(schema, topics.SCHEMA_ENCODING,
                                                                  schema_bytes(schema))
        self._register(topic, schema, metadata)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"the run log {self.path} is closed")

    def _rows(self, vehicle_id: str, rows: np.ndarray, dtype: np.dtype) -> np.ndarray:
        self._check_open()
        if vehicle_id not in self._vehicle_ids:
            raise MessageError(f"telemetry of unknown vehicle {vehicle_id!r}")
        if not isinstance(rows, np.ndarray) or rows.dtype != dtype:
            raise MessageError(f"telemetry rows of {vehicle_id} have the wrong dtype")
        t = rows["t"]
        if not (np.isfinite(t).all() and (t >= 0).all() and (t <= MAX_TIME_S).all()):
            raise MessageError(f"telemetry rows of {vehicle_id} have times outside 0..{MAX_TIME_S:g} s")
        if len(t) > 1 and (np.diff(t) < 0).any():
            rows = rows[np.argsort(t, kind="stable")]
        return rows

    def _time_ns(self, t: float) -> int:
        self._check_open()
        if not (math.isfinite(t) and 0 <= t <= MAX_TIME_S):
            raise MessageError(f"simulation time {t} is not finite and in 0..{MAX_TIME_S:g} s")
        return to_ns(t)

    def _write_rows(self, topic: str, rows: np.ndarray, kind: BatchKind) -> None:
        times = np.rint(rows["t"] * 1e9).astype(np.int64).tolist()
        cid = self._channel_ids[topic]
        seq = self._sequence[cid]
        add = self._mcap.add_message
        for t_ns, data in zip(times, ENCODERS[kind].encode(rows), strict=True):
            add(cid, t_ns, data, t_ns, seq)
            seq += 1
        self._sequence[cid] = seq
        if times:
            self._last_time_ns = max(self._last_time_ns, max(times))

    def _write(self, topic: str, t_ns: int, data: bytes) -> None:
        self._check_open()
        cid = self._channel_ids[topic]
        self._mcap.add_message(cid, t_ns, data, t_ns, self._sequence[cid])
        self._sequence[cid] += 1
        self._last_time_ns = max(self._last_time_ns, t_ns)

    def _write_display(self, msg: DisplayMessage) -> None:
        self._write(msg.topic, msg.log_time_ns, msg.data)
        if self._live is not None:
            self._live.publish(msg.topic, msg.data, msg.log_time_ns)
            if msg.topic == topics.SCENE_TOPIC:
                self._live.broadcast_time(msg.log_time_ns)

    def _maybe_flush(self) -> None:
        interval = self._flush_interval_s
        if interval is not None and time.monotonic() - self._last_flush > interval:
            self.flush()


def _media_type(name: str) -> str:
    suffix = Path(name).suffix.lower()
    return {".yaml": "application/yaml", ".yml": "application/yaml", ".json": "application/json",
            ".txt": "text/plain"}.get(suffix, "application/octet-stream")


def read_run_info(path: Path) -> RunInfo:
    """The run information recorded in a run log (works on truncated logs too).

    Raises InputError (exit 2) if the file is not an MCAP run log written by auvsim.
    """
    contents = read_log(Path(path), lambda channel, schema: False, decode_chunks=False)
    try:
        info = RunInfo.from_metadata(contents.metadata, contents.attachments)
    except AuvsimError as exc:
        raise InputError(f"{path}: {exc}") from None
    if info is None:
        raise InputError(f"{path}: no '{topics.RUN_METADATA_NAME}' metadata: not a run log of auvsim")
    return info
