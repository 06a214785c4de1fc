"""`auvsim analyze BAG`: bags written by rosbags itself, with formation errors known in closed form."""

from __future__ import annotations

import importlib.util
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.bag import (
    _read_mcap_topics,
    _single_mcap_of_folder,
    align,
    bag_metrics,
    bag_run,
    read_bag_topics,
    read_bag_tracks,
)
from auvform.analysis.metrics import rms
from auvform.analysis.report import format_table
from auvform.cli import main
from auvform.config.loader import load_mission
from auvform.ros import bags

_EXAMPLE = Path(__file__).parents[1] / "bags" / "example_bag.py"
_spec = importlib.util.spec_from_file_location("example_bag", _EXAMPLE)
assert _spec is not None and _spec.loader is not None
ex = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ex)


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _write(path: Path, topics: dict[str, tuple[str, list[tuple[int, object]]]],
           storage: str = "mcap") -> Path:
    """A rosbag2 folder written by rosbags: topic -> (type, [(log time ns, message)])."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _typestore()
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        for topic, (msgtype, msgs) in topics.items():
            c = w.add_connection(topic, msgtype, typestore=ts)
            for t_ns, m in msgs:
                w.write(c, t_ns, ts.serialize_cdr(m, msgtype))
    return path


def _header(ts, t_ns: int, frame: str = "map"):
    g = ts.types
    stamp = g["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    return g["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _analyse(bag: Path, mission: Path, **kw):
    m = load_mission(mission)
    tracks = {v.id: v.track for v in m.vehicles}
    read, origin = read_bag_tracks(bag, tracks, kw.get("depths"), kw.get("origin"))
    run, aligned, t0 = bag_run(bag, m, read)
    return run, bag_metrics(run, m, read, aligned, t0, origin)


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    out = {}
    for storage in ("mcap", "sqlite3"):
        for folder in (False, True):
            d = tmp_path_factory.mktemp(f"{storage}-{'folder' if folder else 'file'}")
            out[f"{storage}-{'folder' if folder else 'file'}"] = ex.write_example(d, storage, folder)
    return out


@pytest.mark.parametrize("variant", ["mcap-file", "mcap-folder", "sqlite3-file", "sqlite3-folder"])
def test_metrics_equal_the_closed_form(example: dict, variant: str) -> None:
    mission, bag = example[variant]
    assert bag.is_dir() == variant.endswith("folder")
    run, metrics = _analyse(bag, mission)
    for fid in ("f1", "f2"):
        rows = run.truth[fid]
        t = rows["t"]
        want = ex.expected_errors(fid, t)
        bound = ex.interpolation_bound(fid) + 1e-9
        assert bound < 5e-3  # the stated accuracy: h^2/8 max|f''| of the sampling
        got = metrics["followers"][fid]
        assert got["rms_position_error_m"] == pytest.approx(rms(want["position"]), abs=bound)
        assert got["max_position_error_m"] == pytest.approx(want["position"].max(), abs=bound)
        assert got["final_position_error_m"] == pytest.approx(want["position"][-1], abs=bound)
        assert got["rms_range_error_m"] == pytest.approx(rms(want["range"]), abs=bound)
        assert got["rms_bearing_error_rad"] == pytest.approx(rms(want["bearing"]), abs=bound / 10.0)
        for name in ("control_effort", "packet_delivery_ratio", "mean_age_of_information_s",
                     "believed_rms_position_error_m"):
            assert got[name] is None
    f1 = metrics["followers"]["f1"]
    # Phase 0 holds whole periods of A sin: RMS A / sqrt(2); after the inflection point f1 closes as
    # 10 exp(-s / TAU) on a band of 5 % of 20 m: settled after TAU ln(10), rounded up to a tick.
    assert [p["start_s"] for p in f1["phases"]] == [0.0, ex.T_IP]
    assert f1["phases"][0]["rms_position_error_m"] == pytest.approx(ex.A / math.sqrt(2), abs=2e-3)
    assert f1["phases"][1]["l_d"] == 20.0
    assert f1["phases"][1]["settling_time_s"] == pytest.approx(math.ceil(ex.TAU * math.log(10) / 0.1) * 0.1)
    assert f1["min_separation_m"] == pytest.approx(10.0 - ex.A, abs=ex.interpolation_bound("f1") + 1e-9)
    assert metrics["followers"]["f2"]["min_separation_m"] == pytest.approx(10.0, abs=1e-6)


@pytest.mark.parametrize("variant", ["mcap-file", "mcap-folder"])
def test_fast_mcap_reader_equals_rosbags_reader(example: dict, variant: str) -> None:
    """One .mcap file (alone or in its folder) is read by our chunk reader; rosbags reads the same."""
    _, bag = example[variant]
    topics = list(ex.TOPICS.values())
    if bag.is_dir():
        assert _single_mcap_of_folder(bag) == next(bag.glob("*.mcap"))
    fast = _read_mcap_topics(bag if bag.is_file() else next(bag.glob("*.mcap")), topics)
    assert fast is not None  # the fast reader took the file (no fallback to rosbags)
    assert read_bag_topics(bag, topics)[topics[0]].payloads == fast[topics[0]].payloads
    reference = bags.read_topics(bag, topics)
    for topic in topics:
        assert fast[topic].msgtype == reference[topic].msgtype
        assert np.array_equal(fast[topic].log_ns, reference[topic].log_ns)
        assert fast[topic].payloads == reference[topic].payloads


def test_late_start_and_gap(example: dict) -> None:
    mission, bag = example["mcap-file"]
    run, metrics = _analyse(bag, mission)
    t_samples = ex.sample_times("f2")
    before = t_samples[t_samples < ex.GAP[0]].max()
    after = t_samples[t_samples > ex.GAP[1]].min()
    f2 = run.truth["f2"]["t"]
    assert f2[0] == pytest.approx(ex.T2_START)  # nothing before its first sample
    dropped = np.arange(1501) * 0.1
    dropped = dropped[(dropped > before + 1e-9) & (dropped < after - 1e-9)]
    assert not np.isin(np.round(f2, 6), np.round(dropped, 6)).any()
    assert len(f2) == round((150.0 - ex.T2_START) / 0.1) + 1 - len(dropped)
    assert metrics["tracks"]["f2"]["gaps"] == [[pytest.approx(before), pytest.approx(after)]]
    assert any("f2" in w and f"{len(dropped)} tick(s) dropped" in w for w in metrics["warnings"])
    assert metrics["tracks"]["f1"]["gaps"] == []
    # No leader sample is missing: f1 has an error on every tick of its span.
    assert len(run.truth["f1"]) == 1501


def test_cli_json_table_csv_and_plots(example: dict, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    mission, bag = example["sqlite3-file"]
    assert main(["analyze", str(bag), "--mission", str(mission), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    _, metrics = _analyse(bag, mission)
    assert out["followers"]["f1"]["rms_position_error_m"] == pytest.approx(
        metrics["followers"]["f1"]["rms_position_error_m"])
    assert set(out["unavailable"]) == {"control_effort", "packet_delivery_ratio", "mean_age_of_information_s",
                                      "believed_rms_position_error_m", "navigation"}
    # --track overrides the mission's vehicles[].track (here: with the same topics).
    assert main(["analyze", str(bag), "--mission", str(mission), "--track", "f1=/f1/pose",
                 "--plots", str(tmp_path / "plots"), "--csv", str(tmp_path / "csv")]) == 0
    text = capsys.readouterr().out
    assert "not computable from a bag:" in text
    for key in out["unavailable"]:
        assert f"  {key}: " in text
    assert (tmp_path / "plots" / "formation_error.png").stat().st_size > 10_000
    assert (tmp_path / "plots" / "plan_view.png").stat().st_size > 10_000
    gaps = (tmp_path / "csv" / "gaps.csv").read_text().splitlines()
    assert len(gaps) == 2 and gaps[1].startswith("f2,/f2/pose_cov,")
    assert "f1,all," in (tmp_path / "csv" / "metrics.csv").read_text()
    assert format_table(out).splitlines()[0].endswith("3 vehicles")


def test_bag_outputs_that_cannot_be_written_print_one_line_and_leave_nothing(
        example: dict, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture) -> None:
    import errno

    import auvform.analysis.tables as tables

    mission, bag = example["mcap-file"]
    assert main(["analyze", str(bag), "--mission", str(mission), "--csv", str(tmp_path / "a" / "x")]) == 0
    capsys.readouterr()
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["analyze", str(bag), "--mission", str(mission), "--plots", str(blocker / "plots")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"auvsim analyze: error: --plots: cannot create {blocker / 'plots'}: " \
                                f"{blocker} is a file, not a folder\n"
    original, calls = tables._write, []

    def full_after_one(path: Path, *args: object) -> Path:
        calls.append(path)
        if len(calls) > 1:  # the disk is full for the second table
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(path, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(tables, "_write", full_after_one)
    plots, csvs = tmp_path / "out" / "plots", tmp_path / "out" / "csv"
    argv = ["analyze", str(bag), "--mission", str(mission), "--plots", str(plots), "--csv", str(csvs)]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert out == "" and "Traceback" not in err
    assert err.splitlines() == [f"auvsim analyze: error: --csv: cannot write into {csvs}: No space left "
                                "on device"]
    assert not (tmp_path / "out").exists()


def test_navsatfix_leader_with_a_depth_topic(tmp_path: Path) -> None:
    """A leader tracked by GPS fixes (ENU from pymap3d around the first fix) with its depth on a
    Float64 topic gives the same formation errors as its Odometry."""
    import pymap3d

    ts = _typestore()
    g = ts.types
    lat0, lon0 = 43.0, 5.0
    t = ex.sample_times("leader")
    x, y, _ = ex.ned("leader", t)
    lat, lon, _alt = pymap3d.ned2geodetic(x, y, np.zeros_like(t), lat0, lon0, 0.0)
    fixes, depth = [], []
    for ti, la, lo in zip(t, lat, lon, strict=True):
        ns = ex.EPOCH_NS + round(ti * 1e9)
        fixes.append((ns, g["sensor_msgs/msg/NavSatFix"](
            header=_header(ts, ns, "gps"), status=g["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
            latitude=float(la), longitude=float(lo), altitude=0.0, position_covariance=np.zeros(9),
            position_covariance_type=0)))
        depth.append((ns, g["std_msgs/msg/Float64"](data=5.0)))
    # A fix with status NO_FIX far away: dropped.
    bad_ns = ex.EPOCH_NS + round(0.05e9)
    fixes.append((bad_ns, g["sensor_msgs/msg/NavSatFix"](
        header=_header(ts, bad_ns, "gps"), status=g["sensor_msgs/msg/NavSatStatus"](status=-1, service=1),
        latitude=0.0, longitude=0.0, altitude=0.0, position_covariance=np.zeros(9),
        position_covariance_type=0)))
    fixes.sort(key=lambda item: item[0])
    mission, bag = ex.write_example(tmp_path / "ref")
    reference = _analyse(bag, mission)[1]
    m = load_mission(mission)
    gps_bag = _write(tmp_path / "gps", {"/leader/fix": ("sensor_msgs/msg/NavSatFix", fixes),
                                        "/leader/depth": ("std_msgs/msg/Float64", depth)})
    read, origin = read_bag_tracks(gps_bag, {"leader": "/leader/fix"}, {"leader": "/leader/depth"})
    assert origin == bags.Origin(pytest.approx(lat0), pytest.approx(lon0), pytest.approx(0.0))
    assert np.allclose(read["leader"].values["z"], 5.0)
    assert np.allclose(read["leader"].values["psi"], 0.0, atol=1e-6)  # course over ground: north
    ref_read, _ = read_bag_tracks(bag, {"f1": ex.TOPICS["f1"], "f2": ex.TOPICS["f2"]})
    run, aligned, t0 = bag_run(gps_bag, m, {**read, **ref_read})
    got = bag_metrics(run, m, {**read, **ref_read}, aligned, t0, origin)
    for fid in ("f1", "f2"):
        for key in ("rms_position_error_m", "rms_range_error_m", "rms_bearing_error_rad"):
            assert got["followers"][fid][key] == pytest.approx(reference["followers"][fid][key], abs=1e-5)
    # Given an origin 10 m south of the first fix, every north coordinate is 10 m larger.
    south = pymap3d.ned2geodetic(-10.0, 0.0, 0.0, lat0, lon0, 0.0)
    shifted, _ = read_bag_tracks(gps_bag, {"leader": "/leader/fix"},
                                  origin=bags.Origin(float(south[0]), float(south[1]), 0.0))
    assert np.allclose(shifted["leader"].values["x"] - read["leader"].values["x"], 10.0, atol=1e-4)


def test_navsatfix_without_altitude_is_placed_horizontally(tmp_path: Path) -> None:
    """sensor_msgs/NavSatFix: altitude is NaN when the receiver has none (a fix at the surface often
    has none). Its north and east still follow from latitude and longitude, as with altitude 0."""
    import pymap3d

    ts = _typestore()
    g = ts.types
    lat0, lon0 = 43.0, 5.0
    t = np.arange(0.0, 20.0, 1.0)
    lat, lon, _ = pymap3d.ned2geodetic(1.5 * t, 0.5 * t, np.zeros_like(t), lat0, lon0, 0.0)

    def fixes(altitude: float) -> bags.TopicMessages:
        payloads = [ts.serialize_cdr(g["sensor_msgs/msg/NavSatFix"](
            header=_header(ts, ex.EPOCH_NS + round(ti * 1e9), "gps"),
            status=g["sensor_msgs/msg/NavSatStatus"](status=0, service=1), latitude=float(la),
            longitude=float(lo), altitude=altitude, position_covariance=np.zeros(9),
            position_covariance_type=0), bags.NAVSATFIX) for ti, la, lo in zip(t, lat, lon, strict=True)]
        log_ns = ex.EPOCH_NS + np.round(t * 1e9).astype(np.int64)
        return bags.TopicMessages("/leader/fix", bags.NAVSATFIX, log_ns, payloads)

    with_altitude, without = fixes(0.0), fixes(math.nan)
    reference = bags.track_from_messages(with_altitude, origin=bags.first_fix([with_altitude]))
    origin = bags.first_fix([without])
    assert origin is not None and math.isfinite(origin.alt)
    for given in (origin, bags.Origin(lat0, lon0, 0.0)):
        track = bags.track_from_messages(without, origin=given)
        for k in ("x", "y", "psi"):
            assert np.allclose(track.values[k], reference.values[k], atol=1e-6), k


def test_a_zero_stamp_is_simulation_time_0_or_a_missing_stamp_as_the_topic_is_stamped() -> None:
    """`ros2 bag record` of the live topics (or of a simulator's) logs at wall-clock time messages
    stamped in simulation time, which starts at 0: there the first stamp is 0 and still a stamp. In a
    topic stamped by the wall clock a zero stamp is a missing one, timed by its log time, as is every
    message of a topic with no stamp at all."""
    ts = _typestore()
    g = ts.types
    t = np.arange(0.0, 2.05, 0.1)
    sim_stamps = np.round(t * 1e9).astype(np.int64)
    log_ns = ex.EPOCH_NS + sim_stamps + 50_000_000  # received 50 ms later, by the wall clock

    def poses(stamps: np.ndarray) -> bags.TopicMessages:
        level = g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
        payloads = [ts.serialize_cdr(g["geometry_msgs/msg/PoseStamped"](
            header=_header(ts, int(ns)),
            pose=g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=0.0, y=float(ti), z=0.0),
                                             orientation=level)),
            bags.POSE_STAMPED) for ti, ns in zip(t, stamps, strict=True)]
        return bags.TopicMessages("/auv/pose", bags.POSE_STAMPED, log_ns, payloads)

    track = bags.track_from_messages(poses(sim_stamps))
    assert np.array_equal(track.t_ns, sim_stamps)
    assert np.allclose(track.values["x"], t)  # north = ENU y
    unstamped = bags.track_from_messages(poses(np.zeros_like(sim_stamps)))
    assert np.array_equal(unstamped.t_ns, log_ns)
    wall_stamps = log_ns - 20_000_000  # stamped by a driver 20 ms before the recorder logged them
    wall_stamps[[0, 7]] = 0  # two it did not stamp
    wall = bags.track_from_messages(poses(wall_stamps))
    expected = np.where(wall_stamps != 0, wall_stamps, log_ns)
    assert np.array_equal(wall.t_ns, expected)
    assert np.allclose(wall.values["x"], t)


def test_a_quaternion_off_unit_length_gives_its_heading_and_a_zero_one_is_refused() -> None:
    """A driver's quaternion a few percent long is read as its direction (a heading of 45 degrees came
    out 45.8 from a 1 % long one); one left at zero has no orientation and the topic is refused."""
    ts = _typestore()
    g = ts.types
    t = np.arange(0.0, 2.05, 0.1)
    stamps = np.round(t * 1e9).astype(np.int64)

    def poses(scale: float) -> bags.TopicMessages:
        yaw = math.pi / 4  # ENU: north-east, a NED heading of 45 degrees
        q = g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=scale * math.sin(yaw / 2),
                                              w=scale * math.cos(yaw / 2))
        payloads = [ts.serialize_cdr(g["geometry_msgs/msg/PoseStamped"](
            header=_header(ts, int(ns)),
            pose=g["geometry_msgs/msg/Pose"](
                position=g["geometry_msgs/msg/Point"](x=float(ti), y=float(ti), z=0.0), orientation=q)),
            bags.POSE_STAMPED) for ti, ns in zip(t, stamps, strict=True)]
        return bags.TopicMessages("/auv/pose", bags.POSE_STAMPED, stamps, payloads)

    for scale in (1.0, 1.01, 0.9):
        track = bags.track_from_messages(poses(scale))
        assert np.allclose(track.values["psi"], math.pi / 4, atol=1e-12), scale
    with pytest.raises(bags.BagError, match=r"^/auv/pose: 21 message\(s\) have an orientation that is not a "
                       r"rotation \(the first at t = 0 s: quaternion \(0, 0, 0, 0\)\)"):
        bags.track_from_messages(poses(0.0))


def test_fast_decoding_equals_rosbags_deserializer(tmp_path: Path) -> None:
    """The vectorised CDR reader and rosbags' own deserializer agree, for frame ids of every length
    modulo the alignments (0..9 characters) and every type."""
    ts = _typestore()
    g = ts.types
    rng = np.random.default_rng(3)
    topics: dict[str, tuple[str, list]] = {}
    msgs: dict[str, list] = {k: [] for k in ("odom", "pose", "cov", "fix", "f64", "f32")}
    for i in range(40):
        ns = 1_000_000_000 * i + int(rng.integers(0, 10**9))
        frame, child = "m" * (i % 10), "b" * ((i * 7) % 10)
        v = rng.normal(size=20)
        point = g["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2])
        quaternion = g["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6])
        pose = g["geometry_msgs/msg/Pose"](position=point, orientation=quaternion)
        vec = g["geometry_msgs/msg/Vector3"]
        twist = g["geometry_msgs/msg/Twist"](linear=vec(x=v[7], y=v[8], z=v[9]),
                                             angular=vec(x=v[10], y=v[11], z=v[12]))
        cov = rng.normal(size=36)
        msgs["odom"].append((ns, g["nav_msgs/msg/Odometry"](
            header=_header(ts, ns, frame), child_frame_id=child,
            pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=g["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov))))
        msgs["pose"].append((ns, g["geometry_msgs/msg/PoseStamped"](header=_header(ts, ns, frame),
                                                                     pose=pose)))
        msgs["cov"].append((ns, g["geometry_msgs/msg/PoseWithCovarianceStamped"](
            header=_header(ts, ns, frame), pose=g["geometry_msgs/msg/PoseWithCovariance"](pose=pose,
                                                                                        covariance=cov))))
        msgs["fix"].append((ns, g["sensor_msgs/msg/NavSatFix"](
            header=_header(ts, ns, frame), status=g["sensor_msgs/msg/NavSatStatus"](status=i % 3 - 1,
                                                                                   service=i),
            latitude=v[13], longitude=v[14], altitude=v[15], position_covariance=cov[:9],
            position_covariance_type=i % 4)))
        msgs["f64"].append((ns, g["std_msgs/msg/Float64"](data=v[16])))
        msgs["f32"].append((ns, g["std_msgs/msg/Float32"](data=float(np.float32(v[17])))))
    types = {"odom": bags.ODOMETRY, "pose": bags.POSE_STAMPED, "cov": bags.POSE_COV_STAMPED,
             "fix": bags.NAVSATFIX, "f64": bags.FLOAT64, "f32": bags.FLOAT32}
    for key, msgtype in types.items():
        topics[f"/{key}"] = (msgtype, msgs[key])
    bag = _write(tmp_path / "all", topics)
    raw = bags.read_topics(bag, list(topics))
    for topic, m in raw.items():
        fast = bags.decode_fields(m)
        reference = bags._decode_generic(m)
        assert sorted(fast) == sorted(reference), topic
        for k in reference:
            assert np.array_equal(fast[k], reference[k]), (topic, k)


def test_align_is_exact_on_linear_motion_and_drops_gap_ticks() -> None:
    t = np.array([0.03, 0.31, 0.52, 0.9, 4.0, 4.17])
    values = {name: np.full(len(t), np.nan) for name in bags.TRACK_FIELDS}
    values["x"] = 2.0 * t + 1.0
    values["psi"] = np.array([3.0, 3.1, -3.1, -3.0, -2.9, -2.8])  # crosses +-pi: unwrapped first
    a = align(t, values, 0.1, limit=2.0)
    assert a.rows["t"].tolist() == pytest.approx([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 4.0, 4.1])
    assert a.rows["x"] == pytest.approx(2.0 * a.rows["t"] + 1.0)
    assert np.all(np.abs(np.diff(a.rows["psi"])) < 0.2)
    assert a.gaps[0].start_s == 0.9 and a.gaps[0].end_s == 4.0 and a.gaps[0].dropped_ticks == 30
    assert np.isnan(a.rows["u"]).all()


def _short_or_bad_bag(tmp_path: Path, kind: str) -> Path:
    ts = _typestore()
    g = ts.types
    if kind == "string":
        text = [(1, g["std_msgs/msg/String"](data="x"))]
        return _write(tmp_path / kind, {"/leader/odom": ("std_msgs/msg/String", text)})
    pose = g["geometry_msgs/msg/Pose"](position=g["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                       orientation=g["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0,
                                                                                     w=1.0))
    msgs = [(ns, g["geometry_msgs/msg/PoseStamped"](header=_header(ts, ns), pose=pose))
            for ns in range(10**9, 10**9 + 900_000_000, 100_000_000)]
    return _write(tmp_path / kind, {"/leader/odom": ("geometry_msgs/msg/PoseStamped", msgs)}, "sqlite3")


@pytest.mark.parametrize(("kind", "words"), [
    ("missing", ["/leader/odom", "no topic"]),
    ("string", ["/leader/odom", "std_msgs/msg/String"]),
    ("short", ["/leader/odom", "spans 0.8 s", "at least 1 s"]),
])
def test_bad_bags_are_one_line_exit_2(example: dict, tmp_path: Path, capsys: pytest.CaptureFixture, kind: str,
                                      words: list[str]) -> None:
    _, field_bag = example["mcap-file"]
    mission = tmp_path / "bare.yaml"  # the mission without vehicles[].track: only --track names topics
    mission.write_text(re.sub(r", track: /\S+\}", "}", ex.MISSION))
    assert "track:" not in mission.read_text()
    bag = field_bag if kind == "missing" else _short_or_bad_bag(tmp_path, kind)
    argv = ["analyze", str(bag), "--mission", str(mission), "--track", "leader=/leader/odom"]
    if kind == "missing":
        argv[-1] = "leader=/leader/odom_typo"
        words = ["/leader/odom_typo", "no topic"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err


def test_bag_options_on_our_own_log_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from auvform.recording.run_log import RunLogWriter, VehicleInfo

    log = tmp_path / "run.mcap"
    with RunLogWriter(log, [VehicleInfo("leader", 0, "leader", "Unicycle")], metadata={"mission_name": "m"}):
        pass
    assert not bags.is_ros2_bag(log)
    assert main(["analyze", str(log), "--track", "leader=/leader/odom"]) == 2
    assert "not a ROS 2 bag" in capsys.readouterr().err


def test_mission_track_must_be_a_topic(tmp_path: Path) -> None:
    from auvform.errors import ConfigError

    bad = tmp_path / "m.yaml"
    bad.write_text(ex.MISSION.replace("track: /f1/pose", "track: f1 pose"))
    with pytest.raises(ConfigError, match=r"vehicles\[f1\]\.track"):
        load_mission(bad)


def test_a_depth_topic_of_another_type_is_one_line(example: dict, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    ts = _typestore()
    g = ts.types
    mission, field_bag = example["mcap-folder"]
    raw = bags.read_topics(field_bag, ["/leader/odom"])["/leader/odom"]
    odom = [(int(t), ts.deserialize_cdr(p, raw.msgtype))
            for t, p in zip(raw.log_ns, raw.payloads, strict=True)]
    text = [(1, g["std_msgs/msg/String"](data="x"))]
    bag = _write(tmp_path / "b", {"/leader/odom": (raw.msgtype, odom),
                                  "/leader/depth": ("std_msgs/msg/String", text)})
    argv = ["analyze", str(bag), "--mission", str(mission), "--track", "leader=/leader/odom", "--track",
            "f1=/leader/odom", "--track", "f2=/leader/odom", "--depth", "leader=/leader/depth"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("auvsim analyze: error: /leader/depth: cannot read type std_msgs/msg/String as a depth "
                   f"(one of {', '.join(bags.DEPTH_TYPES)})")


def test_a_replayed_bag_track_that_cannot_be_read_names_the_track_field(example: dict,
                                                                        tmp_path: Path) -> None:
    from auvform.analysis.replay import check_replays
    from auvform.errors import ConfigError

    # The bag reads, so its `log` is right; what is wrong is the topic the mission gave as `track`.
    _, field_bag = example["mcap-file"]
    mission = Path(__file__).parents[2] / "mission" / "formation_change.yaml"
    for bag, topic, why in ((field_bag, "/leader/odom_typo", "no topic /leader/odom_typo in the bag"),
                            (_short_or_bad_bag(tmp_path, "short"), "/leader/odom", "the track spans 0.8 s"),
                            (_short_or_bad_bag(tmp_path, "string"), "/leader/odom", "std_msgs/msg/String")):
        override = f"vehicles.leader.replay={{log: {bag}, track: {topic}}}"
        with pytest.raises(ConfigError, match=rf"vehicles\[leader\]\.replay\.track: .*{why}"):
            check_replays(load_mission(mission, [override]))
    not_a_bag = tmp_path / "notes.mcap"
    not_a_bag.write_text("not a bag")
    with pytest.raises(ConfigError, match=r"vehicles\[leader\]\.replay\.log: "):
        override = f"vehicles.leader.replay={{log: {not_a_bag}, track: /leader/odom}}"
        check_replays(load_mission(mission, [override]))
