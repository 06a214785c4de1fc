"""The mission schema: typed, validated objects built from a mission YAML file.

This module is the one place where mission fields, their types and their defaults are defined; the
README's "Mission files" section describes them for users. `auvform.config.loader` turns YAML into
these objects (and applies `--set path=value` overrides first); nothing else reads raw mission dicts.

Angles: fields documented as angles accept radians as a number (at most a full turn, 2 pi: a larger
bare number is taken for degrees without their unit and refused), or strings such as "pi/2",
"-3*pi/4" or "90deg".
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from auvform.comms.params import ChannelParams
from auvform.comms.tdma import TdmaSchedule
from auvform.environment.spec import EnvironmentSpec
from auvform.errors import ConfigError
from auvform.messages import MAX_FRAME_TIME_S
from auvform.navigation.params import NavigationSpec
from auvform.ros.conventions import is_namespace
from auvform.validation import default_of, finite, non_negative, only_with, positive, require, shown
from auvform.vehicle.model_spec import ModelMapping, Ros2Model, VehicleModel

Role = Literal["leader", "follower"]

ROLE_FIELDS: dict[str, Role] = {
    "leader": "follower", "fallback_leader": "follower", "formation": "follower", "controller": "follower",
    "estimator": "follower", "guidance": "leader", "los_lookahead_m": "leader", "ilos_kappa": "leader",
}
"""The vehicle fields that only one role uses: a follower plans from its leader's pose (formation,
controller, estimator), the leader follows the trajectory (guidance). Given to the other role, they
would have no effect: an error."""


@dataclass(frozen=True)
class InitialState:
    """Initial pose (NED, m; `psi` an angle) and surge speed of a vehicle."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    psi: float = 0.0
    u: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "z", "psi", "u"):
            finite(name, getattr(self, name))
        require(self.z >= 0.0, "z", f"depth must be >= 0 (down positive), got {self.z}")
        require(self.u >= 0.0, "u", f"initial surge must be >= 0, got {self.u}")


@dataclass(frozen=True)
class FormationSpec:
    """Where a follower holds station: `l_d` metres from its leader at bearing `alpha_d` (an angle from
    the leader's bow, positive to starboard), `depth_offset` metres deeper than the leader."""

    l_d: float
    alpha_d: float
    depth_offset: float = 0.0

    def __post_init__(self) -> None:
        positive("l_d", self.l_d)
        finite("alpha_d", self.alpha_d)
        finite("depth_offset", self.depth_offset)


@dataclass(frozen=True)
class ControllerSpec:
    """The follower's trajectory planner: `lalpha` (the paper's improved l-alpha), `desai`, or `ros2`.

    `kv`, `kw` are the paper's gains (eqs. 9 and 12) and `horizon_s` its "time step between two
    states" (the look-ahead of eqs. 3-6; see auvform.control.lalpha for why it is not the control
    period). `desai_d`, `desai_k1`, `desai_k2` parametrise the Desai et al. (1998) baseline.
    `ros2`: a team's ROS 2 node under `namespace` is the controller (auvform.onboard.ros2_controller,
    docs/ros2.md); one that sends no references for `cmd_timeout_s` of wall time, once it has sent
    some, is treated like a vehicle whose process died.
    """

    kind: Literal["lalpha", "desai", "ros2"] = "lalpha"
    kv: float = 1.0
    kw: float = 10.0
    horizon_s: float = 1.0
    desai_d: float = 0.5
    desai_k1: float = 1.0
    desai_k2: float = 1.0
    namespace: str | None = None
    cmd_timeout_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("kv", "kw", "horizon_s", "desai_d", "desai_k1", "desai_k2"):
            non_negative(name, getattr(self, name))
        require(self.horizon_s > 0.0, "horizon_s", f"must be > 0 (got {self.horizon_s})")
        require(self.desai_d > 0.0, "desai_d", f"must be > 0 (got {self.desai_d})")  # the controller's d
        only_with(self, "kind", {"kv": ("lalpha",), "kw": ("lalpha",), "horizon_s": ("lalpha",),
                                 "desai_d": ("desai",), "desai_k1": ("desai",), "desai_k2": ("desai",),
                                 "namespace": ("ros2",), "cmd_timeout_s": ("ros2",)})
        positive("cmd_timeout_s", self.cmd_timeout_s)
        if self.kind == "ros2":
            require(self.namespace is not None and is_namespace(self.namespace), "namespace",
                    "a ros2 controller needs the namespace of its node: names of letters, digits and '_' "
                    f"joined by '/' (got {self.namespace!r})")


MAX_NOISE = 1.0e6
"""The largest standard deviation an estimator takes (m, m/s^2): far beyond any sensor, and small
enough that the Kalman filter's variances and their products stay finite."""


@dataclass(frozen=True)
class EstimatorSpec:
    """How a follower predicts its leader's pose from received samples: `paper` (eq. 5 over real
    timestamps), `hold` (last sample) or `kalman` (constant turn-rate Kalman filter). With `kalman`,
    `fuse_range` also fuses the one-way-travel-time range measured from each leader frame, assumed
    accurate to `range_noise` metres (1 sigma)."""

    kind: Literal["paper", "hold", "kalman"] = "paper"
    process_noise: float = 0.05
    measurement_noise: float = 0.1
    fuse_range: bool = False
    range_noise: float = 1.0

    def __post_init__(self) -> None:
        for name in ("process_noise", "measurement_noise", "range_noise"):
            positive(name, getattr(self, name))
            # The filter squares each into a variance, and products of variances must stay finite.
            require(getattr(self, name) <= MAX_NOISE, name, f"must be at most {MAX_NOISE:g} "
                    f"(got {getattr(self, name)})")
        require(not self.fuse_range or self.kind == "kalman", "fuse_range",
                f"needs kind: kalman (got {self.kind})")
        only_with(self, "kind", {"process_noise": ("kalman",), "measurement_noise": ("kalman",)})


@dataclass(frozen=True)
class ReplaySpec:
    """A vehicle flown from a log instead of simulated: `log` is one of our run logs (then `vehicle`
    names whose track) or a ROS 2 bag (then `track` names the topic of its pose). The path is
    relative to the mission file."""

    log: str
    vehicle: str | None = None
    track: str | None = None

    def __post_init__(self) -> None:
        require(bool(self.log), "log", "give the log to replay")
        require((self.vehicle is None) != (self.track is None), "vehicle",
                "give either vehicle (a vehicle of our own run log) or track (a topic of a ROS 2 bag)")
        require(self.track is None or self.track.startswith("/"), "track",
                f"must be a ROS 2 topic name such as /auv1/odom (got {self.track!r})")


@dataclass(frozen=True)
class VehicleSpec:
    """One AUV of the mission.

    `guidance` (leader only): `ideal` (the paper's), `los` (line of sight with lookahead
    `los_lookahead_m`) or `ilos` (integral line of sight, integral gain `ilos_kappa`; holds its path in a
    steady cross-current: auvform.control.guidance).

    `current_compensation` (in a mission with an `environment.current`): `none` (default: guidance and
    controller plan over ground as in still water), `known` (the mission's current, which must be
    uniform, is known exactly: the vehicle plans in the frame moving with the water, so a fleet that
    all know it flies its still-water formation carried by the current) or `estimated` (followers: the
    current measured by the vehicle's own DVL, low-pass filtered over `current_tau_s`; needs bottom
    track). See auvform.onboard.water_frame and docs/currents.md.
    """

    id: str
    role: Role
    model: VehicleModel | ModelMapping | Ros2Model = "Unicycle"
    initial: InitialState = field(default_factory=InitialState)
    parameters: dict[str, float] = field(default_factory=dict)
    guidance: Literal["ideal", "los", "ilos"] = "ideal"
    los_lookahead_m: float = 10.0
    ilos_kappa: float = 0.5
    leader: str | None = None
    fallback_leader: str | None = None
    formation: FormationSpec | None = None
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    estimator: EstimatorSpec = field(default_factory=EstimatorSpec)
    navigation: NavigationSpec = field(default_factory=NavigationSpec)
    track: str | None = None
    """The ROS 2 topic of this vehicle's pose in a field bag (`auvsim analyze BAG`); not used by runs."""
    replay: ReplaySpec | None = None
    """Fly this vehicle from a log instead of its model (`auvform.vehicle.replay`)."""
    current_compensation: Literal["none", "known", "estimated"] = "none"
    current_tau_s: float = 10.0

    def __post_init__(self) -> None:
        require(self.track is None or (self.track.startswith("/") and len(self.track) > 1
                                       and not any(c.isspace() for c in self.track)), "track",
                f"must be a ROS 2 topic name such as /auv1/odom (got {self.track!r})")
        # ASCII: the log's vehicle ids and the Zenoh keys are.
        require(bool(self.id) and self.id.isascii() and self.id.replace("_", "").replace("-", "").isalnum(),
                "id", f"must be a non-empty name of letters, digits, '-' or '_' (got {shown(self.id)})")
        for name, value in self.parameters.items():
            finite(f"parameters.{name}", value)
        positive("los_lookahead_m", self.los_lookahead_m)
        defaults = {f.name: f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
                    for f in dataclasses.fields(self) if f.name in ROLE_FIELDS}
        for name, role in ROLE_FIELDS.items():
            require(self.role == role or getattr(self, name) == defaults[name], name,
                    f"only a {role} uses it (this vehicle is the {self.role})"
                    if self.role == "leader" else f"only the {role} uses it (this vehicle is a {self.role})")
        require(self.guidance in ("los", "ilos") or self.los_lookahead_m == defaults["los_lookahead_m"],
                "los_lookahead_m", f"only used with guidance: los or ilos (guidance is {self.guidance})")
        require(self.guidance == "ilos" or self.ilos_kappa == defaults["ilos_kappa"],
                "ilos_kappa", f"only used with guidance: ilos (guidance is {self.guidance})")
        positive("ilos_kappa", self.ilos_kappa)
        positive("current_tau_s", self.current_tau_s)
        require(self.current_compensation != "estimated" or self.role == "follower", "current_compensation",
                "estimated is a follower controller's option (a leader flies its path: guidance ilos)")
        require(self.current_compensation != "estimated" or self.navigation.dvl == "bottom_track",
                "current_compensation", "estimated needs a DVL with bottom track (navigation.dvl)")
        if self.role == "follower":
            require(self.leader is not None, "leader", "a follower must name its leader")
            require(self.formation is not None, "formation", "a follower needs a formation (l_d, alpha_d)")

    @property
    def model_name(self) -> str:
        """The model's name for logs and tables: the built-in name, or the FMU file's stem."""
        if isinstance(self.model, str):
            return self.model
        if isinstance(self.model, Ros2Model):
            return f"ros2:{self.model.namespace}"
        if self.model.builtin is not None:
            return self.model.builtin if self.model.fmi == 2 else f"{self.model.builtin}-fmi3"
        return Path(self.model.fmu or "").stem


@dataclass(frozen=True)
class TrajectoryPoint:
    """A point of a quintic trajectory: time, position and velocity (NED)."""

    t: float
    x: float
    y: float
    vx: float
    vy: float


@dataclass(frozen=True)
class SegmentSpec:
    """A piece of a blended path: `line` (length), `curve` (radius, angle: signed, + to starboard) or
    `turn` (a 180 degree turn of the given radius towards `direction`)."""

    type: Literal["line", "curve", "turn"]
    length: float = 0.0
    radius: float = 0.0
    angle: float = 0.0
    direction: Literal["starboard", "port"] = "starboard"

    def __post_init__(self) -> None:
        only_with(self, "type", {"length": ("line",), "radius": ("curve", "turn"), "angle": ("curve",),
                                 "direction": ("turn",)})


@dataclass(frozen=True)
class TrajectorySpec:
    """The leader's trajectory (paper section 4.1).

    - `line`: from `start` at `heading` and `speed`, forever.
    - `quintic`: x(t), y(t) each a quintic through three `points` with positions and velocities.
    - `blended`: `segments` chained from `start`/`heading` at `speed`, continuous in position and velocity.
    - `waypoints`: a smooth path through `waypoints` at `speed`.
    """

    type: Literal["line", "quintic", "blended", "waypoints"]
    start: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    speed: float = 1.0
    depth: float = 0.0
    points: tuple[TrajectoryPoint, ...] = ()
    segments: tuple[SegmentSpec, ...] = ()
    waypoints: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        positive("speed", self.speed)
        require(self.depth >= 0.0, "depth", f"must be >= 0 (got {self.depth})")
        if self.type == "quintic":
            require(len(self.points) == 3, "points",
                    f"a quintic needs exactly 3 points (got {len(self.points)})")
        if self.type == "blended":
            require(len(self.segments) > 0, "segments", "a blended path needs at least one segment")
        if self.type == "waypoints":
            require(len(self.waypoints) >= 2, "waypoints", "needs at least two waypoints")
        only_with(self, "type", {"start": ("line", "blended"), "heading": ("line", "blended"),
                                 "speed": ("line", "blended", "waypoints"), "points": ("quintic",),
                                 "segments": ("blended",), "waypoints": ("waypoints",)})


@dataclass(frozen=True)
class Trigger:
    """When an inflection point fires: at simulation time `t`, or when the leader comes within
    `radius` metres of the point (`x`, `y`)."""

    t: float | None = None
    x: float | None = None
    y: float | None = None
    radius: float = 5.0

    def __post_init__(self) -> None:
        by_time = self.t is not None
        by_place = self.x is not None or self.y is not None
        require(by_time != by_place, "at", "give either t, or x and y (when the leader reaches a point)")
        if self.t is not None:
            require(self.t >= 0.0 and math.isfinite(self.t), "t", f"must be >= 0 (got {self.t})")
        else:
            require(self.x is not None and self.y is not None, "at", "a place trigger needs both x and y")
            require(self.radius > 0.0, "radius", f"must be > 0 (got {self.radius})")
        require(by_place or self.radius == default_of(self, "radius"), "radius",
                "only used with a place trigger (x, y), not with t")


@dataclass(frozen=True)
class InflectionPoint:
    """A predefined formation change (paper section 3): a named `shape` for every follower with the
    given `spacing`, and/or explicit `formations` per follower, and/or new `leaders` per follower."""

    at: Trigger
    label: str = ""
    shape: Literal["line_abreast", "column", "wedge"] | None = None
    spacing: float = 2.0
    formations: dict[str, FormationSpec] = field(default_factory=dict)
    leaders: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        positive("spacing", self.spacing)
        require(self.shape is not None or self.spacing == default_of(self, "spacing"), "spacing",
                "only used with shape (no shape is given)")
        require(self.shape is not None or bool(self.formations) or bool(self.leaders), "shape",
                "an inflection point must change something: give shape, formations or leaders")


@dataclass(frozen=True)
class TimingSpec:
    """Simulation time: `duration_s` of mission, control every `control_dt_s` (10 Hz by default).

    `mode` lockstep (deterministic) or realtime (paced to the wall clock times `rtf`).
    `max_window_s` caps a lockstep window: agents report to the mission service at least that often
    in simulation time (each window costs a round trip). While an inflection point waits for the
    leader to reach a place, windows are at most `place_check_s`: the leader's position is checked at
    the end of each.

    Losses (wall-clock seconds): a vehicle whose process is known to have exited is lost at once. In
    lockstep a vehicle whose Zenoh session is lost with no exit known (a stopped or starved process,
    a network cut) is unreachable: the run waits `rejoin_grace_s` for it to come back and go on
    where it was, and only then drops it; a slow vehicle is never dropped. In realtime, where the
    others fly on meanwhile, a vehicle whose liveliness token stays away `liveliness_timeout_s` is lost.
    """

    duration_s: float = 120.0
    control_dt_s: float = 0.1
    mode: Literal["lockstep", "realtime"] = "lockstep"
    rtf: float = 1.0
    max_window_s: float = 20.0
    place_check_s: float = 5.0
    liveliness_timeout_s: float = 10.0
    rejoin_grace_s: float = 120.0
    telemetry_batch_ticks: int = 100

    def __post_init__(self) -> None:
        for name in ("duration_s", "control_dt_s", "rtf", "max_window_s", "place_check_s",
                     "liveliness_timeout_s", "rejoin_grace_s"):
            positive(name, getattr(self, name))
        require(self.control_dt_s <= 1.0, "control_dt_s", f"must be <= 1 s (got {self.control_dt_s})")
        # Acoustic frames carry time in milliseconds: ticks must fall on whole milliseconds.
        ms = self.control_dt_s * 1000.0
        require(ms >= 1.0 and abs(ms - round(ms)) < 1e-9, "control_dt_s",
                f"must be a whole number of milliseconds (got {self.control_dt_s})")
        require(self.telemetry_batch_ticks >= 1, "telemetry_batch_ticks", "must be >= 1")
        # A run of no control step would record nothing and still end "completed".
        require(self.duration_s >= self.control_dt_s, "duration_s",
                f"must be at least one control step of {self.control_dt_s} s (got {self.duration_s})")
        require(self.duration_s <= MAX_FRAME_TIME_S, "duration_s",
                f"must be at most {MAX_FRAME_TIME_S} s: acoustic frames carry their time in 32 bits of "
                f"milliseconds (got {self.duration_s})")

    @property
    def n_ticks(self) -> int:
        """Number of control ticks in the mission."""
        return round(self.duration_s / self.control_dt_s)


@dataclass(frozen=True)
class RecordingSpec:
    """What the recorder writes and when.

    Foxglove display topics are decimated to `display_rate_hz` of sim time. In lockstep the recorder
    holds telemetry for up to `flush_s` seconds of wall time before writing it, so that writing does
    not take the CPU from the stepping (a short run is written after it); a recorder killed with
    `kill -9` loses about that much. 0 writes telemetry as it arrives, as realtime runs and `--live`
    always do.
    """

    display_rate_hz: float = 2.0
    flush_s: float = 2.0

    def __post_init__(self) -> None:
        require(self.display_rate_hz > 0.0, "display_rate_hz", f"must be > 0 (got {self.display_rate_hz})")
        non_negative("flush_s", self.flush_s)


@dataclass(frozen=True)
class Mission:
    """A whole mission plan: vehicles, the leader's trajectory, inflection points, channel, timing."""

    name: str
    vehicles: tuple[VehicleSpec, ...]
    leader_trajectory: TrajectorySpec
    description: str = ""
    seed: int = 0
    timing: TimingSpec = field(default_factory=TimingSpec)
    channel: ChannelParams = field(default_factory=ChannelParams.perfect)
    inflection_points: tuple[InflectionPoint, ...] = ()
    recording: RecordingSpec = field(default_factory=RecordingSpec)
    environment: EnvironmentSpec = field(default_factory=EnvironmentSpec)

    def __post_init__(self) -> None:
        # Every random stream derives from it, and numpy's seeding refuses a negative one.
        require(self.seed >= 0, "seed", f"must be an integer >= 0 (got {self.seed})")

    def vehicle(self, vehicle_id: str) -> VehicleSpec:
        """The vehicle with this id (ConfigError if there is none)."""
        for v in self.vehicles:
            if v.id == vehicle_id:
                return v
        raise ConfigError("vehicles", f"no vehicle with id {shown(vehicle_id)} (have {', '.join(self.ids)})")

    @property
    def ids(self) -> tuple[str, ...]:
        """The vehicle ids in list order (a vehicle's index is its modem address)."""
        return tuple(v.id for v in self.vehicles)

    def address(self, vehicle_id: str) -> int:
        """The modem address of a vehicle: its index in the vehicle list."""
        return self.ids.index(vehicle_id)

    @property
    def leader(self) -> VehicleSpec:
        """The one vehicle with role leader (the loader checks there is exactly one)."""
        return next(v for v in self.vehicles if v.role == "leader")

    def tdma_schedule(self) -> TdmaSchedule | None:
        """The channel's TDMA schedule over modem addresses (None: every vehicle sends every tick)."""
        tdma = self.channel.tdma
        if tdma is None:
            return None
        return TdmaSchedule([self.address(v) for v in tdma.order or self.ids], tdma.slot_s, tdma.guard_s)

    @property
    def followers(self) -> tuple[VehicleSpec, ...]:
        """The vehicles with role follower, in list order."""
        return tuple(v for v in self.vehicles if v.role == "follower")
