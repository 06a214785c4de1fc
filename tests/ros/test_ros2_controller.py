"""A ROS 2 formation controller: a pursuit node written here (tests/ros/nodes), knowing only the ROS 2
interface, flies a REMUS 100 follower (our FMU, our modem, delayed and lossy poses over TDMA) behind a
REMUS 100 leader and converges; what it was told is what the modem delivered; killed, the follower
is dropped."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from auvform.analysis.metrics import formation_errors
from auvform.messages import ModemEventKind

NODE = Path(__file__).parent / "nodes" / "pursuit_controller.py"

MISSION = """
name: ros2-controller
seed: 5
timing: {{duration_s: {duration}, control_dt_s: 0.1, mode: realtime, rtf: {rtf}}}
channel: {{preset: micromodem_psk, tdma: {{slot_s: 1.0, guard_s: 0.05}}, loss: {{model: bernoulli, p: 0.1}}}}
vehicles:
  - id: leader
    role: leader
    model: Remus100
    guidance: los
    initial: {{x: 0, y: 0, z: 10, psi: 0, u: 1.5}}
  - id: f1
    role: follower
    model: Remus100
    leader: leader
    initial: {{x: -4, y: 6, z: 10, psi: 0, u: 1.5}}
    formation: {{l_d: 10, alpha_d: pi/2}}
    controller: {{kind: ros2, namespace: team/f1}}
leader_trajectory: {{type: line, start: [0, 0], heading: 0, speed: 1.5, depth: 10}}
"""


def _start_node(*heard: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(NODE), "/team/f1", "0.5", "2.4", "0.09", *heard],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def test_a_pursuit_node_flies_a_remus_follower_and_converges(tmp_path: Path, ros_domain, mission_file,
                                                             fly_with_node, processes_with) -> None:
    mission = mission_file(MISSION.format(duration=150, rtf=5))
    heard = tmp_path / "heard.txt"  # what the node was told: it writes it when stopped
    run = fly_with_node(mission, _start_node(str(heard)), tmp_path / "run", timeout=300)
    truth = run.truth["f1"]
    errors = formation_errors(truth, run.schedule().segments("f1"), run.truth)
    t, err = errors.t, errors.position
    assert np.nanmax(err[t < 2.0]) > 4.0
    late = err[t > 100.0]
    assert len(late) > 400 and np.nanmedian(late) < 1.5, f"still {np.nanmedian(late):.2f} m off at the end"
    # The node took over from the hold: the controller rows say it tracked from some tick on.
    assert (run.controller["f1"]["mode"] == 2).mean() > 0.8
    # It was told exactly the leader poses the modem delivered (TDMA, 1 s slots: one frame in 2 s, 10 %
    # of them lost), stamped with their times of transmission.
    events = run.modem_events()
    delivered = events[(events["kind"] == ModemEventKind.DELIVERY) & (events["receiver"] == run.address("f1"))
                       & (events["sender"] == run.address("leader"))]
    told = sorted(int(line) for line in heard.read_text().split())
    assert 40 < len(told) < 80
    assert told == sorted(np.rint(delivered["t_tx"] * 1e9).astype(np.int64).tolist())
    assert processes_with(str(mission)) == []


def test_killing_the_controller_node_drops_the_follower(mission_file, kill_node_mid_run,
                                                        processes_with) -> None:
    mission = mission_file(MISSION.format(duration=30, rtf=4))
    err = kill_node_mid_run(mission, _start_node, "/team/f1/cmd", "f1")
    assert "no references on /team/f1/cmd for 2 s: the formation controller is gone" in err
    assert processes_with(str(mission)) == []
