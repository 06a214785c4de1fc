"""Formation shapes: slots relative to the formation leader."""

from __future__ import annotations

import math

import pytest

from auvform.control.lalpha import FormationParams, desired_point
from auvform.control.shapes import shape_slots
from auvform.errors import ConfigError


def _offsets(slots: list[FormationParams]) -> list[float]:
    # Offsets from a leader at the origin heading north, flattened: north, east, north, east, ...
    return [v for s in slots for v in desired_point(0.0, 0.0, 0.0, s)]


def test_line_abreast_alternates_starboard_and_port_one_step_out_per_pair():
    slots = shape_slots("line_abreast", 4, 3.0)
    assert [(s.l_d, s.alpha_d) for s in slots] == [
        (3.0, math.pi / 2), (3.0, -math.pi / 2), (6.0, math.pi / 2), (6.0, -math.pi / 2)]
    assert _offsets(slots)[6:] == pytest.approx([0.0, -6.0])


def test_column_is_one_behind_the_other():
    slots = shape_slots("column", 3, 2.0)
    assert _offsets(slots) == pytest.approx([-2.0, 0.0, -4.0, 0.0, -6.0, 0.0])


def test_wedge_ranks_are_k_spacings_astern_and_abeam():
    slots = shape_slots("wedge", 3, 2.0)
    assert [s.alpha_d for s in slots] == [3 * math.pi / 4, -3 * math.pi / 4, 3 * math.pi / 4]
    assert _offsets(slots) == pytest.approx([-2.0, 2.0, -2.0, -2.0, -4.0, 4.0])


def test_no_followers_no_slots():
    assert shape_slots("column", 0, 2.0) == []


@pytest.mark.parametrize(
    ("shape", "n", "spacing", "field"),
    [("diamond", 2, 1.0, "shape"), ("column", -1, 1.0, "n_followers"), ("column", 1.5, 1.0, "n_followers"),
     ("wedge", 2, 0.0, "spacing"), ("wedge", 2, math.nan, "spacing")],
)
def test_bad_input_names_the_field(shape, n, spacing, field):
    with pytest.raises(ConfigError) as err:
        shape_slots(shape, n, spacing)
    assert err.value.field == field


def test_unknown_shape_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="column, line_abreast, wedge"):
        shape_slots("diamond", 1, 1.0)
