"""Checks of a mission's environment that need more than its own fields: the vehicles' parameters and
the gridded file (read here, so that its problems are found at load, before anything starts)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from auvform.config.schema import Mission
from auvform.errors import ConfigError

# The built-in FMU's parameters of a constant current, which a mission without environment.current may
# set per vehicle in `parameters:` and a mission with one must leave to it.
CURRENT_PARAMETERS: tuple[str, ...] = ("current_speed", "current_direction")


def resolve_environment(mission: Mission, base_dir: Path | None) -> Mission:
    """The mission with its gridded current's file made absolute (relative to `base_dir`, the mission
    file's folder) and checked by reading it; ConfigError naming the field otherwise.

    A vehicle may not also set its FMU's own current parameters: the field is the one current of the
    run, which the agent sets on the FMU at every tick.
    """
    current = mission.environment.current
    for v in mission.vehicles:
        if v.current_compensation != "none" and current is None:
            raise ConfigError(f"vehicles[{v.id}].current_compensation",
                              "the mission has no environment.current to compensate")
        if v.current_compensation == "known" and current is not None and current.kind != "uniform":
            raise ConfigError(f"vehicles[{v.id}].current_compensation",
                              f"known needs an environment.current of kind uniform (got {current.kind}): "
                              "use estimated")
    if current is None:
        return mission
    for v in mission.vehicles:
        for name in CURRENT_PARAMETERS:
            if name in v.parameters:
                raise ConfigError(f"vehicles[{v.id}].parameters.{name}",
                                  "the mission has an environment.current, which sets the current of "
                                  "every vehicle: leave the FMU's current parameters out")
    if current.kind != "gridded" or current.file is None:
        return mission
    from auvform.environment.current import current_from_spec

    path = Path(current.file).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    current = dataclasses.replace(current, file=str(path.resolve()))
    current_from_spec(current)  # reads and checks the file
    environment = dataclasses.replace(mission.environment, current=current)
    return dataclasses.replace(mission, environment=environment)
