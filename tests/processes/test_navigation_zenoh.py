"""With navigation errors on, separate processes over Zenoh record what the in-process run records,
and a rerun repeats it."""

from __future__ import annotations

import shutil
from pathlib import Path

from auvform.analysis.load import load_run
from auvform.messages import FixKind

NAV = ("{kind: dead_reckoning, dvl_noise_mps: 0.02, dvl_scale_sigma: 0.01, heading_bias_sigma: 1deg, "
       "heading_noise: 0.5deg, depth_noise_m: 0.05, clock_offset_s: 0.002, "
       "fixes: {usbl: {source: leader, interval_s: 4}}}")


def test_zenoh_and_inproc_agree_with_navigation_errors(missions_dir: Path, tmp_path: Path, auvsim,
                                                       processes_with, payloads) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    args = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
            "--set", "inflection_points.1.at.t=20", "--set", f"vehicles.role=follower.navigation={NAV}",
            "--set", "vehicles.leader.navigation={kind: dead_reckoning, dvl_scale_sigma: 0.01}"]
    a = auvsim("run", str(mission), "--out", str(tmp_path / "a"), *args)
    b = auvsim("run", str(mission), "--out", str(tmp_path / "b"), *args)
    c = auvsim("run", str(mission), "--out", str(tmp_path / "c"), "--transport", "inproc", *args)
    for res in (a, b, c):
        assert res.returncode == 0, res.stderr
    pa, pb, pc = (payloads(tmp_path / d / "run.mcap") for d in "abc")
    assert "/f1/navigation" in pa and "/f1/believed_pose" in pa and "/f1/ranges" in pa
    assert pa == pb
    assert pa == pc
    run = load_run(tmp_path / "a" / "run.mcap")
    assert (run.navigation["f1"]["fix"] == FixKind.USBL_VEHICLE).any()
    assert processes_with(str(mission)) == []
