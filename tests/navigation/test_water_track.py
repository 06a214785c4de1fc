"""A water-track DVL dead-reckons through the water, so in a current the estimate drifts with the
current the vehicle does not know; bottom track does not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from auvform.config.loader import mission_from_data
from auvform.errors import ConfigError
from auvform.messages import BatchKind

ROOT = Path(__file__).resolve().parents[2]


def _mission(dvl: str, current: dict | None):
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    raw["timing"]["duration_s"] = 60
    raw["inflection_points"] = []
    for v in raw["vehicles"]:
        v["navigation"] = {"kind": "dead_reckoning", "dvl": dvl}  # error-free: only the DVL reference
    if current is not None:
        raw["environment"] = {"current": current}
    return mission_from_data(raw)


@pytest.mark.parametrize("dvl", ["bottom_track", "water_track"])
def test_water_track_drifts_with_the_current_and_bottom_track_does_not(fly, dvl: str) -> None:
    current = {"kind": "uniform", "speed": 0.2, "direction": "-30deg"}
    run = fly(_mission(dvl, current))
    cn, ce = 0.2 * np.cos(np.radians(-30)), 0.2 * np.sin(np.radians(-30))
    for vid, kinds in run.items():
        truth, nav = kinds[BatchKind.TRUTH], kinds[BatchKind.NAVIGATION]
        ex, ey = nav["x"] - truth["x"], nav["y"] - truth["y"]
        if dvl == "bottom_track":
            assert np.abs(ex).max() < 1e-9 and np.abs(ey).max() < 1e-9, vid
        else:
            # The estimate misses the current's displacement since t = 0 (the current of each step,
            # felt from the first tick on).
            assert ex == pytest.approx(-cn * truth["t"], abs=1e-9), vid
            assert ey == pytest.approx(-ce * truth["t"], abs=1e-9), vid


def test_in_still_water_water_track_is_bottom_track(fly) -> None:
    a = fly(_mission("bottom_track", None))
    b = fly(_mission("water_track", None))
    for vid in a:
        assert np.array_equal(a[vid][BatchKind.NAVIGATION], b[vid][BatchKind.NAVIGATION])
        assert np.array_equal(a[vid][BatchKind.TRUTH], b[vid][BatchKind.TRUTH])


def test_the_dvl_mode_needs_dead_reckoning() -> None:
    raw = yaml.safe_load((ROOT / "mission" / "formation_change.yaml").read_text())
    raw["vehicles"][1]["navigation"] = {"dvl": "water_track"}
    with pytest.raises(ConfigError) as exc:
        mission_from_data(raw)
    assert exc.value.field == "vehicles[f1].navigation.dvl"
