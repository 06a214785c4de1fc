"""The scene's current layer: one arrow per vehicle along the water's motion, in ENU."""

from __future__ import annotations

import math

import pytest

from auvform.recording.display import CURRENT_ARROW_M_PER_MPS, current_entity


def test_a_current_towards_east_is_an_arrow_along_enu_x_from_the_vehicle() -> None:
    entity = current_entity("f1", 3.0, 10.0, 20.0, 5.0, 0.0, 0.3, (1.0, 0.0, 0.0))
    (arrow,) = entity["arrows"]
    assert entity["id"] == "f1/current"
    assert arrow["pose"]["position"] == {"x": 20.0, "y": 10.0, "z": -5.0}  # ENU of NED (10, 20, 5)
    q = arrow["pose"]["orientation"]
    assert 2.0 * math.atan2(q["z"], q["w"]) == pytest.approx(0.0)
    assert arrow["shaft_length"] + arrow["head_length"] == pytest.approx(CURRENT_ARROW_M_PER_MPS * 0.3)


def test_a_current_towards_north_points_along_enu_y_and_still_water_draws_nothing() -> None:
    (arrow,) = current_entity("f1", 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, (1.0, 1.0, 1.0))["arrows"]
    q = arrow["pose"]["orientation"]
    assert 2.0 * math.atan2(q["z"], q["w"]) == pytest.approx(math.pi / 2)
    assert current_entity("f1", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, (1.0, 1.0, 1.0))["arrows"] == []
