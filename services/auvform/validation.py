"""Field checks for the frozen dataclasses of the mission schema (`auvform.config.schema`,
`auvform.vehicle.model_spec`, `auvform.navigation.params`): a failed check is a ConfigError naming
the field, which the loader prefixes with the field's path in the mission."""

from __future__ import annotations

import math

from auvform.errors import ConfigError


def require(ok: bool, name: str, message: str) -> None:
    """Raise ConfigError(name, message) unless `ok`."""
    if not ok:
        raise ConfigError(name, message)


def finite(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number."""
    require(math.isfinite(value), name, f"must be a finite number (got {value})")


def positive(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number > 0."""
    finite(name, value)
    require(value > 0.0, name, f"must be > 0 (got {value})")


def non_negative(name: str, value: float) -> None:
    """`value` of field `name` must be a finite number >= 0."""
    finite(name, value)
    require(value >= 0.0, name, f"must be >= 0 (got {value})")
