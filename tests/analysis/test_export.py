"""`auvsim export RUN.mcap --ros2 OUT`: a real in-process run written as a ROS 2 bag, read back with
rosbags' own reader and deserializer, and analysed again."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from auvform.analysis.bag import read_bag_tracks
from auvform.analysis.export import MARKER_RATE_HZ
from auvform.analysis.load import load_run
from auvform.analysis.metrics import METRIC_KEYS, formation_errors
from auvform.cli import main
from auvform.config.loader import load_mission
from auvform.in_process import run_inproc
from auvform.messages import ModemEventKind
from auvform.ros import conventions as rc

SHORT = {"duration_s": 60, "ips": (20, 40)}
NAV = "vehicles.f1.navigation={kind: dead_reckoning, dvl_noise_mps: 0.02, heading_noise: 0.5deg}"
# The bag has the frames each follower's modem delivered (so the age of information), not those sent.
NOT_IN_A_BAG = {"control_effort", "packet_delivery_ratio"}


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory, missions_dir: Path) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("export")
    raw = yaml.safe_load((missions_dir / "formation_change_acoustic.yaml").read_text())
    raw["timing"]["duration_s"] = SHORT["duration_s"]
    for ip, t in zip(raw["inflection_points"], SHORT["ips"], strict=True):
        ip["at"]["t"] = t
    mission = d / "mission.yaml"
    mission.write_text(yaml.safe_dump(raw))
    run = d / "run.mcap"
    run_inproc(load_mission(mission, [NAV]), run)
    out = {"mission": mission, "run": run, "mcap": d / "out.mcap", "sqlite3": d / "out.db3"}
    assert main(["export", str(run), "--ros2", str(out["mcap"])]) == 0
    assert main(["export", str(run), "--ros2", str(out["sqlite3"]), "--storage", "sqlite3"]) == 0
    return out


def _read_back(path: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the bag, deserialized by rosbags, per topic: (log time ns, message)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(path) as reader:
        for connection, t_ns, data in reader.messages():
            out.setdefault(connection.topic, []).append((t_ns, ts.deserialize_cdr(data, connection.msgtype)))
    return out


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_the_bag_read_back_by_rosbags_equals_the_run(exported: dict[str, Path], storage: str) -> None:
    run = load_run(exported["run"])
    bag = _read_back(exported[storage])
    assert exported[storage].is_file()
    for vid in run.ids:
        truth = run.truth[vid]
        topics = rc.topics_for(vid)
        msgs = bag[topics.odom]
        assert [t for t, _ in msgs] == [round(t * 1e9) for t in truth["t"]]
        m0 = msgs[0][1]
        assert m0.header.frame_id == "map" and m0.child_frame_id == f"{vid}/base_link"
        stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in msgs])
        assert np.array_equal(stamps, [round(t * 1e9) for t in truth["t"]])
        pos = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                        for _, m in msgs])
        assert np.array_equal(pos, np.column_stack([truth["y"], truth["x"], -truth["z"]]))  # ENU
        q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
                       m.pose.pose.orientation.w] for _, m in msgs])
        phi, theta, psi = rc.attitude_enu_to_ned_arrays(*q.T)
        assert phi == pytest.approx(truth["phi"], abs=1e-9)
        assert theta == pytest.approx(truth["theta"], abs=1e-9)
        assert _wrap(psi - truth["psi"]) == pytest.approx(0.0, abs=1e-9)
        lin = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z]
                        for _, m in msgs])
        ang = np.array([[m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z]
                        for _, m in msgs])
        assert np.array_equal(lin, np.column_stack([truth["u"], -truth["v"], -truth["w"]]))  # FLU
        assert np.array_equal(ang, np.column_stack([truth["p"], -truth["q"], -truth["r"]]))
    # Believed odometry only for f1, whose navigation is modelled.
    believed = {t for t in bag if t.endswith("/believed/odom")}
    assert believed == {rc.topics_for("f1").believed_odom}
    nav = run.navigation["f1"]
    msgs = bag[rc.topics_for("f1").believed_odom]
    assert len(msgs) == len(nav)
    assert np.array_equal([m.pose.pose.position.y for _, m in msgs], nav["x"])
    assert np.array_equal([m.pose.covariance[0] for _, m in msgs], nav["sigma"] ** 2)
    assert len(bag[rc.CLOCK_TOPIC]) == len(run.truth["leader"])


def test_leader_poses_are_what_each_modem_delivered(exported: dict[str, Path]) -> None:
    run = load_run(exported["run"])
    bag = _read_back(exported["mcap"])
    leader = run.address("leader")
    source = run.truth["leader"]
    for fid in run.follower_ids:
        ev = run.modem[fid]
        got = ev[(ev["kind"] == ModemEventKind.DELIVERY) & (ev["receiver"] == run.address(fid))
                 & (ev["sender"] == leader)]
        msgs = bag[rc.topics_for(fid).leader_pose]
        assert len(got) > 5 and len(msgs) == len(got)
        for (t_ns, m), e in zip(msgs, got, strict=True):
            assert t_ns == round(e["t"] * 1e9)  # logged when delivered
            stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            assert stamp == round(e["t_tx"] * 1e9)  # stamped with the pose's own time
            i = int(np.argmin(np.abs(source["t"] - e["t_tx"])))
            assert (m.pose.position.x, m.pose.position.y) == (float(np.float32(source["y"][i])),
                                                              float(np.float32(source["x"][i])))


def test_markers_sit_at_the_slots(exported: dict[str, Path]) -> None:
    run = load_run(exported["run"])
    bag = _read_back(exported["mcap"])
    markers = bag[rc.MARKERS_TOPIC]
    assert len(markers) == math.floor((run.t_end - run.t_start) * MARKER_RATE_HZ + 1e-9) + 1
    schedule = run.schedule()
    e = formation_errors(run.truth["f2"], schedule.segments("f2"), run.truth)
    t_ns, m = markers[50]
    i = int(np.argmin(np.abs(e.t - t_ns / 1e9)))
    slots = [mk for mk in m.markers if mk.ns == "slots"]
    assert len(slots) == 3 and len([mk for mk in m.markers if mk.ns == "links"]) == 3
    f2 = slots[run.follower_ids.index("f2")]
    assert (f2.pose.position.x, f2.pose.position.y) == pytest.approx((e.slot_y[i], e.slot_x[i]), abs=1e-9)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_analyze_of_the_export_gives_the_metrics_of_the_run(exported: dict[str, Path], storage: str,
                                                            capsys: pytest.CaptureFixture) -> None:
    assert main(["analyze", str(exported["run"]), "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    # No --track: the bag's /<id>/odom topics, as the export writes them.
    assert main(["analyze", str(exported[storage]), "--mission", str(exported["mission"]), "--json"]) == 0
    theirs = json.loads(capsys.readouterr().out)
    assert theirs["inflection_points_s"] == ours["inflection_points_s"] == [20.0, 40.0]
    assert set(theirs["unavailable"]) == {*NOT_IN_A_BAG, "believed_rms_position_error_m", "navigation"}
    assert theirs["leader_pose_topics"] == {fid: f"/{fid}/leader_pose" for fid in ("f1", "f2", "f3")}
    for fid, m in ours["followers"].items():
        got = theirs["followers"][fid]
        for key in METRIC_KEYS:
            if key in NOT_IN_A_BAG:
                assert got[key] is None
            else:
                assert got[key] == pytest.approx(m[key], abs=1e-6), (fid, key)
        for p, q in zip(m["phases"], got["phases"], strict=True):
            for key in set(METRIC_KEYS) - NOT_IN_A_BAG:
                assert q[key] == pytest.approx(p[key], abs=1e-6), (fid, p["index"], key)


def test_export_refuses_to_overwrite_or_mismatch(exported: dict[str, Path], tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    assert main(["export", str(exported["run"]), "--ros2", str(exported["mcap"])]) == 2
    assert "exists already" in capsys.readouterr().err
    mismatch = ["export", str(exported["run"]), "--ros2", str(tmp_path / "x.mcap"), "--storage", "sqlite3"]
    assert main(mismatch) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and ".db3" in err
    assert list(tmp_path.iterdir()) == []  # nothing half-written
    assert main(["export", str(exported["run"]), "--ros2", str(tmp_path / "folder")]) == 0
    assert sorted(p.name for p in (tmp_path / "folder").iterdir()) == ["folder.mcap", "metadata.yaml"]
    assert [p.name for p in tmp_path.iterdir()] == ["folder"]


def _as_recorded_live(exported: Path, out: Path, depth_of: str) -> Path:
    """The exported bag as `ros2 bag record` of the live topics (`auvsim ros2`) would log it: every
    message at the wall-clock time it was published, a run at half real time, a /clock at each
    time something is published (as the live stream does), the messages 1 ns after it,
    stamps unchanged; plus `depth_of`'s depth on an unstamped Float64 topic."""
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.typesys import Stores, get_typestore

    from auvform.ros import bags

    ts = get_typestore(Stores.ROS2_JAZZY)
    wall_epoch_ns = 1_766_000_000_000_000_000

    def wall(sim_ns: int) -> int:
        return wall_epoch_ns + 2 * sim_ns

    with Reader(exported) as reader, Writer(out, version=9) as writer:
        connections = {c.topic: writer.add_connection(c.topic, c.msgtype, typestore=ts)
                       for c in reader.connections}
        depth = writer.add_connection(f"/{depth_of}/depth", bags.FLOAT64, typestore=ts)
        times = set()
        for c, t_ns, data in reader.messages():
            if c.topic == rc.CLOCK_TOPIC:
                continue
            times.add(t_ns)
            writer.write(connections[c.topic], wall(t_ns) + 1, data)
            if c.topic == f"/{depth_of}/odom":
                z = ts.deserialize_cdr(data, c.msgtype).pose.pose.position.z
                writer.write(depth, wall(t_ns) + 1,
                             ts.serialize_cdr(ts.types[bags.FLOAT64](data=-z), bags.FLOAT64))
        for t_ns in sorted(times):
            writer.write(connections[rc.CLOCK_TOPIC], wall(t_ns),
                         ts.serialize_cdr(bags.clock(ts, t_ns), bags.CLOCK))
    return out


def test_a_bag_recorded_in_wall_clock_time_is_read_in_simulation_time(
        exported: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A bag that logged the live topics by the wall clock is read through its /clock: the ages of
    information (delivery's /clock minus the pose's stamp) and an unstamped depth topic come out as
    from the export, whose log times are simulation time."""
    live = _as_recorded_live(exported["mcap"], tmp_path / "live", depth_of="f1")
    assert main(["analyze", str(exported["mcap"]), "--mission", str(exported["mission"]), "--json"]) == 0
    reference = json.loads(capsys.readouterr().out)
    assert main(["analyze", str(live), "--mission", str(exported["mission"]), "--json",
                 "--depth", "f1=/f1/depth"]) == 0
    got = json.loads(capsys.readouterr().out)
    for fid, m in reference["followers"].items():
        assert m["mean_age_of_information_s"] is not None
        for key in set(METRIC_KEYS) - NOT_IN_A_BAG:
            assert got["followers"][fid][key] == pytest.approx(m[key], abs=1e-6), (fid, key)
    with_depth, _ = read_bag_tracks(live, {"f1": "/f1/odom"}, {"f1": "/f1/depth"})
    from_odom, _ = read_bag_tracks(exported["mcap"], {"f1": "/f1/odom"})
    assert np.ptp(from_odom["f1"].values["z"]) > 0.01  # the depth moves, so a frozen one would show
    assert np.allclose(with_depth["f1"].values["z"], from_odom["f1"].values["z"], atol=1e-9)


def test_export_into_a_missing_or_impossible_folder(exported: dict[str, Path], tmp_path: Path,
                                                    capsys: pytest.CaptureFixture) -> None:
    deep = tmp_path / "new" / "bags" / "x.mcap"  # made, as --plots and --csv make theirs
    assert main(["export", str(exported["run"]), "--ros2", str(deep)]) == 0
    assert deep.is_file() and [p.name for p in deep.parent.iterdir()] == ["x.mcap"]
    capsys.readouterr()
    assert main(["export", str(exported["run"]), "--ros2", "/proc/x/bag.mcap"]) == 2
    err = capsys.readouterr().err
    assert err.splitlines() == [err.splitlines()[0]] and err.startswith(
        "auvsim export: error: --ros2: cannot create /proc/x: "), err
