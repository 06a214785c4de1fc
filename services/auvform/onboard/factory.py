"""Build the onboard pieces (trajectory, guidance, follower controller, FMU parameters) from the
typed mission: the single place where mission specs meet the control library.

`vehicle_start` builds everything a vehicle needs to start except the FMU instance itself (its FMU
description and role mapping, planner limits, parameters, navigation, guidance or controller); the
agent builds its vehicle from it, and `auvsim validate` and `auvsim run` (before it starts any
process) call it for every vehicle through `check_vehicles`, so the three cannot disagree about
whether a vehicle can start.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auvform.config.schema import Mission, TrajectorySpec, VehicleSpec
from auvform.control import FormationParams, Gains, VehicleLimits, make_follower_controller
from auvform.control.base import FollowerController
from auvform.control.estimators import make_estimator
from auvform.control.guidance import (
    IdealTrajectoryFollower,
    IntegralLineOfSightGuidance,
    LineOfSightGuidance,
)
from auvform.control.trajectory import (
    BlendedPath,
    QuinticTrajectory,
    Segment,
    Trajectory,
    WaypointPath,
    curve,
    line,
    turn,
)
from auvform.errors import ConfigError
from auvform.onboard.navigation import OnboardNavigation, make_onboard_navigation
from auvform.vehicle.mapping import ResolvedModel, check_start_values, read_description, resolve_model
from auvform.vehicle.model_spec import ModelMapping, Ros2Model

# The planner's limits, each read from the mission (model.limits), else from the FMU's parameter
# plan_<name>, else <name>: a value the mission sets in `parameters:` before the FMU's start value.
LIMIT_NAMES: tuple[str, ...] = ("u_min", "u_max", "r_max", "u_cruise")
# The speed a planner asks for with nothing better to go by, when neither mission nor FMU gives one.
DEFAULT_U_CRUISE = 1.0


def make_trajectory(spec: TrajectorySpec) -> Trajectory:
    """The leader's trajectory object for a trajectory spec (ConfigError naming the mission's field)."""
    try:
        return _make_trajectory(spec)
    except ConfigError as exc:
        if exc.field.startswith("leader_trajectory"):
            raise
        raise ConfigError(f"leader_trajectory.{_trajectory_field(spec, exc.field)}", exc.detail) from None


# The spec field behind a field the path classes name: their start point is (x, y), and the quintic
# pieces they are made of know only their own times, positions and velocities (which the spec's speed
# and lengths, points or waypoints make).
_PATH_FIELDS = {"x": "start[0]", "y": "start[1]"}
_PIECE_FIELDS = {"line": "speed", "blended": "segments", "quintic": "points", "waypoints": "waypoints"}


def _trajectory_field(spec: TrajectorySpec, field: str) -> str:
    if field in _PATH_FIELDS and spec.type in ("line", "blended"):
        return _PATH_FIELDS[field]
    if field.startswith("positions") and spec.type in ("line", "blended"):
        return "start"
    if field.startswith(("times", "positions", "velocities")):
        return _PIECE_FIELDS[spec.type]
    return field


def _make_trajectory(spec: TrajectorySpec) -> Trajectory:
    x0, y0 = spec.start
    if spec.type == "line":
        return BlendedPath(x0, y0, spec.heading, spec.speed, [line(1.0e6)], depth=spec.depth)
    if spec.type == "quintic":
        return QuinticTrajectory([(p.t, p.x, p.y, p.vx, p.vy) for p in spec.points], depth=spec.depth)
    if spec.type == "blended":
        segments: list[Segment] = []
        for i, s in enumerate(spec.segments):
            try:
                if s.type == "line":
                    segments.append(line(s.length))
                elif s.type == "curve":
                    segments.append(curve(s.radius, s.angle))
                else:
                    segments.append(turn(s.radius, s.direction))
            except ConfigError as exc:
                raise ConfigError(f"segments[{i}].{exc.field}", exc.detail) from None
        return BlendedPath(x0, y0, spec.heading, spec.speed, segments, depth=spec.depth)
    if spec.type == "waypoints":
        return WaypointPath(list(spec.waypoints), spec.speed, depth=spec.depth)
    raise ConfigError("leader_trajectory.type", f"unknown trajectory type {spec.type!r}")


# Resolutions made in this process, by model and parameters: a fleet of one model reads its FMU's
# description and hashes the built-in sources once, not once per vehicle and per use.
_RESOLVED: dict[tuple[Any, ...], ResolvedModel] = {}
_STARTS: dict[tuple[str, int, int], dict[str, float]] = {}


def _fmu_stamp(path: Path) -> tuple[int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def resolved_model(spec: VehicleSpec) -> ResolvedModel:
    """The vehicle's FMU with its roles resolved (a built-in name: the FMI 2 build, roles by name).
    Resolved once per distinct model and parameters in a process (again if its FMU file changed)."""
    model = spec_model(spec)
    if isinstance(model, Ros2Model):
        raise ConfigError(f"vehicles[{spec.id}].model", "a ROS 2 vehicle has no FMU")
    # A mapping's own FMU file may change between calls (its stamp is in the key); a built-in one is
    # named by the hash of its sources, so it is checked to be still there.
    own = None
    if model.builtin is None:
        path = Path(model.fmu or "").expanduser().absolute()
        own = (str(path), _fmu_stamp(path))
    key = (repr(model), tuple(sorted(spec.parameters.items())), own)  # a mapping holds dicts
    hit = _RESOLVED.get(key)
    if hit is not None and (own is not None or hit.path.is_file()):
        return hit
    resolved = resolve_model(model, parameters=spec.parameters, where=f"vehicles[{spec.id}].model")
    _RESOLVED[key] = resolved
    return resolved


def fmu_parameters(spec: VehicleSpec) -> dict[str, float]:
    """FMU start values of a built-in model named by its name: initial state, then `parameters:`."""
    params = {
        "x0": spec.initial.x,
        "y0": spec.initial.y,
        "z0": spec.initial.z,
        "psi0": spec.initial.psi,
        "u0": spec.initial.u,
    }
    params.update(spec.parameters)
    return params


def make_vehicle(spec: VehicleSpec, *, clock: bool = True):
    """The vehicle FMU instance of a vehicle, with its initial state and parameters applied.

    A built-in FMI 2 model with its own roles takes the per-tick fast path (`FmuVehicle`); any other
    mapping goes through `MappedVehicle`, which converts roles, units and frames. A ROS 2 vehicle is
    a `Ros2Vehicle` (publishing `/clock` if `clock`: see `keeps_ros2_clock`).
    """
    from auvform.vehicle import FmuVehicle, fmu_path

    model = spec.model
    if isinstance(model, Ros2Model):
        from auvform.vehicle.ros2_vehicle import Ros2Vehicle

        i = spec.initial
        return Ros2Vehicle(model, instance_name=spec.id, clock=clock, initial=(i.x, i.y, i.z))
    if isinstance(model, str):
        return FmuVehicle(fmu_path(model), fmu_parameters(spec), instance_name=spec.id)
    if model.builtin is not None and model.fmi == 2 and model == ModelMapping(builtin=model.builtin,
                                                                               limits=model.limits):
        return FmuVehicle(fmu_path(model.builtin), fmu_parameters(spec), instance_name=spec.id)
    from auvform.vehicle.mapped import MappedVehicle

    return MappedVehicle(resolved_model(spec), spec.parameters, instance_name=spec.id,
                         initial=dataclasses.asdict(spec.initial))


def ros2_namespace(spec: VehicleSpec) -> str | None:
    """The namespace of the vehicle's ROS 2 side (a ROS 2 vehicle, or a ROS 2 formation controller)."""
    if isinstance(spec.model, Ros2Model):
        return spec.model.namespace
    if spec.role == "follower" and spec.controller.kind == "ros2":
        return spec.controller.namespace
    return None


def keeps_ros2_clock(mission: Mission, vehicle_id: str) -> bool:
    """Whether this vehicle publishes the run's `/clock`: the first vehicle of the mission with a ROS 2
    side does (one clock, so that nodes following it never see time go back)."""
    first = next((v.id for v in mission.vehicles if ros2_namespace(v) is not None), None)
    return first == vehicle_id


def prepare_fmus(mission: Mission) -> None:
    """Build every built-in FMU the mission uses, once, before processes that need them start."""
    for spec in mission.vehicles:
        if not isinstance(spec.model, Ros2Model):
            resolved_model(spec)


def vehicle_limits(spec: VehicleSpec) -> VehicleLimits:
    """What the vehicle's planner must respect, from the mission or the FMU's parameters (see LIMIT_NAMES).

    A turn-radius limit (the mission's, or the FMU's plan_turn_radius_min) caps the yaw rate at the cruise
    speed: r_max = min(r_max, u_cruise / radius).
    """
    model = spec_model(spec)
    where = f"vehicles[{spec.id}].model.limits"
    # A ROS 2 vehicle has no FMU parameters: its limits are the mission's (u_max, r_max required).
    starts = {} if isinstance(model, Ros2Model) else _parameter_starts(resolved_model(spec))
    values: dict[str, float | None] = {}
    for name in LIMIT_NAMES:
        given = getattr(model.limits, name)
        if given is None:
            candidates = (f"plan_{name}", name)
            given = next((spec.parameters[c] for c in candidates if c in spec.parameters), None)
            if given is None:
                given = next((starts[c] for c in candidates if c in starts), None)
        values[name] = given
    for name in ("u_max", "r_max"):
        if values[name] is None:
            raise ConfigError(f"{where}.{name}", f"the FMU has no parameter plan_{name} or {name}: "
                              "give the limit in the mission")
    u_min = values["u_min"] if values["u_min"] is not None else 0.0
    u_max, r_max = values["u_max"], values["r_max"]
    assert u_max is not None and r_max is not None  # checked above
    u_cruise = values["u_cruise"]
    if u_cruise is None:
        u_cruise = min(max(DEFAULT_U_CRUISE, u_min), u_max)
    # The bare turn_radius_min of an FMU is its autopilot's own cap at the actual speed: not the planner's.
    radius = model.limits.turn_radius_min
    if radius is None:
        radius = spec.parameters.get("plan_turn_radius_min", starts.get("plan_turn_radius_min"))
    if radius is not None:
        r_max = min(r_max, u_cruise / radius)
    try:
        return VehicleLimits(u_min=u_min, u_max=u_max, r_max=r_max, u_cruise=u_cruise)
    except ConfigError as exc:
        raise ConfigError(f"{where}.{exc.field}", exc.detail) from None


def _parameter_starts(model: ResolvedModel) -> dict[str, float]:
    """The FMU's real parameters with their start values (read once per FMU file in a process)."""
    stamp = _fmu_stamp(model.path)
    key = (str(model.path), *stamp) if stamp is not None else None
    if key is not None and key in _STARTS:
        return _STARTS[key]
    md = read_description(model.path, validate=model.builtin is None, builtin=model.builtin is not None)
    starts = {}
    for v in md.modelVariables:
        if v.causality == "parameter" and v.start is not None and v.type in ("Real", "Float64"):
            starts[v.name] = float(v.start)
    if key is not None:
        _STARTS[key] = starts
    return starts


def make_guidance(mission: Mission, spec: VehicleSpec, trajectory: Trajectory):
    """The leader's guidance: the ideal vehicle of the paper, or line-of-sight path following."""
    if spec.guidance == "ideal":
        return IdealTrajectoryFollower(trajectory)
    if spec.guidance == "ilos":
        return IntegralLineOfSightGuidance(trajectory, lookahead=spec.los_lookahead_m, k_psi=0.5,
                                           limits=vehicle_limits(spec), kappa=spec.ilos_kappa)
    return LineOfSightGuidance(trajectory, lookahead=spec.los_lookahead_m, k_psi=0.5,
                               limits=vehicle_limits(spec))


def formation_params(l_d: float, alpha_d: float, depth_offset: float) -> FormationParams:
    """A control-library formation from mission values."""
    return FormationParams(l_d=l_d, alpha_d=alpha_d, depth_offset=depth_offset)


def make_follower(mission: Mission, spec: VehicleSpec, *, connect: bool = True):
    """The follower's trajectory planner with its estimator, from the vehicle's spec. A ROS 2
    controller is checked but, unless `connect`, not started (None): starting it opens a ROS 2 node
    and waits for the team's controller to subscribe, which only the vehicle's own agent may do."""
    assert spec.formation is not None
    c = spec.controller
    formation = formation_params(spec.formation.l_d, spec.formation.alpha_d, spec.formation.depth_offset)
    if c.kind == "ros2":
        from auvform.onboard.ros2_controller import Ros2Controller

        assert c.namespace is not None and spec.leader is not None
        hold_speed = vehicle_limits(spec).u_cruise
        if not connect:
            return None
        return Ros2Controller(c.namespace, vehicle_id=spec.id, leader_id=spec.leader, formation=formation,
                              hold_speed=hold_speed, cmd_timeout_s=c.cmd_timeout_s,
                              clock=keeps_ros2_clock(mission, spec.id))
    est = spec.estimator
    estimator = make_estimator(est.kind, **({"process_noise": est.process_noise,
                                             "measurement_noise": est.measurement_noise}
                                            if est.kind == "kalman" else {}))
    extra = {"d": c.desai_d, "k1": c.desai_k1, "k2": c.desai_k2} if c.kind == "desai" else {}
    return make_follower_controller(
        c.kind,
        formation,
        Gains(kv=c.kv, kw=c.kw, horizon=c.horizon_s),
        vehicle_limits(spec),
        mission.timing.control_dt_s,
        estimator,
        **extra,
    )


def spec_model(spec: VehicleSpec) -> ModelMapping | Ros2Model:
    """The vehicle's model as a mapping (a built-in name is the built-in FMI 2 FMU, roles by name), or
    its ROS 2 model."""
    model = spec.model
    return ModelMapping(builtin=model) if isinstance(model, str) else model


@dataclass
class VehicleStart:
    """What one vehicle starts with (`vehicle_start`): each piece checked against the mission and its FMU.

    `limits` is None for a leader on ideal guidance (it follows its trajectory exactly and plans
    nothing); `guidance` is the leader's, `controller` a follower's; `navigation` None when the
    vehicle knows its pose exactly and measures no ranges.
    """

    spec: VehicleSpec
    model: ResolvedModel | None  # None for a ROS 2 vehicle: its body is outside the simulator
    parameters: dict[str, float]
    limits: VehicleLimits | None
    guidance: IdealTrajectoryFollower | LineOfSightGuidance | None
    controller: FollowerController | None
    navigation: OnboardNavigation | None


def vehicle_start(mission: Mission, vehicle_id: str, *, connect: bool = True) -> VehicleStart:
    """Everything vehicle `vehicle_id` needs to start but its FMU instance; a ConfigError naming the
    vehicle's field if it cannot start (the one check `validate`, `run` and the agent share). Only
    the agent `connect`s: elsewhere a ROS 2 controller is checked, not started (see make_follower)."""
    spec = mission.vehicle(vehicle_id)
    model = None if isinstance(spec.model, Ros2Model) else resolved_model(spec)
    if model is not None:
        check_start_values(model, dataclasses.asdict(spec.initial), spec.parameters, f"vehicles[{spec.id}]")
    guidance = controller = None
    if spec.role == "leader":
        guidance = make_guidance(mission, spec, make_trajectory(mission.leader_trajectory))
        limits = guidance.limits if isinstance(guidance, LineOfSightGuidance) else None
    else:
        controller = make_follower(mission, spec, connect=connect)
        limits = vehicle_limits(spec)
    return VehicleStart(spec=spec, model=model, parameters=fmu_parameters(spec), limits=limits,
                        guidance=guidance, controller=controller,
                        navigation=make_onboard_navigation(mission, vehicle_id))


def vehicle_problems(mission: Mission) -> list[ConfigError]:
    """Why each vehicle of the mission cannot start (`vehicle_start`; the first problem of each, a
    ConfigError naming the vehicle's field), building every built-in FMU it uses once; [] when all can."""
    problems = []
    for spec in mission.vehicles:
        try:
            vehicle_start(mission, spec.id, connect=False)
        except ConfigError as exc:
            problems.append(exc)
    return problems


def check_vehicles(mission: Mission) -> None:
    """Check that every vehicle of the mission can start: the first problem of `vehicle_problems` is
    raised."""
    problems = vehicle_problems(mission)
    if problems:
        raise problems[0]
