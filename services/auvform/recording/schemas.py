"""The JSON Schemas registered in a run log: ours (NED data) and Foxglove's display types.

Ours follow JSON Schema draft 2020-12. Non-finite floats are written as null, so every float field
admits null. The Foxglove schemas mirror the JSON Schemas Foxglove publishes for its well-known types
(foxglove-sdk `schemas/jsonschema/*.json`), without the optional `message_id` and `lineage` fields,
which we never write.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from auvform.messages import (
    BatchKind,
    ControllerMode,
    DropReason,
    EventKind,
    FixKind,
    ModemEventKind,
    Recorded,
)
from auvform.recording import topics

Schema = dict[str, Any]

_DRAFT = "https://json-schema.org/draft/2020-12/schema"

_UNITS = {
    "t": "simulation time (s)",
    "x": "north (m, NED)", "y": "east (m, NED)", "z": "depth (m, NED, down positive)",
    "phi": "roll (rad)", "theta": "pitch (rad)", "psi": "yaw from north, clockwise (rad)",
    "u": "surge (m/s)", "v": "sway (m/s)", "w": "heave (m/s)",
    "p": "roll rate (rad/s)", "q": "pitch rate (rad/s)", "r": "yaw rate (rad/s)",
    "rudder": "rudder angle (rad)", "stern": "stern plane angle (rad)", "rpm": "propeller speed (rpm)",
    "u_ref": "commanded surge (m/s)", "r_ref": "commanded yaw rate (rad/s)", "z_ref": "commanded depth (m)",
    "est_x": "estimated leader north (m)", "est_y": "estimated leader east (m)",
    "est_z": "estimated leader depth (m)", "est_psi": "estimated leader yaw (rad)",
    "est_age": "age of the newest leader sample (s)",
    "des_x": "desired point north (m)", "des_y": "desired point east (m)", "des_z": "desired depth (m)",
    "drv_x": "driven point north (m)", "drv_y": "driven point east (m)",
    "d_driven": "distance to the driven point (m)", "d_desired": "distance to the desired point (m)",
    "psi_driven": "bearing of the driven point (rad)", "psi_desired": "bearing of the desired point (rad)",
    "l_d": "formation distance (m)", "alpha_d": "formation angle (rad)",
}


def _float(name: str) -> Schema:
    return {"type": ["number", "null"], "description": _UNITS.get(name, name)}


def _object(title: str, description: str, properties: dict[str, Schema],
            optional: tuple[str, ...] = ()) -> Schema:
    return {
        "$schema": _DRAFT,
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": [name for name in properties if name not in optional],
        "additionalProperties": False,
    }


_DESCRIBED: dict[BatchKind, Callable[[], Schema]] = {}


def _describes(kind: BatchKind) -> Callable[[Callable[..., Schema]], Callable[..., Schema]]:
    """Marks the function that writes out the schema of a kind of telemetry."""
    def mark(function: Callable[..., Schema]) -> Callable[..., Schema]:
        _DESCRIBED[kind] = function
        return function

    return mark


@_describes(BatchKind.TRUTH)
def _truth() -> Schema:
    return _object(BatchKind.TRUTH.schema, "Ground truth of one vehicle at one control tick (NED, SI units).",
                   {name: _float(name) for name in BatchKind.TRUTH.dtype.names or ()})


@_describes(BatchKind.CONTROLLER)
def _controller() -> Schema:
    props: dict[str, Schema] = {}
    for name in BatchKind.CONTROLLER.dtype.names or ():
        if name == "leader":
            props[name] = {"type": "integer", "description": "modem address of the leader (-1: none)"}
        elif name == "mode":
            props[name] = {"enum": list(ControllerMode.labels().values()),
                           "description": "what the controller could do at this tick"}
        else:
            props[name] = _float(name)
    return _object(BatchKind.CONTROLLER.schema, "A follower controller's own view at one control tick.",
                   props)


@_describes(BatchKind.MODEM)
def _modem(physical: bool = False) -> Schema:
    # A statistical channel's log lists only the reasons such a channel can give: its schema, and so
    # its bytes, do not depend on the reasons that only a physical channel has.
    labels = DropReason.labels()
    reasons = labels if physical else {r: labels[r] for r in DropReason.STATISTICAL}
    return _object(BatchKind.MODEM.schema, "One modem event: a transmission, a delivery or a drop.", {
        "t": {"type": "number", "description": "event time: start of transmission, delivery or drop (s)"},
        "kind": {"enum": list(ModemEventKind.labels().values())},
        "reason": {"enum": list(reasons.values()), "description": "why a frame was dropped"},
        "sender": {"type": "integer", "description": "modem address of the sender"},
        "receiver": {"type": "integer", "description": "modem address of the receiver (-1: broadcast)"},
        "seq": {"type": "integer", "minimum": 0, "description": "sender's frame counter"},
        "t_tx": {"type": "number", "description": "time of transmission (s)"},
        "latency": {"type": ["number", "null"],
                    "description": "delivery time - t_tx (s); null unless delivered"},
        "airtime": {"type": ["number", "null"], "description": "frame duration on the channel (s)"},
    })


@_describes(BatchKind.LINK)
def _link() -> Schema:
    return _object(BatchKind.LINK.schema, "Link quality of one reception on a physical channel.", {
        "t": {"type": "number", "description": "delivery or drop time (s)"},
        "sender": {"type": "integer", "description": "modem address of the sender"},
        "receiver": {"type": "integer", "description": "modem address of the receiver"},
        "seq": {"type": "integer", "minimum": 0, "description": "sender's frame counter"},
        "reason": {"enum": list(DropReason.labels().values()),
                   "description": "why it was dropped (none: delivered)"},
        "range_m": {"type": "number", "description": "sender-receiver distance (m)"},
        "snr_db": {"type": ["number", "null"], "description": "signal to ambient noise, with fading (dB)"},
        "sinr_db": {"type": ["number", "null"],
                    "description": "worst signal to noise-plus-interference over the frame (dB); "
                                   "null if not evaluated (out of range, half duplex)"},
    })


@_describes(BatchKind.NAVIGATION)
def _navigation() -> Schema:
    return _object(BatchKind.NAVIGATION.schema,
                   "What a vehicle believes at one control tick (NED, SI units).", {
        "t": _float("t"),
        "x": {"type": ["number", "null"], "description": "believed north (m)"},
        "y": {"type": ["number", "null"], "description": "believed east (m)"},
        "z": {"type": ["number", "null"], "description": "measured depth (m)"},
        "psi": {"type": ["number", "null"], "description": "measured yaw (rad)"},
        "sigma": {"type": ["number", "null"],
                  "description": "the navigation filter's 1-sigma position error per axis (m)"},
        "fix": {"enum": list(FixKind.labels().values()), "description": "position fix applied at this tick"},
    })


@_describes(BatchKind.RANGE)
def _range() -> Schema:
    return _object(BatchKind.RANGE.schema, "A one-way-travel-time range measured from a delivered frame.", {
        "t": {"type": "number", "description": "delivery time (s)"},
        "sender": {"type": "integer", "description": "modem address of the frame's sender"},
        "seq": {"type": "integer", "minimum": 0, "description": "sender's frame counter"},
        "t_tx": {"type": "number", "description": "time of transmission (s)"},
        "range": {"type": ["number", "null"], "description": "measured range: c * (arrival - stamp) (m)"},
        "true_range": {"type": ["number", "null"],
                       "description": "distance from the sender at t_tx to the receiver at arrival (m)"},
    })


@_describes(BatchKind.CURRENT)
def _current() -> Schema:
    return _object(BatchKind.CURRENT.schema, "The ocean current at a vehicle's true position and depth, "
                   "felt by its dynamics over the control step from t.", {
        "t": {"type": "number", "description": "simulation time (s)"},
        "x": {"type": ["number", "null"], "description": "the vehicle's true north position (m)"},
        "y": {"type": ["number", "null"], "description": "the vehicle's true east position (m)"},
        "z": {"type": ["number", "null"], "description": "the vehicle's true depth (m)"},
        "north": {"type": ["number", "null"], "description": "current towards north (m/s)"},
        "east": {"type": ["number", "null"], "description": "current towards east (m/s)"},
    })


def _formation() -> Schema:
    return _object(topics.FORMATION_SCHEMA, "A formation change for one follower, effective from t.", {
        "t": {"type": "number", "description": "effective simulation time (s)"},
        "follower": {"type": "string"},
        "l_d": {"type": "number", "description": "formation distance (m)"},
        "alpha_d": {"type": "number", "description": "formation angle from the leader's heading (rad)"},
        "depth_offset": {"type": "number", "description": "depth below the leader (m)"},
        "leader": {"type": ["string", "null"], "description": "vehicle to follow (null: unchanged)"},
        "label": {"type": "string"},
    })


def _mission_event() -> Schema:
    return _object(topics.MISSION_EVENT_SCHEMA, "Something the mission service observed or did.", {
        "t": {"type": "number", "description": "simulation time (s)"},
        "kind": {"type": "string", "enum": [k.value for k in EventKind]},
        "vehicle": {"type": "string"},
        "detail": {"type": "string"},
        "wall_time": {"type": "number", "description": "wall-clock time (s since the epoch)"},
        "interrupted": {"type": "boolean", "description": "mission_end: the run was interrupted "
                                                          "(absent: false)"},
        "stepping_s": {"type": ["number", "null"], "description": "mission_end: wall-clock time the "
                                                                  "stepping took (s; absent: not measured)"},
    }, optional=("interrupted", "stepping_s"))


def _summary() -> Schema:
    return {"$schema": _DRAFT, "title": topics.SUMMARY_SCHEMA, "description": "The run summary.",
            "type": "object"}


# --- Foxglove building blocks (names and fields as in Foxglove's published schemas) ---------------

def _time(description: str) -> Schema:
    return {"type": "object", "title": "time", "description": description, "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    }}


def _duration(description: str) -> Schema:
    return {"type": "object", "title": "duration", "description": description, "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    }}


def _numbers(title: str, description: str, names: str) -> Schema:
    return {"title": title, "description": description, "type": "object",
            "properties": {n: {"type": "number"} for n in names}, "required": list(names)}


def _vector3(description: str) -> Schema:
    return _numbers("foxglove.Vector3", description, "xyz")


def _quaternion(description: str) -> Schema:
    return _numbers("foxglove.Quaternion", description, "xyzw")


def _color(description: str) -> Schema:
    return _numbers("foxglove.Color", description, "rgba")


def _pose(description: str) -> Schema:
    return {"title": "foxglove.Pose", "description": description, "type": "object",
            "properties": {"position": _vector3("Point denoting position in 3D space"),
                           "orientation": _quaternion("Quaternion denoting orientation in 3D space")},
            "required": ["position", "orientation"]}


def _primitive(title: str, properties: dict[str, Schema]) -> Schema:
    item = {"title": title, "type": "object", "properties": properties, "required": list(properties)}
    return {"type": "array", "items": item}


def _point3_list() -> Schema:
    return {"type": "array", "items": _numbers("foxglove.Point3", "A point in 3D space", "xyz")}


def _index_list() -> Schema:
    return {"type": "array", "items": {"type": "integer", "minimum": 0}}


def _enum(title: str, values: dict[str, int]) -> Schema:
    return {"title": title, "oneOf": [{"title": k, "const": v} for k, v in values.items()]}


def _pose_in_frame() -> Schema:
    return {"title": topics.POSE_SCHEMA, "description": "A timestamped pose for an object or reference frame",
            "type": "object", "properties": {
                "timestamp": _time("Timestamp of pose"),
                "frame_id": {"type": "string", "description": "Frame of reference for pose"},
                "pose": _pose("Pose in 3D space"),
            }, "required": ["timestamp", "frame_id", "pose"]}


def _frame_transform() -> Schema:
    return {"title": topics.TRANSFORM_SCHEMA, "description": "A transform between two reference frames",
            "type": "object", "properties": {
                "timestamp": _time("Timestamp of transform"),
                "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"},
                "translation": _vector3("Position of the child frame's origin in the parent frame"),
                "rotation": _quaternion("Orientation of the child frame in the parent frame"),
            }, "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]}


def _scene_entity() -> Schema:
    pose = _pose("Pose of the primitive")
    color = _color("Color")
    props: dict[str, Schema] = {
        "timestamp": _time("Timestamp of the entity"),
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _duration("Zero: the entity stays until replaced or deleted"),
        "frame_locked": {"type": "boolean"},
        "metadata": {"type": "array", "items": {
            "title": "foxglove.KeyValuePair", "type": "object",
            "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
            "required": ["key", "value"]}},
        "arrows": _primitive("foxglove.ArrowPrimitive", {
            "pose": pose, "shaft_length": {"type": "number"}, "shaft_diameter": {"type": "number"},
            "head_length": {"type": "number"}, "head_diameter": {"type": "number"}, "color": color}),
        "cubes": _primitive("foxglove.CubePrimitive", {
            "pose": pose, "size": _vector3("Size along each axis"), "color": color}),
        "spheres": _primitive("foxglove.SpherePrimitive", {
            "pose": pose, "size": _vector3("Diameter along each axis"), "color": color}),
        "cylinders": _primitive("foxglove.CylinderPrimitive", {
            "pose": pose, "size": _vector3("Size of the bounding box"), "bottom_scale": {"type": "number"},
            "top_scale": {"type": "number"}, "color": color}),
        "lines": _primitive("foxglove.LinePrimitive", {
            "type": _enum("foxglove.LineType", {"LINE_STRIP": 0, "LINE_LOOP": 1, "LINE_LIST": 2}),
            "pose": pose, "thickness": {"type": "number"}, "scale_invariant": {"type": "boolean"},
            "points": _point3_list(), "color": color, "colors": {"type": "array", "items": color},
            "indices": _index_list()}),
        "triangles": _primitive("foxglove.TriangleListPrimitive", {
            "pose": pose, "points": _point3_list(), "color": color,
            "colors": {"type": "array", "items": color}, "indices": _index_list()}),
        "texts": _primitive("foxglove.TextPrimitive", {
            "pose": pose, "billboard": {"type": "boolean"}, "font_size": {"type": "number"},
            "scale_invariant": {"type": "boolean"}, "color": color, "text": {"type": "string"}}),
        "models": _primitive("foxglove.ModelPrimitive", {
            "pose": pose, "scale": _vector3("Scale factor"), "color": color,
            "override_color": {"type": "boolean"}, "url": {"type": "string"},
            "media_type": {"type": "string"}, "data": {"type": "string", "contentEncoding": "base64"}}),
    }
    return {"title": "foxglove.SceneEntity", "type": "object", "properties": props, "required": list(props)}


def _scene_update() -> Schema:
    deletion = {"title": "foxglove.SceneEntityDeletion", "type": "object", "properties": {
        "timestamp": _time("Only matching entities earlier than this are deleted"),
        "type": _enum("foxglove.SceneEntityDeletionType", {"MATCHING_ID": 0, "ALL": 1}),
        "id": {"type": "string"},
    }, "required": ["timestamp", "type", "id"]}
    return {"title": topics.SCENE_SCHEMA, "description": "An update to the entities displayed in a 3D scene",
            "type": "object", "properties": {
                "deletions": {"type": "array", "items": deletion},
                "entities": {"type": "array", "items": _scene_entity()},
            }, "required": ["deletions", "entities"]}


LOG_LEVELS = {"UNKNOWN": 0, "DEBUG": 1, "INFO": 2, "WARNING": 3, "ERROR": 4, "FATAL": 5}
"""foxglove.LogLevel values."""


def _log() -> Schema:
    return {"title": topics.LOG_SCHEMA, "description": "A log message", "type": "object", "properties": {
        "timestamp": _time("Timestamp of log message"),
        "level": _enum("foxglove.LogLevel", LOG_LEVELS),
        "message": {"type": "string"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    }, "required": ["timestamp", "level", "message", "name", "file", "line"]}


def _kinds(recorded: Recorded) -> dict[str, Schema]:
    """The schemas of the kinds of telemetry recorded so, by schema name."""
    out = {}
    for kind in BatchKind:
        if kind.recorded is recorded:
            if kind not in _DESCRIBED:
                raise TypeError(f"BatchKind.{kind.name} has no schema: write it out with @_describes")
            out[kind.schema] = _DESCRIBED[kind]()
    return out


SCHEMAS: dict[str, Schema] = {
    **_kinds(Recorded.ALWAYS),
    topics.FORMATION_SCHEMA: _formation(),
    topics.MISSION_EVENT_SCHEMA: _mission_event(),
    topics.SUMMARY_SCHEMA: _summary(),
    topics.POSE_SCHEMA: _pose_in_frame(),
    topics.TRANSFORM_SCHEMA: _frame_transform(),
    topics.SCENE_SCHEMA: _scene_update(),
    topics.LOG_SCHEMA: _log(),
}
"""The schemas registered when a run log opens, by schema name."""

PHYSICAL_SCHEMAS: dict[str, Schema] = {**SCHEMAS, BatchKind.MODEM.schema: _modem(physical=True),
                                       **_kinds(Recorded.PHYSICAL)}
"""The schemas registered when the log of a run on a physical channel opens: every drop reason, and
link quality."""
WHEN_WRITTEN_SCHEMAS: dict[str, Schema] = _kinds(Recorded.WHEN_WRITTEN)
"""Schemas registered only when first written (navigation, ranges, the ocean current), so that the
logs of runs without them stay as they were."""


def schema_bytes(name: str, physical: bool = False) -> bytes:
    """The schema as the bytes stored in the MCAP Schema record."""
    schema = (PHYSICAL_SCHEMAS if physical else SCHEMAS).get(name) or WHEN_WRITTEN_SCHEMAS[name]
    return json.dumps(schema, separators=(",", ":")).encode()
