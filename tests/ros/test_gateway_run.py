"""`auvsim run --ros2` seen by a ROS 2 node written here: every vehicle's odometry is the log's truth at
the same stamps (ENU, FLU twist), the believed odometry is the log's navigation, the delivered
leader poses are the frames the follower's modem delivered, `/clock` is monotone, markers are there;
and the log is the one a run without --ros2 writes. A realtime run is published while it flies."""

from __future__ import annotations

import itertools
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from auvform.analysis.load import load_run
from auvform.messages import ModemEventKind

from .conftest import ns

NAV = ("{kind: dead_reckoning, dvl_noise_mps: 0.02, heading_noise: 0.5deg, "
       "fixes: {usbl: {source: leader, interval_s: 4}}}")
ARGS = ["--set", "timing.duration_s=30", "--set", "inflection_points.0.at.t=10",
        "--set", "inflection_points.1.at.t=20", "--set", f"vehicles.f1.navigation={NAV}"]
IDS = ["leader", "f1", "f2", "f3"]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _xyz(v) -> list[float]:
    return [v.x, v.y, v.z]


def _odometry_arrays(msgs: list) -> dict[str, np.ndarray]:
    q = np.array([[*_xyz(m.pose.pose.orientation), m.pose.pose.orientation.w] for m in msgs])
    yaw, pitch, roll = Rotation.from_quat(q).as_euler("ZYX").T
    return {
        "t_ns": np.array([ns(m.header.stamp) for m in msgs]),
        "pos": np.array([_xyz(m.pose.pose.position) for m in msgs]),
        "lin": np.array([_xyz(m.twist.twist.linear) for m in msgs]),
        "ang": np.array([_xyz(m.twist.twist.angular) for m in msgs]),
        "yaw": yaw, "pitch": pitch, "roll": roll,
        "frames": {(m.header.frame_id, m.child_frame_id) for m in msgs},
    }


def test_a_run_seen_from_ros2(missions_dir: Path, tmp_path: Path, auvsim, fleet_listener, processes_with,
                              payloads) -> None:
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change_acoustic.yaml", mission)
    listener = fleet_listener(IDS)
    res = auvsim("run", str(mission), "--out", str(tmp_path / "ros"), "--ros2", "--quiet", *ARGS)
    assert res.returncode == 0, res.stderr
    listener.wait_quiet()
    run = load_run(tmp_path / "ros" / "run.mcap")
    got = listener.messages

    # True odometry: every truth row of every vehicle, at its stamp, in REP 103 frames.
    for vid in IDS:
        truth = run.truth[vid]
        odom = _odometry_arrays(got[f"/{vid}/odom"])
        assert odom["frames"] == {("map", f"{vid}/base_link")}
        order = np.argsort(odom["t_ns"])
        assert np.array_equal(odom["t_ns"][order], np.rint(truth["t"] * 1e9).astype(np.int64))
        o = {k: v[order] for k, v in odom.items() if k != "frames"}
        assert np.allclose(o["pos"], np.column_stack([truth["y"], truth["x"], -truth["z"]]), atol=1e-9)
        assert np.allclose(_wrap(o["yaw"] - (math.pi / 2 - truth["psi"])), 0.0, atol=1e-9)
        assert np.allclose(o["pitch"], -truth["theta"], atol=1e-9)
        assert np.allclose(o["roll"], truth["phi"], atol=1e-9)
        assert np.allclose(o["lin"], np.column_stack([truth["u"], -truth["v"], -truth["w"]]), atol=1e-9)
        assert np.allclose(o["ang"], np.column_stack([truth["p"], -truth["q"], -truth["r"]]), atol=1e-9)

    # Believed odometry only where navigation is modelled, equal to the log's navigation rows.
    assert [vid for vid in IDS if got[f"/{vid}/believed/odom"]] == ["f1"]
    nav = run.navigation["f1"]
    believed = _odometry_arrays(got["/f1/believed/odom"])
    order = np.argsort(believed["t_ns"])
    assert np.array_equal(believed["t_ns"][order], np.rint(nav["t"] * 1e9).astype(np.int64))
    assert np.allclose(believed["pos"][order], np.column_stack([nav["y"], nav["x"], -nav["z"]]), atol=1e-9)
    cov = np.array([m.pose.covariance[0] for m in got["/f1/believed/odom"]])[order]
    assert np.allclose(cov, nav["sigma"] ** 2)

    # Delivered leader poses: one per delivery of a leader frame to each follower, stamped with the
    # frame's time of transmission, carrying the leader's pose then (its own truth: it has no
    # modelled navigation) to the frame's float32 precision.
    events = run.modem_events()
    leader = run.truth["leader"]
    for fid in ("f1", "f2", "f3"):
        delivered = events[(events["kind"] == ModemEventKind.DELIVERY)
                           & (events["receiver"] == run.address(fid))
                           & (events["sender"] == run.address("leader"))]
        poses = got[f"/{fid}/leader_pose"]
        assert len(delivered) > 3
        stamps = sorted(ns(m.header.stamp) for m in poses)
        assert stamps == sorted(np.rint(delivered["t_tx"] * 1e9).astype(np.int64).tolist())
        for m in poses:
            i = int(np.argmin(np.abs(leader["t"] - ns(m.header.stamp) / 1e9)))
            p = m.pose.position
            assert m.header.frame_id == "map"
            assert np.allclose([p.x, p.y, p.z], [leader["y"][i], leader["x"][i], -leader["z"][i]], atol=1e-5)

    # /clock: strictly increasing, from 0 to the end of the run.
    clock = [ns(m.clock) for m in got["/clock"]]
    assert clock[0] == 0 and clock[-1] == round(run.truth["leader"]["t"][-1] * 1e9)
    assert all(a < b for a, b in itertools.pairwise(clock))

    # Markers at the display rate: every vehicle, and every follower's slot and link.
    arrays = got["/formation/markers"]
    assert len(arrays) >= 30 * 2
    last = arrays[-1].markers
    assert {(m.ns, m.id) for m in last if m.ns} == {
        *(("vehicles", i) for i in range(4)), *(("labels", i) for i in range(4)),
        *(("slots", i) for i in range(1, 4)), *(("links", i) for i in range(1, 4))}
    assert all(m.header.frame_id == "map" for m in last)

    # The same run without --ros2 writes the same log, and nothing is left running.
    res = auvsim("run", str(mission), "--out", str(tmp_path / "plain"), "--quiet", *ARGS)
    assert res.returncode == 0, res.stderr
    assert payloads(tmp_path / "ros" / "run.mcap") == payloads(tmp_path / "plain" / "run.mcap")
    assert processes_with(str(mission)) == []


def test_a_realtime_run_is_published_as_it_flies(missions_dir: Path, tmp_path: Path, fleet_listener,
                                                 processes_with) -> None:
    # A lockstep run is published once its stepping pauses or ends; a realtime one as it goes, so a
    # viewer follows it: /clock passes 10 s of the 40 s run long before the run is over (at rtf 2,
    # some 15 s of wall time; all at the end, it would be less than one).
    mission = tmp_path / f"mission-{tmp_path.name}.yaml"
    shutil.copy(missions_dir / "formation_change.yaml", mission)
    listener = fleet_listener(IDS)
    argv = [sys.executable, "-m", "auvform.cli", "run", str(mission), "--out", str(tmp_path / "run"),
            "--ros2", "--quiet", "--realtime", "--rtf", "2", "--set", "timing.duration_s=40",
            "--set", "timing.telemetry_batch_ticks=5", "--set", "inflection_points=[]"]
    run = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                           text=True)
    try:
        clock_at_10_s = None
        deadline = time.monotonic() + 300
        while run.poll() is None and time.monotonic() < deadline:
            clock = listener.messages["/clock"]
            if clock_at_10_s is None and clock and ns(clock[-1].clock) >= 10e9:
                clock_at_10_s = time.monotonic()
            time.sleep(0.1)
        over = time.monotonic()
        _, err = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == 0, err
    assert clock_at_10_s is not None and over - clock_at_10_s > 5.0
    listener.wait_quiet()
    last_tick = load_run(tmp_path / "run" / "run.mcap").truth["leader"]["t"][-1]
    assert ns(listener.messages["/clock"][-1].clock) == round(last_tick * 1e9)
    assert processes_with(str(mission)) == []
