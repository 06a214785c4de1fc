"""The `kalman` leader estimator fusing the acoustic range to its leader (`estimator.fuse_range`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from auvform.analysis.load import load_run
from auvform.config.loader import load_mission, mission_from_data
from auvform.control.estimators import CtrvKalmanEstimator
from auvform.errors import ConfigError
from auvform.state import Pose


def _filter_with_two_samples() -> CtrvKalmanEstimator:
    est = CtrvKalmanEstimator(measurement_noise=1.0)
    est.observe(Pose(0.0, 0.0, 0.0, 5.0, 0.0))
    est.observe(Pose(1.0, 1.0, 0.0, 5.0, 0.0))
    return est


def test_a_range_moves_the_estimate_along_the_line_of_sight_only() -> None:
    est = _filter_with_two_samples()
    before = est.estimate(1.0)
    # The follower believes it is 10 m east of the reported leader; the range says 12 m.
    own = (before.x, before.y + 10.0, 5.0)
    assert est.observe_range(1.0, 12.0, *own, sigma_m=0.5)
    after = est.estimate(1.0)
    assert after.y < before.y - 0.5  # pushed away from the follower, towards 12 m
    assert abs(after.y - own[1]) < 12.0
    assert after.x == pytest.approx(before.x, abs=0.05)
    assert (after.psi, after.r) == (before.psi, before.r)
    assert np.hypot(after.vx, after.vy) == pytest.approx(np.hypot(before.vx, before.vy))


def test_a_range_that_agrees_with_the_estimate_changes_nothing_and_others_are_ignored() -> None:
    est = _filter_with_two_samples()
    before = est.estimate(1.0)
    assert est.observe_range(1.0, 10.0, before.x, before.y + 10.0, 5.0, sigma_m=0.5)
    assert est.estimate(1.0) == before
    assert not est.observe_range(0.5, 3.0, 0.0, 0.0, 5.0, sigma_m=0.5)  # not the newest sample's frame
    assert not CtrvKalmanEstimator().observe_range(0.0, 3.0, 0.0, 0.0, 0.0, sigma_m=0.5)  # no sample yet


def _raw(missions_dir: Path) -> dict:
    return yaml.safe_load((missions_dir / "formation_change_acoustic.yaml").read_text())


@pytest.mark.parametrize(("overrides", "field"), [
    (["vehicles.f1.estimator={kind: paper, fuse_range: true}"], "vehicles[f1].estimator.fuse_range"),
    (["vehicles.f1.estimator={kind: kalman, fuse_range: true}", "channel.sound_speed=null"],
     "vehicles[f1].estimator.fuse_range"),
    (["vehicles.f1.estimator={kind: kalman, fuse_range: true}", "vehicles.f1.controller={kind: ros2, "
      "namespace: team/f1}", "timing.mode=realtime"], "vehicles[f1].estimator.fuse_range"),
    (["vehicles.f1.estimator={kind: kalman, range_noise: 0}"], "vehicles[f1].estimator.range_noise"),
])
def test_bad_range_fusion_settings_name_the_field(missions_dir: Path, overrides: list[str],
                                                  field: str) -> None:
    with pytest.raises(ConfigError) as info:
        mission_from_data(_raw(missions_dir), overrides)
    assert info.value.field == field


def test_a_follower_fusing_ranges_uses_them(missions_dir: Path, tmp_path: Path) -> None:
    from auvform.in_process import run_inproc

    base = ["timing.duration_s=60", "inflection_points.0.at.t=20", "inflection_points.1.at.t=40",
            "vehicles.leader.navigation={kind: dead_reckoning, heading_bias_sigma: 3deg, "
            "dvl_scale_sigma: 0.02}",
            "vehicles.f1.estimator={kind: kalman, measurement_noise: 1.0}"]
    plain = load_mission(missions_dir / "formation_change_acoustic.yaml", base)
    fused = load_mission(missions_dir / "formation_change_acoustic.yaml",
                         [*base, "vehicles.f1.estimator.fuse_range=true",
                          "vehicles.f1.estimator.range_noise=0.2"])
    run_inproc(plain, tmp_path / "plain.mcap")
    run_inproc(fused, tmp_path / "fused.mcap")
    a, b = load_run(tmp_path / "plain.mcap"), load_run(tmp_path / "fused.mcap")
    # f1 knows its own position (perfect navigation) yet measures ranges to fuse them; it logs them.
    assert "f1" in b.ranges and "f1" not in a.ranges
    r = b.ranges["f1"]
    assert np.allclose(r["range"], r["true_range"])  # perfect clocks
    # With its own position right, the fused estimate of the leader is nearer the true distance.
    def range_error(run) -> float:
        c, leader, f1 = run.controller["f1"], run.truth["leader"], run.truth["f1"]
        ok = c["mode"] == 2
        est = np.hypot(c["est_x"][ok] - f1["x"][ok], c["est_y"][ok] - f1["y"][ok])
        true = np.hypot(leader["x"][ok] - f1["x"][ok], leader["y"][ok] - f1["y"][ok])
        return float(np.sqrt(np.mean((est - true) ** 2)))

    assert range_error(b) < 0.7 * range_error(a)
