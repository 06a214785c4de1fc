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

    lalpha: `gains` is a Gains (None: the paper's), `params` may hold `memory`.
    desai: `params` may hold `d`, `k1`, `k2`; `gains` may be a DesaiGains (overridden by k1, k2 when
    given), None, or the l-alpha Gains, which do not apply to this controller and are not used (so
    that a caller can pass one mission's gains whatever the kind).
    """
    if kind == "lalpha":
        gains = Gains() if gains is None else gains
        if not isinstance(gains, Gains):
            raise ConfigError("gains", f"the lalpha controller takes Gains(kv, kw, horizon) (got {gains!r})")
        _check_params(kind, params, {"memory"})
        return LAlphaController(formation, gains, limits, dt, estimator, **params)
    if kind == "desai":
        _check_params(kind, params, {"d", "k1", "k2"})
        base = gains if isinstance(gains, DesaiGains) else DesaiGains()
        desai_gains = DesaiGains(params.pop("k1", base.k1), params.pop("k2", base.k2))
        return DesaiController(formation, desai_gains, limits, dt, estimator, **params)
    raise ConfigError("controller", f"unknown controller {kind!r} (valid: {', '.join(CONTROLLER_KINDS)})")


def _check_params(kind: str, params: dict[str, Any], allowed: set[str]) -> None:
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise ConfigError(unknown[0], f"not a parameter of the {kind} controller (valid: {sorted(allowed)})")
