"""Topic and schema names of a run log, defined once for the writer, the reader and the live view.

Our own topics carry NED data as JSON (schema encoding `jsonschema`, message encoding `json`); the
Foxglove display topics carry Foxglove's well-known types, converted to ENU.
"""

from __future__ import annotations

# Schema encoding and message encoding of every channel in the log.
SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

# Our schemas.
TRUTH_SCHEMA = "auvsim.Truth"
CONTROLLER_SCHEMA = "auvsim.Controller"
MODEM_SCHEMA = "auvsim.ModemEvent"
FORMATION_SCHEMA = "auvsim.FormationCommand"
MISSION_EVENT_SCHEMA = "auvsim.MissionEvent"
SUMMARY_SCHEMA = "auvsim.RunSummary"
LINK_SCHEMA = "auvsim.LinkQuality"  # physical channels only
# Only in logs of runs with modelled navigation (registered when first written).
NAVIGATION_SCHEMA = "auvsim.Navigation"
RANGE_SCHEMA = "auvsim.Range"
# Only in logs of runs with an ocean current (registered when first written).
CURRENT_SCHEMA = "auvsim.Current"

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


def truth_topic(vehicle_id: str) -> str:
    """NED ground truth of one vehicle, one message per control tick."""
    return f"/{vehicle_id}/truth"


def controller_topic(vehicle_id: str) -> str:
    """A follower controller's internals, one message per control tick."""
    return f"/{vehicle_id}/controller"


def modem_topic(vehicle_id: str) -> str:
    """Modem events (transmissions, deliveries, drops) recorded by one vehicle's modem."""
    return f"/{vehicle_id}/modem"


def link_topic(vehicle_id: str) -> str:
    """Link quality (range, SNR, SINR) of every reception at one vehicle's modem (physical channels)."""
    return f"/{vehicle_id}/link"


def pose_topic(vehicle_id: str) -> str:
    """Decimated ENU pose of one vehicle for Foxglove."""
    return f"/{vehicle_id}/pose"


def navigation_topic(vehicle_id: str) -> str:
    """What a vehicle with modelled navigation believes (NED pose and filter error), one message per
    control tick; absent for vehicles that know their pose."""
    return f"/{vehicle_id}/navigation"


def range_topic(vehicle_id: str) -> str:
    """One-way-travel-time ranges one vehicle measured, one message per delivered frame."""
    return f"/{vehicle_id}/ranges"


def current_topic(vehicle_id: str) -> str:
    """The ocean current at one vehicle (NED, m/s), one message per control tick; only in runs with an
    `environment.current`."""
    return f"/{vehicle_id}/current"


def believed_pose_topic(vehicle_id: str) -> str:
    """Decimated ENU pose a vehicle believes it has, for Foxglove beside its true `pose_topic`."""
    return f"/{vehicle_id}/believed_pose"
