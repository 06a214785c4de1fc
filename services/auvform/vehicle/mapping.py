"""Which FMU variables play the autopilot's roles, in which units and frame: resolved and checked.

A mission's `model:` mapping (`auvform.vehicle.model_spec.ModelMapping`) is checked here against the FMU's
modelDescription.xml: every mapped variable must exist, be a real and have the causality of its role,
and its unit must suit the role. `resolve_model` turns a mapping into a `ResolvedModel`, the plain
description `auvform.vehicle.mapped.MappedVehicle` steps, and `frame_*` functions convert between the
FMU's frame and units and the NED, SI quantities of the rest of the simulator.

ENU follows ROS REP 103: x east, y north, z up, yaw counter-clockwise from east, body axes
forward-left-up. NED follows Fossen: x north, y east, z down, yaw clockwise from north, body axes
forward-right-down.
"""

from __future__ import annotations

import functools
import math
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from auvform.errors import ConfigError
from auvform.geometry import wrap_angle
from auvform.vehicle.description import read_builtin_description
from auvform.vehicle.model_spec import (
    CURRENT_COMPONENT_ROLES,
    CURRENT_POLAR_ROLES,
    CURRENT_ROLES,
    INITIAL_ROLES,
    INPUT_ROLES,
    OUTPUT_ROLES,
    REQUIRED_OUTPUT_ROLES,
    ModelMapping,
)

# Inputs the vehicle needs to be steered at all; a missing z_ref means a vehicle without depth control.
REQUIRED_INPUT_ROLES: tuple[str, ...] = ("u_ref", "r_ref")

# The physical kind of each role, and the units of each kind with their factor to SI.
_KIND_OF_ROLE: dict[str, str] = {
    "x": "length", "y": "length", "z": "length",
    "phi": "angle", "theta": "angle", "psi": "angle",
    "u": "speed", "v": "speed", "w": "speed",
    "p": "rate", "q": "rate", "r": "rate",
    "u_ref": "speed", "r_ref": "rate", "z_ref": "length",
    "current_north": "speed", "current_east": "speed", "current_speed": "speed", "current_direction": "angle",
}
_UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0},
    "speed": {"m/s": 1.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "rate": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
}
_SI_UNIT = {"length": "m", "speed": "m/s", "angle": "rad", "rate": "rad/s"}
_REAL_TYPES = ("Real", "Float64", "Float32")


@dataclass(frozen=True)
class ResolvedModel:
    """A vehicle FMU with its roles resolved: what `MappedVehicle` needs, and no mission types.

    `inputs`, `outputs` and `initial` map roles to variable names (roles the FMU does not have are
    absent); `scale` maps each of those variables to the factor that turns its value into SI units.
    """

    path: Path
    fmi_version: str
    interface: str  # "CoSimulation" or "ModelExchange"
    model_identifier: str
    inputs: Mapping[str, str]
    outputs: Mapping[str, str]
    initial: Mapping[str, str]
    scale: Mapping[str, float]
    frame: str
    builtin: str | None = None
    current: Mapping[str, str] = field(default_factory=dict)


@functools.lru_cache(maxsize=32)
def _read_description(path: str, mtime_ns: int, validate: bool, builtin: bool) -> Any:
    if builtin:
        return read_builtin_description(Path(path))
    from fmpy import read_model_description

    return read_model_description(path, validate=validate)


def read_description(path: Path, field: str = "model.fmu", validate: bool = True,
                     builtin: bool = False) -> Any:
    """The FMU's model description, or ConfigError naming `field` when it is not an FMU.

    `validate` checks the XML against the FMI schema (some 50 ms for Remus100): worth it for an FMU
    from elsewhere, not for one this project built and validated. `builtin`: an FMU this project
    built, read with the standard library (`auvform.vehicle.description`); otherwise fmpy's
    description, which fmpy's own loading needs.
    """
    if not path.is_file():
        raise ConfigError(field, f"no FMU at {path}")
    if not zipfile.is_zipfile(path):
        raise ConfigError(field, f"{path} is not an FMU (not a zip archive)")
    with zipfile.ZipFile(path) as archive:
        if "modelDescription.xml" not in archive.namelist():
            raise ConfigError(field, f"{path} is not an FMU (no modelDescription.xml in the archive)")
    try:
        return _read_description(str(path), path.stat().st_mtime_ns, validate, builtin)
    except Exception as exc:  # fmpy raises plain exceptions for every kind of bad XML
        raise ConfigError(field, f"{path}: cannot read modelDescription.xml: {exc}") from None


def declared_unit(variable: Any) -> str | None:
    """The unit a variable declares, directly or through its declared type."""
    if variable.unit:
        return str(variable.unit)
    declared = getattr(variable, "declaredType", None)
    return str(declared.unit) if declared is not None and getattr(declared, "unit", None) else None


def declared_range(variable: Any) -> tuple[float, float]:
    """The [min, max] a variable declares, directly or through its declared type (unbounded where it
    declares none)."""
    declared = getattr(variable, "declaredType", None)
    bounds = []
    for attribute, default in (("min", -math.inf), ("max", math.inf)):
        value = getattr(variable, attribute, None)
        if value is None and declared is not None:
            value = getattr(declared, attribute, None)
        bounds.append(default if value is None else float(value))
    return bounds[0], bounds[1]


def start_values(model: ResolvedModel, initial: Mapping[str, float],
                 parameters: Mapping[str, float]) -> dict[str, float]:
    """The start values a vehicle's FMU gets: its initial NED state (x y z psi u, SI) in the FMU's
    frame and units, by the initial roles, then `parameters:`."""
    in_frame = initial_from_ned(model.frame, **initial)
    values = {name: in_frame[role] / model.scale[name] for role, name in model.initial.items()}
    values.update(parameters)
    return values


def check_start_values(model: ResolvedModel, initial: Mapping[str, float], parameters: Mapping[str, float],
                       where: str) -> None:
    """ConfigError naming `where.initial.<role>` or `where.parameters.<name>` (`where`: the vehicle)
    if a start value is outside the range its FMU declares, which the FMU would refuse as it starts."""
    md = read_description(model.path, validate=model.builtin is None, builtin=model.builtin is not None)
    variables = {v.name: v for v in md.modelVariables}
    # The initial roles are the FMU's frame's: in ENU its x is the mission's y (east), and its y the x.
    swapped = {"x": "y", "y": "x"} if model.frame == "ENU" else {}
    field_of = {name: f"initial.{swapped.get(role, role)}" for role, name in model.initial.items()}
    for name, value in start_values(model, initial, parameters).items():
        lo, hi = declared_range(variables[name])
        if not lo <= value <= hi:
            field = field_of.get(name, f"parameters.{name}")
            fmu = f"the {model.builtin} FMU" if model.builtin else model.path.name
            raise ConfigError(f"{where}.{field}", f"{name} = {value:g} is outside the range {fmu} "
                              f"declares for it, [{lo:g}, {hi:g}]")


def builtin_fmu(name: str, fmi: int) -> Path:
    """The cached built-in FMU (built on first use)."""
    from auvform.vehicle.fmu_build import fmu_path

    return fmu_path(name, fmi=fmi)


def fmu_file(model: ModelMapping, base_dir: Path | None = None) -> Path:
    """The FMU a mapping names: a built-in one, or its `fmu` path (relative to `base_dir`)."""
    if model.builtin is not None:
        return builtin_fmu(model.builtin, model.fmi)
    path = Path(model.fmu or "").expanduser()
    return path if path.is_absolute() or base_dir is None else base_dir / path


def resolve_model(model: ModelMapping, base_dir: Path | None = None, parameters: Mapping[str, float] = {},
                  where: str = "model") -> ResolvedModel:
    """Check a mapping against its FMU and resolve it; ConfigError names `where.<field>` (an unknown
    `parameters:` name: the vehicle's `parameters.<name>` beside `where`) and the variable."""
    path = fmu_file(model, base_dir)
    md = read_description(path, f"{where}.fmu", validate=model.builtin is None,
                          builtin=model.builtin is not None)
    variables = {v.name: v for v in md.modelVariables}
    if md.coSimulation is not None:
        interface, identifier = "CoSimulation", md.coSimulation.modelIdentifier
    elif md.modelExchange is not None:
        interface, identifier = "ModelExchange", md.modelExchange.modelIdentifier
    else:
        raise ConfigError(f"{where}.fmu", f"{path.name} supports neither co-simulation nor model exchange")
    if md.fmiVersion not in ("2.0",) and not str(md.fmiVersion).startswith("3."):
        raise ConfigError(f"{where}.fmu",
                          f"{path.name} is FMI {md.fmiVersion}; FMI 2.0 and 3.0 are supported")

    def pick(part: str, roles: tuple[str, ...], given: Mapping[str, str], causalities: tuple[str, ...],
             required: tuple[str, ...], suffix: str = "") -> dict[str, str]:
        chosen: dict[str, str] = {}
        for role in roles:
            name = given.get(role, role + suffix)
            variable = variables.get(name)
            if variable is None:
                if role in given:
                    raise ConfigError(f"{where}.{part}.{role}", f"{path.name} has no variable {name!r}")
                if role in required:
                    raise ConfigError(f"{where}.{part}.{role}",
                                      f"is required: {path.name} has no variable {role!r}; map one")
                continue
            if variable.type not in _REAL_TYPES:
                raise ConfigError(f"{where}.{part}.{role}", f"{name!r} is a {variable.type}, not a real")
            if variable.causality not in causalities:
                if role not in given and role not in required:
                    continue  # a same-named variable of another causality does not play an optional role
                raise ConfigError(f"{where}.{part}.{role}",
                                  f"{name!r} has causality {variable.causality}; the role needs "
                                  f"{' or '.join(causalities)}")
            chosen[role] = name
        return chosen

    inputs = pick("inputs", INPUT_ROLES, model.inputs, ("input",), REQUIRED_INPUT_ROLES)
    outputs = pick("outputs", OUTPUT_ROLES, model.outputs, ("output",), REQUIRED_OUTPUT_ROLES)
    initial = pick("initial", INITIAL_ROLES, model.initial, ("parameter",), (), suffix="0")
    for role, name in initial.items():
        if variables[name].variability not in ("fixed", "tunable"):
            raise ConfigError(f"{where}.initial.{role}", f"{name!r} is not a fixed or tunable parameter")

    current = _current_roles(model, variables, path.name, where)
    role_of = {name: role for part in (inputs, outputs, initial, current) for role, name in part.items()}
    for name in model.units:
        if name not in role_of:
            raise ConfigError(f"{where}.units.{name}",
                              "is not a variable of the mapping's inputs, outputs, initial or current")
    scale: dict[str, float] = {}
    for name, role in role_of.items():
        kind = _KIND_OF_ROLE[role]
        fmu_unit = declared_unit(variables[name])
        unit: str | None = model.units.get(name)
        if unit is None:
            unit = fmu_unit if fmu_unit in _UNITS[kind] else _SI_UNIT[kind]
        elif fmu_unit in {u for units in _UNITS.values() for u in units} and fmu_unit != unit:
            raise ConfigError(f"{where}.units.{name}",
                              f"is {unit} but the FMU declares {name!r} in {fmu_unit}")
        if unit not in _UNITS[kind]:
            raise ConfigError(f"{where}.units.{name}",
                              f"{unit} does not suit role {role} (a {kind}: {' or '.join(_UNITS[kind])})")
        scale[name] = _UNITS[kind][unit]

    # `parameters:` sits beside `model:` on the vehicle, so its field is the model's sibling.
    parameters_where = where.removesuffix("model") + "parameters"
    for name in parameters:
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter":
            valid = sorted(n for n, v in variables.items() if v.causality == "parameter")
            raise ConfigError(f"{parameters_where}.{name}", f"{path.name} has no parameter {name!r} "
                              f"(parameters: {', '.join(valid) or 'none'})")
    return ResolvedModel(path=path, fmi_version=str(md.fmiVersion), interface=interface,
                         model_identifier=identifier, inputs=inputs, outputs=outputs, initial=initial,
                         scale=scale, frame=model.frame, builtin=model.builtin, current=current)


def _current_roles(model: ModelMapping, variables: Mapping[str, Any], fmu_name: str,
                   where: str) -> dict[str, str]:
    """The variables that take the current, by role: north/east components, or speed/direction.

    Each must be a real input or tunable parameter; roles left out are variables of the role's name
    where the FMU has them (the built-in Remus100 has the tunable current_speed and current_direction,
    the Unicycle the inputs current_north and current_east).
    """
    chosen: dict[str, str] = {}
    for role in CURRENT_ROLES:
        name = model.current.get(role, role)
        variable = variables.get(name)
        if variable is None:
            if role in model.current:
                raise ConfigError(f"{where}.current.{role}", f"{fmu_name} has no variable {name!r}")
            continue
        settable = variable.causality == "input" or (variable.causality == "parameter"
                                                       and variable.variability == "tunable")
        if variable.type not in _REAL_TYPES or not settable:
            if role in model.current:
                raise ConfigError(f"{where}.current.{role}", f"{name!r} must be a real input or tunable "
                                  f"parameter (it is a {variable.variability} {variable.causality} "
                                  f"{variable.type})")
            continue
        chosen[role] = name
    for pair in (CURRENT_COMPONENT_ROLES, CURRENT_POLAR_ROLES):
        given = [r for r in pair if r in chosen]
        if len(given) == 1:
            missing = next(r for r in pair if r not in chosen)
            if given[0] in model.current:
                raise ConfigError(f"{where}.current.{missing}", f"is required with {given[0]}: map it too")
            del chosen[given[0]]
    if "current_north" in chosen:  # components first: no angle to wrap
        chosen.pop("current_speed", None)
        chosen.pop("current_direction", None)
    return chosen


def current_in_frame(frame: str, roles: Mapping[str, str], north: float, east: float) -> dict[str, float]:
    """The current (north, east; m/s) as the values of the current roles a mapping has (SI, in `frame`):
    components, or speed and the direction it flows towards (NED: clockwise from north; ENU:
    counter-clockwise from east)."""
    if "current_north" in roles:
        return {"current_north": north, "current_east": east}
    speed = math.hypot(north, east)
    direction = math.atan2(east, north)
    if frame != "NED":
        direction = wrap_angle(math.pi / 2.0 - direction)
    return {"current_speed": speed, "current_direction": direction}


# ----------------------------------------------------------------------------------------------
# Frames: pure conversions between the FMU's frame and NED


def state_to_ned(frame: str, s: Mapping[str, float]) -> tuple[float, ...]:
    """x y z phi theta psi u v w p q r (NED, SI) from the FMU's role values (SI, in `frame`)."""
    g = s.get
    if frame == "NED":
        return tuple(g(role, 0.0) for role in OUTPUT_ROLES)
    # ENU world and forward-left-up body: north = y, east = x, down = -z; yaw from north clockwise is
    # pi/2 - yaw; roll keeps its sign, pitch, and the left, up and yaw components change theirs.
    return (g("y", 0.0), g("x", 0.0), -g("z", 0.0), g("phi", 0.0), -g("theta", 0.0),
            wrap_angle(math.pi / 2.0 - g("psi", 0.0)), g("u", 0.0), -g("v", 0.0), -g("w", 0.0),
            g("p", 0.0), -g("q", 0.0), -g("r", 0.0))


def commands_from_ned(frame: str, u_ref: float, r_ref: float, z_ref: float) -> tuple[float, float, float]:
    """The autopilot commands (NED, SI) in the FMU's frame (SI)."""
    if frame == "NED":
        return u_ref, r_ref, z_ref
    return u_ref, -r_ref, -z_ref


def initial_from_ned(frame: str, x: float, y: float, z: float, psi: float, u: float) -> dict[str, float]:
    """The initial state (NED, SI) in the FMU's frame (SI), by role."""
    if frame == "NED":
        return {"x": x, "y": y, "z": z, "psi": psi, "u": u}
    return {"x": y, "y": x, "z": -z, "psi": wrap_angle(math.pi / 2.0 - psi), "u": u}
