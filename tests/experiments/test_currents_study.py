"""The shipped cross-current study is valid and its grid sets what its labels say."""

from __future__ import annotations

import math
from pathlib import Path

from auvform.config.loader import load_mission
from auvform.experiments.grid import grid_points
from auvform.experiments.study import load_study
from auvform.experiments.sweep import validate


def test_the_currents_study_is_valid_and_sets_speed_guidance_and_link(missions_dir: Path) -> None:
    study = load_study(missions_dir / "experiments" / "currents_study.yaml")
    (s,) = study.sweeps
    followers, seed = validate(s.sweep)
    assert followers == ["f1", "f2"] and seed == 500
    points = grid_points(s.sweep.axes)
    assert len(points) * study.seeds <= 100  # minutes on two cores
    for point in points:
        mission = load_mission(s.sweep.mission, [*s.sweep.base_overrides, *point.overrides])
        coords = point.coords
        assert mission.environment.current.speed == coords["environment.current.speed"]
        assert mission.environment.current.direction == math.pi / 2  # across the leg
        assert mission.leader.guidance == coords["guidance"]
        assert (mission.channel.tdma is None) == (coords["link"] == "perfect")
