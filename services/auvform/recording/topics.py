"""Topic and schema names of a run log, defined once for the writer, the reader and the live view.

The topics and schemas of the telemetry rows are their kinds' (`auvform.messages.BatchKind`); these
are the others.

Our own topics carry NED data as JSON (schema encoding `jsonschema`, message encoding `json`); the
Foxglove display topics carry Foxglove's well-known types, converted to ENU.
"""

from __future__ import annotations

# Schema encoding and message encoding of every channel in the log.
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

# Our schemas besides the telemetry kinds'.
FORMATION_SCHEMA = "auvsim.FormationCommand"
MISSION_EVENT_SCHEMA = "auvsim.MissionEvent"
SUMMARY_SCHEMA = "auvsim.RunSummary"
# The summary's key for telemetry that did not arrive: per vehicle, how many of the batches it said
# it published (present only where some are missing).
SUMMARY_MISSING_BATCHES = "missing_telemetry_batches"

# Foxglove's well-known schemas (Foxglove recognises them by name).
POSE_SCHEMA = "foxglove.PoseInFrame"
TRANSFORM_SCHEMA = "foxglove.FrameTransform"
SCENE_SCHEMA = "foxglove.SceneUpdate"
LOG_SCHEMA = "foxglove.Log"

# Shared topics.
MISSION_EVENTS_TOPIC = "/mission/events"
FORMATION_TOPIC = "/mission/formation"
SUMMARY_TOPIC = "/run/summary"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
# The current at each vehicle as arrows (runs with an ocean current only; registered when first written).
CURRENT_SCENE_TOPIC = "/scene/current"
LOG_TOPIC = "/log"

# The fixed frame of the display (ENU) and the channel metadata key naming a per-vehicle channel's vehicle.
WORLD_FRAME = "world"
VEHICLE_KEY = "vehicle"

# MCAP metadata record names and the attachment holding the mission file.
RUN_METADATA_NAME = "auvsim"
VEHICLES_METADATA_NAME = "auvsim.vehicles"
MISSION_ATTACHMENT = "mission.yaml"


def pose_topic(vehicle_id: str) -> str:
    """Decimated ENU pose of one vehicle for Foxglove."""
    return f"/{vehicle_id}/pose"


def believed_pose_topic(vehicle_id: str) -> str:
    """Decimated ENU pose a vehicle believes it has, for Foxglove beside its true `pose_topic`."""
    return f"/{vehicle_id}/believed_pose"
