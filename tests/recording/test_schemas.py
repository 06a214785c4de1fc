"""Every schema is valid JSON Schema; Foxglove messages match Foxglove's published schemas field for field;
every message in a log validates against its channel's schema."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from auvform.messages import (
    CONTROLLER_DTYPE,
    MODEM_EVENT_DTYPE,
    TRUTH_DTYPE,
    BatchKind,
    FormationCommand,
    MissionEvent,
    ModemEventKind,
)
from auvform.recording import topics
from auvform.recording.run_log import RunLogWriter, VehicleInfo
from auvform.recording.schemas import SCHEMAS

# --- the subset of the JSON Schema 2020-12 meta-schema that our schemas use ---------------------

_TYPES = {"null", "boolean", "object", "array", "number", "string", "integer"}
_STRING_KEYWORDS = {"$schema", "$id", "$comment", "title", "description", "contentEncoding"}
_KNOWN = _STRING_KEYWORDS | {"type", "properties", "required", "additionalProperties", "items", "enum",
                             "const", "oneOf", "minimum", "maximum"}


def schema_problems(schema: Any, where: str = "#") -> list[str]:
    """What makes `schema` invalid under the meta-schema rules of the keywords it uses."""
    if isinstance(schema, bool):
        return []
    if not isinstance(schema, dict):
        return [f"{where}: a schema is an object or a boolean"]
    problems = [f"{where}: unknown keyword {k!r}" for k in schema if k not in _KNOWN]
    for k in _STRING_KEYWORDS & schema.keys():
        if not isinstance(schema[k], str):
            problems.append(f"{where}/{k}: must be a string")
    if "type" in schema:
        t = schema["type"]
        types = [t] if isinstance(t, str) else t
        if not (isinstance(types, list) and types and all(x in _TYPES for x in types)
                and len(set(types)) == len(types)):
            problems.append(f"{where}/type: {t!r} is not a type or a list of distinct types")
    if "properties" in schema:
        if not isinstance(schema["properties"], dict):
            problems.append(f"{where}/properties: must be an object")
        else:
            for name, sub in schema["properties"].items():
                problems += schema_problems(sub, f"{where}/properties/{name}")
    if "required" in schema:
        req = schema["required"]
        if not (isinstance(req, list) and all(isinstance(r, str) for r in req) and len(set(req)) == len(req)):
            problems.append(f"{where}/required: must be a list of distinct strings")
        elif not set(req) <= set(schema.get("properties", {})):
            problems.append(f"{where}/required: names a property that is not defined")
    for k in ("additionalProperties", "items"):
        if k in schema:
            problems += schema_problems(schema[k], f"{where}/{k}")
    if "enum" in schema and not (isinstance(schema["enum"], list) and schema["enum"]):
        problems.append(f"{where}/enum: must be a non-empty list")
    if "oneOf" in schema:
        if not (isinstance(schema["oneOf"], list) and schema["oneOf"]):
            problems.append(f"{where}/oneOf: must be a non-empty list")
        else:
            for i, sub in enumerate(schema["oneOf"]):
                problems += schema_problems(sub, f"{where}/oneOf/{i}")
    for k in ("minimum", "maximum"):
        if k in schema and (isinstance(schema[k], bool) or not isinstance(schema[k], int | float)):
            problems.append(f"{where}/{k}: must be a number")
    return problems


def instance_problems(value: Any, schema: dict[str, Any], where: str = "$") -> list[str]:
    """Where `value` does not validate against `schema` (for the keywords above)."""
    problems: list[str] = []
    if "type" in schema:
        types = [schema["type"]] if isinstance(schema["type"], str) else schema["type"]
        checks = {"null": value is None, "boolean": isinstance(value, bool),
                  "object": isinstance(value, dict), "array": isinstance(value, list),
                  "string": isinstance(value, str),
                  "number": isinstance(value, int | float) and not isinstance(value, bool),
                  "integer": isinstance(value, int) and not isinstance(value, bool)}
        if not any(checks[t] for t in types):
            return [f"{where}: {value!r} is not of type {types}"]
    if "enum" in schema and value not in schema["enum"]:
        problems.append(f"{where}: {value!r} not in {schema['enum']}")
    if "const" in schema and value != schema["const"]:
        problems.append(f"{where}: {value!r} != {schema['const']!r}")
    if "oneOf" in schema and sum(not instance_problems(value, s) for s in schema["oneOf"]) != 1:
        problems.append(f"{where}: {value!r} matches not exactly one of oneOf")
    if isinstance(value, int | float) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            problems.append(f"{where}: {value} < {schema['minimum']}")
        if "maximum" in schema and value > schema["maximum"]:
            problems.append(f"{where}: {value} > {schema['maximum']}")
    if isinstance(value, dict):
        props = schema.get("properties", {})
        problems += [f"{where}: missing {r!r}" for r in schema.get("required", []) if r not in value]
        for k, v in value.items():
            if k in props:
                problems += instance_problems(v, props[k], f"{where}.{k}")
            elif schema.get("additionalProperties") is False:
                problems.append(f"{where}: unexpected property {k!r}")
    if isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            problems += instance_problems(v, schema["items"], f"{where}[{i}]")
    return problems


# --- Foxglove's published schemas (foxglove-sdk schemas/jsonschema/*.json), field lists -----------

TIME = {"sec", "nsec"}
VECTOR3, QUATERNION, COLOR = {"x", "y", "z"}, {"x", "y", "z", "w"}, {"r", "g", "b", "a"}
POSE = {"position", "orientation"}
POSE_IN_FRAME = {"timestamp", "frame_id", "pose"}
FRAME_TRANSFORM = {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
LOG = {"timestamp", "level", "message", "name", "file", "line"}
SCENE_UPDATE = {"deletions", "entities"}
SCENE_ENTITY = {"timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                "spheres", "cylinders", "lines", "triangles", "texts", "models"}
PRIMITIVES = {
    "arrows": {"pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter", "color"},
    "cubes": {"pose", "size", "color"},
    "spheres": {"pose", "size", "color"},
    "cylinders": {"pose", "size", "bottom_scale", "top_scale", "color"},
    "lines": {"type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"},
    "triangles": {"pose", "points", "color", "colors", "indices"},
    "texts": {"pose", "billboard", "font_size", "scale_invariant", "color", "text"},
    "models": {"pose", "scale", "color", "override_color", "url", "media_type", "data"},
}


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_every_schema_is_valid_json_schema(name: str) -> None:
    schema = SCHEMAS[name]
    assert schema_problems(schema) == []
    assert schema["title"] == name and schema["type"] == "object"
    json.dumps(schema)  # serialisable as stored in the MCAP Schema record


def test_the_checker_catches_invalid_schemas() -> None:
    assert schema_problems({"type": "float"})
    assert schema_problems({"properties": {"a": {"type": ["number", "number"]}}})
    assert schema_problems({"required": ["a"], "properties": {}})
    assert schema_problems({"typo": 1})
    assert instance_problems({"a": 1.5}, {"type": "object", "properties": {"a": {"type": "integer"}}})


def test_foxglove_schemas_have_foxglove_field_lists() -> None:
    def props(schema: dict[str, Any]) -> set[str]:
        return set(schema["properties"])

    pose_in_frame = SCHEMAS[topics.POSE_SCHEMA]
    assert props(pose_in_frame) == POSE_IN_FRAME and set(pose_in_frame["required"]) == POSE_IN_FRAME
    assert props(pose_in_frame["properties"]["timestamp"]) == TIME
    assert props(pose_in_frame["properties"]["pose"]) == POSE
    assert props(pose_in_frame["properties"]["pose"]["properties"]["orientation"]) == QUATERNION
    assert props(SCHEMAS[topics.TRANSFORM_SCHEMA]) == FRAME_TRANSFORM
    assert props(SCHEMAS[topics.LOG_SCHEMA]) == LOG
    scene = SCHEMAS[topics.SCENE_SCHEMA]
    assert props(scene) == SCENE_UPDATE
    entity = scene["properties"]["entities"]["items"]
    assert props(entity) == SCENE_ENTITY
    for kind, fields in PRIMITIVES.items():
        assert props(entity["properties"][kind]["items"]) == fields, kind


def _write_sample_log(path: Path) -> None:
    vehicles = [VehicleInfo("L", 0, "leader", "Remus100"), VehicleInfo("f1", 1, "follower", "Remus100")]
    t = np.arange(50) * 0.1
    with RunLogWriter(path, vehicles, metadata={"seed": "1"}, display_rate_hz=5.0) as w:
        w.write_formation_command(FormationCommand(0.0, "f1", 4.0, math.pi / 2))
        for vid, dy in (("L", 0.0), ("f1", 4.0)):
            rows = np.zeros(len(t), dtype=TRUTH_DTYPE)
            rows["t"], rows["x"], rows["y"], rows["z"], rows["psi"], rows["theta"] = t, t, dy, 3.0, 0.1, 0.05
            w.write_rows(BatchKind.TRUTH, vid, rows)
        ctrl = np.zeros(len(t), dtype=CONTROLLER_DTYPE)
        ctrl["t"], ctrl["mode"], ctrl["est_x"] = t, 2, np.nan
        w.write_rows(BatchKind.CONTROLLER, "f1", ctrl)
        modem = np.zeros(2, dtype=MODEM_EVENT_DTYPE)
        modem[0] = (0.0, ModemEventKind.TX, 0, 0, -1, 0, 0.0, np.nan, 0.37)
        modem[1] = (0.4, ModemEventKind.DELIVERY, 0, 0, 1, 0, 0.0, 0.4, 0.37)
        w.write_rows(BatchKind.MODEM, "f1", modem)
        w.write_mission_event(MissionEvent(2.0, "vehicle_lost", "f1", "silent"))
        w.write_summary({"ok": True})


def test_every_message_in_a_log_validates_against_its_channel_schema(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write_sample_log(path)
    seen: set[str] = set()
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema is not None and schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            doc = json.loads(message.data)
            assert instance_problems(doc, json.loads(schema.data)) == [], channel.topic
            seen.add(schema.name)
    assert seen == set(SCHEMAS)


def test_foxglove_messages_have_exactly_foxglove_fields(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    _write_sample_log(path)
    with open(path, "rb") as f:
        messages = [(c.topic, json.loads(m.data)) for _, c, m in make_reader(f).iter_messages()]
    pose = next(doc for topic, doc in messages if topic == "/L/pose")
    assert set(pose) == POSE_IN_FRAME and set(pose["pose"]) == POSE and set(pose["timestamp"]) == TIME
    assert set(pose["pose"]["position"]) == VECTOR3 and set(pose["pose"]["orientation"]) == QUATERNION
    tf = next(doc for topic, doc in messages if topic == "/tf")
    assert set(tf) == FRAME_TRANSFORM and tf["parent_frame_id"] == "world"
    log = next(doc for topic, doc in messages if topic == "/log")
    assert set(log) == LOG
    scene = next(doc for topic, doc in messages if topic == "/scene")
    assert set(scene) == SCENE_UPDATE
    for entity in scene["entities"]:
        assert set(entity) == SCENE_ENTITY
        for kind, fields in PRIMITIVES.items():
            for primitive in entity[kind]:
                assert set(primitive) == fields, kind
                if "color" in primitive:
                    assert set(primitive["color"]) == COLOR
