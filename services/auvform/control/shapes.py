"""Formation shapes: the slot of every follower relative to the formation's leader.

Followers are numbered 0, 1, 2, ... and all follow the formation leader directly. With rank
k = index // 2 + 1 and side = +1 (starboard) for even and -1 (port) for odd indices:

* "line_abreast": alpha = side * pi/2, l = spacing * k (pairs abeam, one step farther every pair).
* "column":       alpha = pi, l = spacing * (index + 1) (one behind the other).
* "wedge":        alpha = side * 3pi/4, l = spacing * k * sqrt(2), i.e. rank k sits k spacings astern
                  and k spacings abeam of the leader (a V opening astern at 90 degrees).
"""

from __future__ import annotations

import math

from auvform.control.base import FormationParams
from auvform.errors import ConfigError


def _line_abreast(index: int, spacing: float) -> FormationParams:
    side = 1.0 if index % 2 == 0 else -1.0
    return FormationParams(spacing * (index // 2 + 1), side * math.pi / 2)


def _column(index: int, spacing: float) -> FormationParams:
    return FormationParams(spacing * (index + 1), math.pi)


def _wedge(index: int, spacing: float) -> FormationParams:
    side = 1.0 if index % 2 == 0 else -1.0
    return FormationParams(spacing * (index // 2 + 1) * math.sqrt(2.0), side * 3.0 * math.pi / 4)


_SHAPES = {"column": _column, "line_abreast": _line_abreast, "wedge": _wedge}


def shape_slots(shape: str, n_followers: int, spacing: float) -> list[FormationParams]:
    """The slots of `n_followers` followers in `shape`, `spacing` metres apart."""
    make = _SHAPES.get(shape)
    if make is None:
        raise ConfigError("shape", f"unknown shape {shape!r} (valid: {', '.join(sorted(_SHAPES))})")
    if isinstance(n_followers, bool) or not isinstance(n_followers, int) or n_followers < 0:
        raise ConfigError("n_followers", f"must be an integer >= 0 (got {n_followers!r})")
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ConfigError("spacing", f"must be a positive distance in metres (got {spacing})")
    return [make(i, spacing) for i in range(n_followers)]
