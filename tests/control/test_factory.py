"""Choosing a follower controller by name."""

from __future__ import annotations

import math

import pytest

from auvform.control.desai import DesaiController, DesaiGains
from auvform.control.estimators import make_estimator
from auvform.control.factory import make_follower_controller
from auvform.control.lalpha import FormationParams, Gains, LAlphaController, VehicleLimits
from auvform.errors import ConfigError

SLOT = FormationParams(2.0, math.pi / 2)


def _make(kind, gains=None, **params):
    estimator = make_estimator("paper")
    return make_follower_controller(kind, SLOT, gains, VehicleLimits(), 0.1, estimator, **params)


def test_kinds_and_their_parameters():
    lalpha = _make("lalpha", Gains(kv=0.5), memory="command")
    assert isinstance(lalpha, LAlphaController)
    assert (lalpha.gains.kv, lalpha.memory) == (0.5, "command")
    desai = _make("desai", DesaiGains(2.0, 1.0), d=0.8)
    assert isinstance(desai, DesaiController)
    assert (desai.gains.k1, desai.d) == (2.0, 0.8)
    assert _make("desai").gains == DesaiGains()
    assert _make("lalpha").gains == Gains()


def test_desai_takes_its_gains_as_parameters_next_to_the_lalpha_gains():
    # A caller passing one mission's l-alpha gains whatever the kind, with desai's own as parameters.
    desai = _make("desai", Gains(kv=1.0, kw=10.0), d=0.4, k1=0.5, k2=0.7)
    assert (desai.gains, desai.d) == (DesaiGains(0.5, 0.7), 0.4)
    assert _make("desai", DesaiGains(2.0, 3.0), k2=0.1).gains == DesaiGains(2.0, 0.1)


@pytest.mark.parametrize(
    ("kind", "gains", "params", "field"),
    [
        ("pid", None, {}, "controller"),
        ("lalpha", DesaiGains(), {}, "gains"),
        ("lalpha", "fast", {}, "gains"),
        ("desai", None, {"k1": math.nan}, "k1"),
        ("lalpha", None, {"d": 0.5}, "d"),
        ("desai", None, {"memory": "driven"}, "memory"),
    ],
)
def test_mistakes_name_the_field(kind, gains, params, field):
    with pytest.raises(ConfigError) as err:
        _make(kind, gains, **params)
    assert err.value.field == field


def test_unknown_kind_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="desai, lalpha"):
        _make("pid")
