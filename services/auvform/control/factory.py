"""Choosing a follower controller by name (what a mission file's `controller:` selects)."""

from __future__ import annotations

from typing import Any

from auvform.control.base import FollowerController, FormationParams, Gains, VehicleLimits
from auvform.control.desai import DesaiController, DesaiGains
from auvform.control.estimators import LeaderEstimator
from auvform.control.lalpha import LAlphaController
from auvform.errors import ConfigError

CONTROLLER_KINDS = ("desai", "lalpha")


def make_follower_controller(kind: str, formation: FormationParams, gains: Gains | DesaiGains | None,
                             limits: VehicleLimits, dt: float, estimator: LeaderEstimator,
                             **params: Any) -> FollowerController:
    """A follower controller of `kind` ("lalpha" or "desai").

    `gains` must match the kind (Gains for lalpha, DesaiGains for desai; None means the defaults).
    `params` go to the controller: `memory` for lalpha, `d` for desai.
    """
    if kind == "lalpha":
        gains = Gains() if gains is None else gains
        if not isinstance(gains, Gains):
            raise ConfigError("gains", f"the lalpha controller takes Gains(kv, kw, horizon) (got {gains!r})")
        allowed = {"memory"}
        make: Any = LAlphaController
    elif kind == "desai":
        gains = DesaiGains() if gains is None else gains
        if not isinstance(gains, DesaiGains):
            raise ConfigError("gains", f"the desai controller takes DesaiGains(k1, k2) (got {gains!r})")
        allowed = {"d"}
        make = DesaiController
    else:
        raise ConfigError("controller", f"unknown controller {kind!r} (valid: {', '.join(CONTROLLER_KINDS)})")
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise ConfigError(unknown[0], f"not a parameter of the {kind} controller (valid: {sorted(allowed)})")
    return make(formation, gains, limits, dt, estimator, **params)
