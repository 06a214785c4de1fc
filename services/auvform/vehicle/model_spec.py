"""How a mission describes a vehicle FMU: its file (or a built-in model), which of its variables play
the autopilot's roles, in which units and frame, and the planner's limits (the mission's `model:`).

Frozen dataclasses validated on construction, as the rest of the mission schema (`auvform.config`),
which embeds them; kept beside the FMU code that checks them against an FMU (`vehicle.mapping`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from auvform.validation import finite, require

VehicleModel = Literal["Remus100", "Unicycle"]
VariableUnit = Literal["rad", "deg", "rad/s", "deg/s", "m", "m/s"]

# The roles of a vehicle FMU's variables (see ModelMapping).
INPUT_ROLES: tuple[str, ...] = ("u_ref", "r_ref", "z_ref")
OUTPUT_ROLES: tuple[str, ...] = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
REQUIRED_OUTPUT_ROLES: tuple[str, ...] = ("x", "y", "z", "psi", "u")
INITIAL_ROLES: tuple[str, ...] = ("x", "y", "z", "psi", "u")
# The water's velocity over ground (environment.current), set before every step: components north and
# east, or speed and the direction it flows towards (in the mapping's frame, like psi).
CURRENT_ROLES: tuple[str, ...] = ("current_north", "current_east", "current_speed", "current_direction")


@dataclass(frozen=True)
class LimitsSpec:
    """What the trajectory planner may ask of a vehicle: surge speed range and cruise speed (m/s),
    yaw-rate cap (rad/s) and tightest turn radius (m). A limit left out is read from the FMU's parameter
    `plan_<name>`, else `<name>` (the mission's `parameters:` first, then the FMU's start value)."""

    u_min: float | None = None
    u_max: float | None = None
    r_max: float | None = None
    u_cruise: float | None = None
    turn_radius_min: float | None = None

    def __post_init__(self) -> None:
        for name in ("u_min", "u_max", "r_max", "u_cruise", "turn_radius_min"):
            value = getattr(self, name)
            if value is not None:
                finite(name, value)
        require(self.turn_radius_min is None or self.turn_radius_min > 0.0, "turn_radius_min",
                f"must be > 0 (got {self.turn_radius_min})")



@dataclass(frozen=True)
class ModelMapping:
    """A vehicle FMU and how its variables play the autopilot's roles.

    `fmu` is a path relative to the mission file (or `builtin` names one of the project's FMUs, built
    as FMI `fmi` 2 or 3). `inputs` maps the roles u_ref, r_ref, z_ref to the FMU's input variables,
    `outputs` the roles x y z phi theta psi u v w p q r to its outputs (x y z psi u required, the others
    read as 0 when absent), `initial` the roles x y z psi u to the parameters that receive the vehicle's
    `initial:` state. `current` maps the roles current_north and current_east (m/s), or current_speed
    (m/s) and current_direction (where the water flows towards, an angle like psi in the frame), to
    inputs or tunable parameters that receive the mission's current before every step (needed only
    when the mission has an `environment.current`). An input or output role left out is the FMU's
    variable of the role's name, an
    initial role the parameter of that name with a 0 (x0 y0 z0 psi0 u0), where the FMU has one. `units`
    gives the unit of any of those variables (rad deg rad/s deg/s m m/s; SI by default) and `frame` the
    frame they are all in: NED (x north, y east, z down, yaw clockwise from north) or ENU (x east,
    y north, z up, yaw counter-clockwise from east; body axes forward-left-up).
    """

    fmu: str | None = None
    builtin: VehicleModel | None = None
    fmi: Literal[2, 3] = 2
    inputs: dict[str, str] = field(default_factory=dict)
    outputs: dict[str, str] = field(default_factory=dict)
    initial: dict[str, str] = field(default_factory=dict)
    current: dict[str, str] = field(default_factory=dict)
    units: dict[str, VariableUnit] = field(default_factory=dict)
    frame: Literal["NED", "ENU"] = "NED"
    limits: LimitsSpec = field(default_factory=LimitsSpec)

    def __post_init__(self) -> None:
        require((self.fmu is None) != (self.builtin is None), "fmu",
                "give either fmu (a path) or builtin (Remus100 or Unicycle)")
        require(self.fmu is None or bool(self.fmu.strip()), "fmu", "must be a path to an .fmu file")
        for name, roles in (("inputs", INPUT_ROLES), ("outputs", OUTPUT_ROLES), ("initial", INITIAL_ROLES),
                            ("current", CURRENT_ROLES)):
            for role, variable in getattr(self, name).items():
                require(role in roles, f"{name}.{role}", f"unknown role (roles: {' '.join(roles)})")
                require(bool(variable), f"{name}.{role}", "must name a variable of the FMU")
