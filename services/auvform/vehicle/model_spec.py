"""How a mission describes a vehicle FMU: its file (or a built-in model), which of its variables play
the autopilot's roles, in which units and frame, and the planner's limits (the mission's `model:`);
or a vehicle outside the simulator driven over ROS 2 (`Ros2Model`).

Frozen dataclasses validated on construction, as the rest of the mission schema (`auvform.config`),
which embeds them; kept beside the FMU code that checks them against an FMU (`vehicle.mapping`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from auvform.ros.conventions import absolute_namespace, is_namespace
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
CURRENT_COMPONENT_ROLES: tuple[str, str] = ("current_north", "current_east")
CURRENT_POLAR_ROLES: tuple[str, str] = ("current_speed", "current_direction")
CURRENT_ROLES: tuple[str, ...] = (*CURRENT_COMPONENT_ROLES, *CURRENT_POLAR_ROLES)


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


@dataclass(frozen=True)
class Ros2Model:
    """A vehicle whose body is outside the simulator, driven over ROS 2 (docs/ros2.md).

    Every control tick the agent publishes the autopilot's references on `<ros2>/cmd`
    (geometry_msgs/TwistStamped: surge speed in twist.linear.x, yaw rate in twist.angular.z, REP 103:
    positive turns left) and `<ros2>/cmd_depth` (std_msgs/Float64, m, positive down), stamped in
    simulation time, and takes the vehicle's state from the newest `<ros2>/odom` (nav_msgs/Odometry,
    frame `map` ENU, child FLU). `limits` are what the planner may ask of it: u_max and r_max are
    required (there is no FMU to read them from). A vehicle that publishes no odometry for
    `odom_timeout_s` of wall time is treated like a vehicle whose process died; before the run it has
    `start_timeout_s` to publish its first.
    """

    ros2: str
    limits: LimitsSpec = field(default_factory=LimitsSpec)
    odom_timeout_s: float = 2.0
    start_timeout_s: float = 30.0

    def __post_init__(self) -> None:
        require(is_namespace(self.ros2), "ros2",
                "must be a ROS 2 namespace: names of letters, digits and '_' joined by '/' "
                f"(got {self.ros2!r})")
        for name in ("u_max", "r_max"):
            require(getattr(self.limits, name) is not None, f"limits.{name}",
                    "a ROS 2 vehicle needs it in the mission (no FMU to read it from)")
        for name in ("odom_timeout_s", "start_timeout_s"):
            value = getattr(self, name)
            finite(name, value)
            require(value > 0.0, name, f"must be > 0 (got {value})")

    @property
    def namespace(self) -> str:
        """The namespace as an absolute ROS 2 name ('/auv1')."""
        return absolute_namespace(self.ros2)
