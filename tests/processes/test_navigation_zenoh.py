"""With navigation errors on, separate processes over Zenoh record what the in-process run records,
and a rerun repeats it."""

from __future__ import annotations

from pathlib import Path

from auvform.analysis.load import load_run
from auvform.messages import FixKind

NAV = ("{kind: dead_reckoning, dvl_noise_mps: 0.02, dvl_scale_sigma: 0.01, heading_bias_sigma: 1deg, "
       "heading_noise: 0.5deg, depth_noise_m: 0.05, clock_offset_s: 0.002, "
       "fixes: {usbl: {source: leader, interval_s: 4}}}")
LEADER_NAV = "{kind: dead_reckoning, dvl_scale_sigma: 0.01}"


def test_zenoh_and_inproc_agree_with_navigation_errors(tmp_path: Path, zenoh_matches_inproc) -> None:
    pa = zenoh_matches_inproc("--set", f"vehicles.role=follower.navigation={NAV}",
                              "--set", f"vehicles.leader.navigation={LEADER_NAV}", zenoh_runs=2)
    assert "/f1/navigation" in pa and "/f1/believed_pose" in pa and "/f1/ranges" in pa
    run = load_run(tmp_path / "a" / "run.mcap")
    assert (run.navigation["f1"]["fix"] == FixKind.USBL_VEHICLE).any()
