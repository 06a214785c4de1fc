"""Navigation in whole in-process runs: zero errors change nothing, the log carries the belief, fixes
from another vehicle travel over the acoustic link, runs repeat."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.load import load_run
from auvform.analysis.metrics import run_metrics
from auvform.config.loader import load_mission
from auvform.in_process import run_inproc
from auvform.messages import BatchKind, DropReason, FixKind, ModemEventKind
from auvform.recording import topics

SHORT = ["timing.duration_s=60", "inflection_points.0.at.t=20", "inflection_points.1.at.t=40"]
ERRORS = ("{kind: dead_reckoning, dvl_noise_mps: 0.02, dvl_scale_sigma: 0.01, heading_bias_sigma: 1deg, "
          "heading_noise: 0.5deg, depth_noise_m: 0.05, clock_offset_s: 0.002}")
ZERO = "{kind: dead_reckoning, fixes: {usbl: {source: leader, interval_s: 5}}}"


def _run(missions_dir: Path, path: Path, *overrides: str, mission: str = "formation_change_acoustic.yaml"):
    m = load_mission(missions_dir / mission, [*SHORT, *overrides])
    run_inproc(m, path)
    return m, load_run(path)


def test_dead_reckoning_with_every_error_zero_gives_the_run_of_perfect_navigation(missions_dir: Path,
                                                                                  tmp_path: Path) -> None:
    _, perfect = _run(missions_dir, tmp_path / "perfect.mcap")
    m, zero = _run(missions_dir, tmp_path / "zero.mcap", f"vehicles.role=follower.navigation={ZERO}",
                   "vehicles.leader.navigation.kind=dead_reckoning")
    for vid in m.ids:
        assert zero.truth[vid].tobytes() == perfect.truth[vid].tobytes(), vid
        assert zero.modem[vid].tobytes() == perfect.modem[vid].tobytes(), vid
        if vid in perfect.controller:
            assert zero.controller[vid].tobytes() == perfect.controller[vid].tobytes(), vid
        nav, truth = zero.navigation[vid], zero.truth[vid]
        assert np.array_equal(nav["x"], truth["x"]) and np.array_equal(nav["psi"], truth["psi"])
    # The perfect run's log has no navigation channel at all; the other has one per vehicle.
    assert len(perfect.navigation) == 0 and set(zero.navigation) == set(m.ids)


def test_navigation_errors_reach_the_log_the_frames_and_the_analysis(missions_dir: Path,
                                                                    tmp_path: Path) -> None:
    m, run = _run(missions_dir, tmp_path / "nav.mcap", f"vehicles.f1.navigation={ERRORS}")
    assert set(run.navigation) == {"f1"}
    truth, nav = run.truth["f1"], run.navigation["f1"]
    error = np.hypot(nav["x"] - truth["x"], nav["y"] - truth["y"])
    assert error[-1] > 0.05 and error[0] == 0.0
    # f1 measured a range from every frame it decoded, off by c times its clock offset (the
    # leader's clock is right).
    ranges = run.ranges
    assert "f1" in ranges and "f2" not in ranges  # only vehicles with modelled navigation measure
    r = ranges["f1"]
    leader = m.address("leader")
    from_leader = r[r["sender"] == leader]
    assert len(from_leader) > 10
    assert np.allclose(from_leader["range"] - from_leader["true_range"], 1500.0 * 0.002)
    metrics = json.loads(json.dumps(run_metrics(run)))
    assert set(metrics["navigation"]) == set(m.ids)
    f1 = metrics["navigation"]["f1"]
    assert f1["final_error_m"] == pytest.approx(float(error[-1]))
    assert f1["rms_error_m"] == pytest.approx(float(np.sqrt(np.mean(error ** 2))))
    assert f1["error_per_distance"] == pytest.approx(f1["final_error_m"] / f1["distance_m"])
    assert metrics["navigation"]["leader"]["rms_error_m"] == 0.0
    for fid in ("f1", "f2", "f3"):
        believed = metrics["followers"][fid]["believed_rms_position_error_m"]
        assert believed is not None and believed >= 0.0
        assert "rms_position_error_m" in metrics["followers"][fid]


def _carriers(tx_times: np.ndarray, interval: float) -> np.ndarray:
    """Of a sender's transmission times, those of the first frame in each new fix interval."""
    epochs = np.floor(tx_times / interval + 1e-9)
    previous = np.concatenate([[0.0], epochs[:-1]])
    return tx_times[epochs > previous]


def test_a_usbl_fix_lost_on_the_link_is_not_applied(missions_dir: Path, tmp_path: Path) -> None:
    usbl = "{source: leader, interval_s: 4, range_fraction: 0.01, floor_m: 0.3}"
    m, run = _run(missions_dir, tmp_path / "lossy.mcap", f"vehicles.f1.navigation={ERRORS}",
                  f"vehicles.f1.navigation.fixes.usbl={usbl}", "channel.loss.model=bernoulli",
                  "channel.loss.p=0.5")
    leader, f1 = m.address("leader"), m.address("f1")
    events = run.modem_events()
    tx = events[(events["kind"] == ModemEventKind.TX) & (events["sender"] == leader)]
    carriers = set(np.rint(_carriers(np.unique(tx["t_tx"]), 4.0) * 1000).astype(int).tolist())
    got = events[(events["kind"] == ModemEventKind.DELIVERY) & (events["sender"] == leader)
                 & (events["receiver"] == f1)]
    delivered = [t for t in np.rint(got["t_tx"] * 1000).astype(int).tolist() if t in carriers]
    nav = run.navigation["f1"]
    fixes = nav[nav["fix"] == FixKind.USBL_VEHICLE]
    assert 3 <= len(delivered) < len(carriers)  # some fixes got through, some were lost
    assert len(fixes) == len(delivered)
    # Each one applied at the first tick after its frame was delivered.
    t_delivery = sorted(float(d) for d, t in zip(got["t"], np.rint(got["t_tx"] * 1000).astype(int).tolist(),
                                                  strict=True) if t in carriers)
    dt = m.timing.control_dt_s
    assert fixes["t"].tolist() == pytest.approx([math.ceil(t / dt - 1e-9) * dt for t in t_delivery])


def test_runs_with_navigation_errors_repeat_and_the_seed_changes_them(missions_dir: Path,
                                                                      tmp_path: Path) -> None:
    args = (f"vehicles.role=follower.navigation={ERRORS}",
            "vehicles.f2.navigation.fixes.usbl={source: f1, interval_s: 5}")
    _, a = _run(missions_dir, tmp_path / "a.mcap", *args)
    _, b = _run(missions_dir, tmp_path / "b.mcap", *args)
    _, c = _run(missions_dir, tmp_path / "c.mcap", *args, "seed=9")
    for vid in ("f1", "f2", "f3"):
        assert a.navigation[vid].tobytes() == b.navigation[vid].tobytes()
        assert a.truth[vid].tobytes() == b.truth[vid].tobytes()
        assert a.navigation[vid].tobytes() != c.navigation[vid].tobytes()
    assert (a.navigation["f2"]["fix"] == FixKind.USBL_VEHICLE).sum() > 3
    assert topics.believed_pose_topic("f1") in _topics(tmp_path / "a.mcap")


def _topics(path: Path) -> set[str]:
    from mcap.reader import make_reader

    with path.open("rb") as f:
        return {c.topic for c in make_reader(f).get_summary().channels.values()}


def test_fixes_from_a_vehicle_that_is_not_the_leader_do_not_depend_on_when_frames_are_taken(
        missions_dir: Path, every_frame_every_tick: type, fly) -> None:
    # f3 follows the leader and gets USBL fixes from f2 on a channel with collisions and bursts:
    # taking frames lazily must give the run that taking them all at every tick gives.
    m = load_mission(missions_dir / "formation_change_acoustic.yaml", [
        *SHORT, "channel.tdma.slot_s=0.6", "channel.tdma.guard_s=0.0", "channel.jitter_s=0.5",
        "channel.loss={model: gilbert_elliott, p_good_to_bad: 0.1, p_bad_to_good: 0.3}",
        f"vehicles.f3.navigation={ERRORS}",
        "vehicles.f3.navigation.fixes.usbl={source: f2, interval_s: 3}"])
    lazy, eager = fly(m), fly(m, every_frame_every_tick)
    for kind in (BatchKind.TRUTH, BatchKind.NAVIGATION):
        assert lazy["f3"][kind].tobytes() == eager["f3"][kind].tobytes(), kind
    ranges = [np.sort(run["f3"][BatchKind.RANGE], order=["t", "sender", "seq"]) for run in (lazy, eager)]
    assert ranges[0].tobytes() == ranges[1].tobytes()
    assert (eager["f3"][BatchKind.NAVIGATION]["fix"] == FixKind.USBL_VEHICLE).sum() >= 3
    reasons = set(eager["f3"][BatchKind.MODEM]["reason"].tolist())
    assert {DropReason.COLLISION, DropReason.BURST} <= reasons
