"""A ROS 2 vehicle in the formation: a kinematic vehicle node written here (tests/ros/nodes), knowing only
the ROS 2 interface, flies as the follower of a REMUS 100 leader and converges to its slot; killed,
it is dropped as a dead agent is."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auvform.analysis.metrics import formation_errors
from auvform.config.loader import load_mission
from auvform.errors import ConfigError

NODE = Path(__file__).parent / "nodes" / "kinematic_vehicle.py"

MISSION = """
name: ros2-vehicle
seed: 3
timing: {{duration_s: {duration}, control_dt_s: 0.1, mode: realtime, rtf: {rtf}}}
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: los
    initial: {{x: 0, y: 0, z: 10, psi: 0, u: 1.5}}
  - id: auv1
    role: follower
    model: {{ros2: auv1, limits: {{u_min: 0.5, u_max: 2.5, r_max: 0.3}}}}
    leader: leader
    initial: {{x: -6, y: 4, z: 10, psi: 0, u: 1.5}}
    formation: {{l_d: 10, alpha_d: pi/2}}
    controller: {{kind: lalpha, kv: 1, kw: 10, horizon_s: 5}}
leader_trajectory: {{type: line, start: [0, 0], heading: 0, speed: 1.5, depth: 10}}
"""


def _start_node(quaternion_scale: float = 1.0) -> subprocess.Popen:
    # At the mission's initial state, in ENU: east 4, north -6, 10 m deep, heading north (yaw pi/2).
    return subprocess.Popen([sys.executable, str(NODE), "/auv1", "4", "-6", "10", str(math.pi / 2), "1.5",
                             str(quaternion_scale)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def test_a_kinematic_ros2_vehicle_follows_a_remus_leader_and_converges(tmp_path: Path, ros_domain,
                                                                       mission_file, fly_with_node,
                                                                       processes_with) -> None:
    mission = mission_file(MISSION.format(duration=90, rtf=5))
    run = fly_with_node(mission, _start_node(), tmp_path / "run", timeout=240)
    truth = run.truth["auv1"]
    assert run.vehicles[run.ids.index("auv1")].model == "ros2:/auv1"
    errors = formation_errors(truth, run.schedule().segments("auv1"), run.truth)
    t, err = errors.t, errors.position
    assert np.nanmax(err[t < 2.0]) > 5.0  # it starts well off its slot
    # In its slot within a few tens of seconds, and there it stays (judged by the median: on a loaded
    # machine a realtime tick is now and then late, and the vehicle's odometry with it).
    assert np.nanmin(err[(t > 10.0) & (t < 40.0)]) < 0.3
    late = err[t > 60.0]
    assert len(late) > 250 and np.nanmedian(late) < 1.0, f"still {np.nanmedian(late):.2f} m off at the end"
    # What the log holds for the vehicle is what its odometry said: it moved at about the leader's speed.
    assert 1.0 < np.median(truth["u"][t > 60.0]) < 2.0
    assert processes_with(str(mission)) == []


def test_killing_the_vehicle_node_drops_the_vehicle(mission_file, kill_node_mid_run, processes_with) -> None:
    mission = mission_file(MISSION.format(duration=30, rtf=4))
    err = kill_node_mid_run(mission, _start_node, "/auv1/cmd", "auv1")
    assert "no odometry on /auv1/odom" in err
    assert processes_with(str(mission)) == []


def test_a_ros2_vehicle_needs_its_limits_and_a_realtime_run(tmp_path: Path, auvsim) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION.format(duration=10, rtf=1).replace(", r_max: 0.3", ""))
    with pytest.raises(ConfigError, match=r"vehicles\[auv1\]\.model\.limits\.r_max: a ROS 2 vehicle needs"):
        load_mission(mission)
    mission.write_text(MISSION.format(duration=10, rtf=1).replace("mode: realtime", "mode: lockstep"))
    res = auvsim("run", str(mission), "--out", str(tmp_path / "run"))
    assert res.returncode == 2
    assert "vehicles[auv1].model.ros2: a ROS 2 node runs in real time: run with --realtime" in res.stderr
    assert "Traceback" not in res.stderr


def test_check_ros2_finds_the_vehicle_and_drives_it_the_right_way(tmp_path: Path, auvsim,
                                                                  ros_domain, stop_node) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION.format(duration=10, rtf=1))
    absent = auvsim("check-ros2", "--mission", str(mission), "--vehicle", "auv1", "--timeout", "2")
    assert absent.returncode == 1
    assert "FAIL odometry: nothing on /auv1/odom within 2 s" in absent.stdout
    assert absent.stdout.splitlines()[-1] == "cannot fly"
    node = _start_node()
    try:
        res = auvsim("check-ros2", "--mission", str(mission), "--vehicle", "auv1", "--probe")
    finally:
        stop_node(node)
    assert res.returncode == 0, res.stdout + res.stderr
    lines = res.stdout.splitlines()
    assert lines[-1] == "can fly"
    assert "OK   frame: map -> auv1/base_link" in lines
    turn = next(line for line in lines if "probe: turn" in line)
    # Half the mission's r_max (0.3 rad/s) for 10 s, to the left: about +1.5 rad.
    assert turn.startswith("OK") and "asked 0.15 rad/s" in turn
    assert 1.2 < float(turn.split("yaw changed ")[1].split(" rad")[0]) < 1.6


def test_check_ros2_fails_a_zero_quaternion_and_warns_of_one_off_unit_length(tmp_path: Path, auvsim,
                                                                            ros_domain, stop_node) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION.format(duration=10, rtf=1))
    lines = {}
    for scale in (0.0, 1.05):
        node = _start_node(scale)
        try:
            res = auvsim("check-ros2", "--mission", str(mission), "--vehicle", "auv1", "--probe")
        finally:
            stop_node(node)
        lines[scale] = res.stdout.splitlines()
        assert res.returncode == (1 if scale == 0.0 else 0), res.stdout + res.stderr
        assert "Traceback" not in res.stderr
    assert any(line.startswith("FAIL values:") and "zero quaternion" in line for line in lines[0.0])
    assert "FAIL probe: not run: the checks above failed" in lines[0.0]
    assert lines[0.0][-1] == "cannot fly"
    warning = next(line for line in lines[1.05] if "values:" in line)
    assert warning.startswith("WARN") and "off unit length (by up to 0.05)" in warning
    turn = next(line for line in lines[1.05] if "probe: turn" in line)
    assert turn.startswith("OK"), turn
    assert lines[1.05][-1] == "can fly"


def test_without_rclpy_a_ros2_vehicle_names_the_field_and_the_extra(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "rclpy" else real(name, *a))
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION.format(duration=10, rtf=1))
    with pytest.raises(ConfigError, match=r"m\.yaml: vehicles\[auv1\]\.model\.ros2: needs ROS 2's rclpy, "
                       r"which is not installed: pip install -e '\.\[ros2\]'"):
        load_mission(mission)
