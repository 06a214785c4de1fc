"""Load a run log into numpy arrays (for `auvsim analyze` and for notebooks).

    run = load_run("runs/x/run.mcap")
    run.truth["f1"]["x"]        # TRUTH_DTYPE rows of follower f1, sorted by t

Only our own JSON topics are decoded; the Foxglove display topics are skipped. A finished file is
read through its summary section and indexes; a file without one (the writer was killed, or the file
was cut) is scanned for every complete chunk, and the Run says so (`truncated`, `warnings`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import operator
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from auvform.errors import AuvsimError
from auvform.formation import FormationSchedule
from auvform.messages import (
    MODEM_EVENT_DTYPE,
    BatchKind,
    FormationCommand,
    MessageError,
    MissionEvent,
    message_from,
)
from auvform.recording import topics
from auvform.recording.log_reader import read_log
from auvform.recording.run_log import RunInfo, VehicleInfo

_KINDS = {kind.schema: kind for kind in BatchKind}
_TIME_TOL = 1e-9
_OUR_SCHEMAS = {*_KINDS, topics.FORMATION_SCHEMA, topics.MISSION_EVENT_SCHEMA, topics.SUMMARY_SCHEMA}


class LazyRows(Mapping[str, np.ndarray]):
    """Per-vehicle rows decoded from their JSON messages on first access (then kept).

    Decoding JSON is most of the cost of loading, so a topic family nobody looks at (e.g. the
    controller rows when only metrics are wanted) costs nothing.
    """

    def __init__(self, kind: BatchKind, warnings: list[str]) -> None:
        self._kind = kind
        self._warnings = warnings
        self._payloads: dict[str, list[tuple[str, list[bytes]]]] = {}
        self._rows: dict[str, np.ndarray] = {}

    def add(self, vehicle_id: str, topic: str, payloads: list[bytes]) -> None:
        """Messages of one channel of `vehicle_id`."""
        self._payloads.setdefault(vehicle_id, []).append((topic, payloads))

    def __getitem__(self, vehicle_id: str) -> np.ndarray:
        if vehicle_id not in self._rows:
            parts = [decode_rows(p, self._kind, self._warnings, topic)
                     for topic, p in self._payloads[vehicle_id]]
            rows = np.concatenate(parts) if len(parts) > 1 else parts[0]
            self._rows[vehicle_id] = rows[np.argsort(rows["t"], kind="stable")]
        return self._rows[vehicle_id]

    def __contains__(self, vehicle_id: object) -> bool:
        # Mapping's default would decode the rows just to answer.
        return vehicle_id in self._payloads

    def __iter__(self) -> Iterator[str]:
        return iter(self._payloads)

    def __len__(self) -> int:
        return len(self._payloads)


class RowsUntil(Mapping[str, np.ndarray]):
    """Per-vehicle rows (sorted by t) cut at a time: the rows with t <= t_end, cut on access."""

    def __init__(self, rows: Mapping[str, np.ndarray], t_end: float) -> None:
        self._rows = rows
        self._t_end = t_end

    def __getitem__(self, vehicle_id: str) -> np.ndarray:
        rows = self._rows[vehicle_id]
        return rows[: int(np.searchsorted(rows["t"], self._t_end + _TIME_TOL, side="right"))]

    def __contains__(self, vehicle_id: object) -> bool:
        return vehicle_id in self._rows

    def __iter__(self) -> Iterator[str]:
        return iter(self._rows)

    def __len__(self) -> int:
        return len(self._rows)


@dataclass(frozen=True)
class Run:
    """A run log's contents as arrays. Vehicle-keyed dicts use vehicle ids; rows are sorted by time."""

    path: Path
    vehicles: tuple[VehicleInfo, ...]
    truth: Mapping[str, np.ndarray]
    """TRUTH_DTYPE rows per vehicle."""
    controller: Mapping[str, np.ndarray]
    """CONTROLLER_DTYPE rows per vehicle (followers)."""
    modem: Mapping[str, np.ndarray]
    """MODEM_EVENT_DTYPE rows per recording vehicle."""
    formation_commands: tuple[FormationCommand, ...]
    mission_events: tuple[MissionEvent, ...]
    metadata: dict[str, dict[str, str]]
    info: RunInfo | None
    summary: dict[str, Any] | None
    truncated: bool
    warnings: list[str] = field(default_factory=list)
    """What was lost or malformed (lazy decoding may add to it)."""
    link: Mapping[str, np.ndarray] = field(default_factory=dict)
    """LINK_DTYPE rows per receiving vehicle (physical channels only; empty otherwise)."""
    navigation: Mapping[str, np.ndarray] = field(default_factory=dict)
    """NAVIGATION_DTYPE rows per vehicle with modelled navigation (none: it knew its pose)."""
    ranges: Mapping[str, np.ndarray] = field(default_factory=dict)
    """RANGE_DTYPE rows per measuring vehicle."""
    max_gap_s: float | None = None
    """Truth rows further apart than this are a gap that metrics do not interpolate across (tracks
    from a ROS 2 bag, `auvform.analysis.bag`); None for our own logs, whose ticks are uniform."""
    current: Mapping[str, np.ndarray] = field(default_factory=dict)
    """CURRENT_DTYPE rows per vehicle (runs with an ocean current only)."""

    def rows(self, kind: BatchKind) -> Mapping[str, np.ndarray]:
        """The rows of one kind of telemetry per vehicle (the attribute named by the kind's stem)."""
        rows: Mapping[str, np.ndarray] = getattr(self, kind.stem)
        return rows

    @property
    def missing_telemetry(self) -> dict[str, int]:
        """Per vehicle, how many telemetry batches it published never reached the log (as the
        recorder's summary says; empty for a complete log)."""
        return missing_batches(self.summary)

    @property
    def ids(self) -> list[str]:
        """Vehicle ids in mission order."""
        return [v.id for v in self.vehicles]

    @property
    def leader_id(self) -> str | None:
        """The first vehicle whose role is leader."""
        return next((v.id for v in self.vehicles if v.role == "leader"), None)

    @property
    def follower_ids(self) -> list[str]:
        """Vehicles whose role is follower, in mission order."""
        return [v.id for v in self.vehicles if v.role == "follower"]

    def address(self, vehicle_id: str) -> int:
        """Modem address of a vehicle."""
        return next(v.address for v in self.vehicles if v.id == vehicle_id)

    def modem_events(self) -> np.ndarray:
        """Every recorded modem event, all vehicles together, sorted by time."""
        parts = list(self.modem.values())
        if not parts:
            return np.zeros(0, dtype=MODEM_EVENT_DTYPE)
        events = np.concatenate(parts)
        return events[np.argsort(events["t"], kind="stable")]

    def schedule(self) -> FormationSchedule:
        """The formations in force over time."""
        return FormationSchedule(self.leader_id, self.formation_commands)

    @property
    def t_start(self) -> float:
        """Earliest truth time (s), 0 without truth."""
        starts = [float(r["t"][0]) for r in self.truth.values() if len(r)]
        return min(starts) if starts else 0.0

    @property
    def t_end(self) -> float:
        """Latest truth time (s), 0 without truth."""
        ends = [float(r["t"][-1]) for r in self.truth.values() if len(r)]
        return max(ends) if ends else 0.0

    def until(self, t_end: float) -> Run:
        """This run with every row and formation command after `t_end` left out (mission events,
        the record of what happened, stay)."""
        def cut(rows: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
            return RowsUntil(rows, t_end)

        # Any: the attributes are the kinds' stems, which mypy cannot match to the fields.
        telemetry: dict[str, Any] = {kind.stem: cut(self.rows(kind)) for kind in BatchKind}
        return dataclasses.replace(
            self, **telemetry,
            formation_commands=tuple(c for c in self.formation_commands if c.t <= t_end + _TIME_TOL))


def missing_batches(summary: Mapping[str, Any] | None) -> dict[str, int]:
    """The summary's telemetry batches that did not arrive, per vehicle (anything malformed: none)."""
    found = summary.get(topics.SUMMARY_MISSING_BATCHES) if summary is not None else None
    if not isinstance(found, dict):
        return {}
    return {str(vid): n for vid, n in found.items() if isinstance(n, int) and n > 0}


def _decode_objects(payloads: list[bytes], warnings: list[str], topic: str) -> list[Any]:
    # One orjson.loads over the joined payloads: much cheaper than one call per message.
    try:
        return orjson.loads(b"[" + b",".join(payloads) + b"]")
    except (json.JSONDecodeError, UnicodeDecodeError):
        pass
    objs, bad = [], 0
    for p in payloads:
        try:
            objs.append(orjson.loads(p))
        except (json.JSONDecodeError, UnicodeDecodeError):
            bad += 1
    warnings.append(f"{topic}: {bad} message(s) are not valid JSON; skipped")
    return objs


def _code(name: str, table: Mapping[str, int], dtype: np.dtype) -> int:
    # The writer writes a code it has no label for as the number itself (read here as its digits);
    # anything else maps to the maximum.
    if name in table:
        return table[name]
    if name.isdigit() and int(name) <= np.iinfo(dtype).max:
        return int(name)
    return int(np.iinfo(dtype).max)


# Rows decoded per pass: the parsed JSON objects are large, so a long log is decoded in pieces.
_DECODE_BATCH = 20_000


def decode_rows(payloads: list[bytes], kind: BatchKind, warnings: list[str], topic: str = "") -> np.ndarray:
    """The messages of a topic of one kind of telemetry as a structured array, in message order."""
    if len(payloads) > _DECODE_BATCH:
        parts = [_decode_row_batch(payloads[i:i + _DECODE_BATCH], kind, warnings, topic)
                 for i in range(0, len(payloads), _DECODE_BATCH)]
        return np.concatenate(parts)
    return _decode_row_batch(payloads, kind, warnings, topic)


def _decode_row_batch(payloads: list[bytes], kind: BatchKind, warnings: list[str], topic: str) -> np.ndarray:
    dtype = kind.dtype
    # The labels of coded columns and the codes they stand for.
    codes = {column: {label: code for code, label in labels.items()}
             for column, labels in kind.column_labels().items()}
    objs = _decode_objects(payloads, warnings, topic)
    names = dtype.names or ()
    getter = operator.itemgetter(*names)
    # Strings stay strings in a temporary array and become their codes column by column.
    tmp_dtype = np.dtype([(n, "U32" if n in codes else dtype[n]) for n in names])
    try:
        rows = np.array([getter(o) for o in objs], dtype=tmp_dtype)
    except (KeyError, TypeError, ValueError):
        good = []
        for o in objs:
            with contextlib.suppress(KeyError, TypeError, ValueError):
                good.append(np.array([getter(o)], dtype=tmp_dtype))
        warnings.append(f"{topic}: {len(objs) - len(good)} message(s) do not match {kind.schema}; skipped")
        rows = np.concatenate(good) if good else np.zeros(0, dtype=tmp_dtype)
    out = np.empty(len(rows), dtype=dtype)
    for n in names:
        if n in codes:
            values, inverse = np.unique(rows[n], return_inverse=True)
            out[n] = np.array([_code(str(v), codes[n], dtype[n]) for v in values], dtype=dtype[n])[inverse]
        else:
            out[n] = rows[n]
    return out


def _vehicles(metadata: Mapping[str, Mapping[str, str]], per_vehicle: list[str],
              warnings: list[str]) -> tuple[VehicleInfo, ...]:
    try:
        vehicles = VehicleInfo.from_metadata(metadata)
    except AuvsimError as exc:
        warnings.append(str(exc))
    else:
        if vehicles is not None:
            return vehicles
    # No vehicle list: rebuild one from the per-vehicle channels (roles unknown: the first one leads).
    warnings.append("no vehicle list in the log: vehicles inferred from its topics")
    return tuple(VehicleInfo(vid, i, "leader" if i == 0 else "follower", "unknown")
                 for i, vid in enumerate(dict.fromkeys(per_vehicle)))


def load_run(path: Path | str) -> Run:
    """Load a run log. Raises AuvsimError if the file is missing, empty or not MCAP."""
    path = Path(path)
    contents = read_log(path, lambda channel, schema: schema is not None and schema.name in _OUR_SCHEMAS)
    warnings: list[str] = []
    truncated = not contents.footer
    if truncated:
        end = contents.last_log_time_ns / 1e9
        warnings.append(f"{path}: the log was not finished (writer killed or file cut): recovered "
                        f"{contents.chunks} complete chunk(s), data up to t={end:g} s")
    warnings.extend(f"{path}: {p}" for p in contents.problems)

    rows = {kind: LazyRows(kind, warnings) for kind in BatchKind}
    # Any: the attributes are the kinds' stems, which mypy cannot match to the fields.
    telemetry: dict[str, Any] = {kind.stem: rows[kind] for kind in BatchKind}
    commands: list[FormationCommand] = []
    events: list[MissionEvent] = []
    summary: dict[str, Any] | None = None
    per_vehicle: list[str] = []
    for cid, payloads in contents.messages.items():
        channel = contents.channels[cid]
        schema_name = contents.schemas[channel.schema_id].name
        vid = channel.metadata.get(topics.VEHICLE_KEY, channel.topic.strip("/").split("/")[0])
        kind = _KINDS.get(schema_name)
        if kind is not None:
            per_vehicle.append(vid)
            if payloads:
                rows[kind].add(vid, channel.topic, payloads)
        elif schema_name == topics.FORMATION_SCHEMA:
            commands.extend(_dataclasses(FormationCommand, payloads, warnings, channel.topic))
        elif schema_name == topics.MISSION_EVENT_SCHEMA:
            events.extend(_dataclasses(MissionEvent, payloads, warnings, channel.topic))
        elif schema_name == topics.SUMMARY_SCHEMA and payloads:
            objs = _decode_objects(payloads, warnings, channel.topic)
            summary = objs[-1] if objs and isinstance(objs[-1], dict) else None

    rejected = summary.get("rejected_messages") if summary is not None else None
    if isinstance(rejected, int) and rejected > 0:
        warnings.append(f"{path}: the recorder refused {rejected} malformed or damaged message(s): "
                        "the rows of any telemetry batch among them are missing")
    for vid, n in missing_batches(summary).items():
        warnings.append(f"{path}: {n} telemetry batch(es) of {vid} did not arrive: its rows are incomplete")
    try:
        info = RunInfo.from_metadata(contents.metadata, contents.attachments)
    except AuvsimError as exc:
        warnings.append(f"{path}: {exc}")
        info = None
    return Run(
        path=path,
        vehicles=_vehicles(contents.metadata, per_vehicle, warnings),
        **telemetry,
        formation_commands=tuple(sorted(commands, key=lambda c: c.t)),
        mission_events=tuple(sorted(events, key=lambda e: e.t)),
        metadata=contents.metadata, info=info, summary=summary, truncated=truncated,
        warnings=warnings,
    )


def _dataclasses(cls: type, payloads: list[bytes], warnings: list[str], topic: str) -> list[Any]:
    out: list[Any] = []
    for obj in _decode_objects(payloads, warnings, topic):
        try:
            out.append(message_from(cls, obj))
        except MessageError as exc:
            warnings.append(f"{topic}: a message does not match {cls.__name__} ({exc}); skipped")
    return out
