"""Metrics on synthetic run logs with known answers (written, loaded, analysed end to end)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvform.analysis.load import load_run
from auvform.analysis.metrics import (
    METRIC_KEYS,
    age_of_information,
    control_effort,
    overshoot,
    run_metrics,
    settling_time,
)
from auvform.geometry import slot_position
from auvform.messages import DropReason, FormationCommand, ModemEventKind

TX, DELIVERY, DROP = ModemEventKind.TX, ModemEventKind.DELIVERY, ModemEventKind.DROP


def _metrics(path, band_m=None):
    return run_metrics(load_run(path), band_m)


def test_follower_held_one_metre_off_its_slot_has_rms_and_max_of_one(write_run, synth):
    t = synth.ticks(120.0)
    leader = synth.circling_leader(t)
    beta = 0.3 * t  # the offset's direction turns; its length stays 1 m
    f1 = synth.follower_at(leader, 4.0, math.pi / 2, np.cos(beta), np.sin(beta))
    path = write_run({"L": leader, "f1": f1}, [FormationCommand(0.0, "f1", 4.0, math.pi / 2)])
    m = _metrics(path)["followers"]["f1"]
    assert m["rms_position_error_m"] == pytest.approx(1.0, abs=1e-9)
    assert m["max_position_error_m"] == pytest.approx(1.0, abs=1e-9)
    assert m["final_position_error_m"] == pytest.approx(1.0, abs=1e-9)
    assert m["settling_time_s"] is None  # 1 m is outside the 0.2 m band until the end
    assert m["settling_band_m"] == pytest.approx(0.2)
    assert set(m) == {*METRIC_KEYS, "frames_in_flight", "settling_band_m", "phases",
                      "believed_rms_position_error_m"}


def test_exponential_convergence_settles_at_the_analytic_time(write_run, synth):
    t = synth.ticks(80.0)
    leader = synth.circling_leader(t)
    e0, tau, l_d = 2.0, 10.0, 4.0
    e = e0 * np.exp(-t / tau)
    f1 = synth.follower_at(leader, l_d, math.pi / 2, e * np.cos(0.7), e * np.sin(0.7))
    path = write_run({"L": leader, "f1": f1}, [FormationCommand(0.0, "f1", l_d, math.pi / 2)])
    m = _metrics(path)["followers"]["f1"]
    analytic = tau * math.log(e0 / (0.05 * l_d))
    assert m["settling_time_s"] is not None
    assert abs(m["settling_time_s"] - analytic) <= synth.dt + 1e-9
    assert m["settling_time_s"] >= analytic - 1e-9  # the first sample inside the band, not before
    # A fixed band of 0.5 m settles earlier, where e0 exp(-t/tau) = 0.5.
    m_band = _metrics(path, band_m=0.5)["followers"]["f1"]
    assert abs(m_band["settling_time_s"] - tau * math.log(e0 / 0.5)) <= synth.dt + 1e-9
    assert m_band["settling_band_m"] == 0.5


def test_range_and_bearing_errors_of_a_known_geometry(write_run, synth):
    t = synth.ticks(10.0)
    psi_l, l_d, alpha_d = 0.3, 5.0, math.pi / 2
    leader = synth.truth(t, 0.0, 0.0, 5.0, psi_l)
    angle = psi_l + alpha_d + 0.1  # 0.1 rad off the formation bearing, 6 m instead of 5
    f1 = synth.truth(t, 6.0 * math.cos(angle), 6.0 * math.sin(angle), 5.0, psi_l)
    path = write_run({"L": leader, "f1": f1}, [FormationCommand(0.0, "f1", l_d, alpha_d)])
    m = _metrics(path)["followers"]["f1"]
    assert m["rms_range_error_m"] == pytest.approx(1.0, abs=1e-12)
    assert m["rms_bearing_error_rad"] == pytest.approx(0.1, abs=1e-12)
    assert m["rms_position_error_m"] == pytest.approx(math.sqrt(36 + 25 - 60 * math.cos(0.1)), abs=1e-12)
    assert m["min_separation_m"] == pytest.approx(6.0, abs=1e-12)
    assert m["overshoot_m"] == 0.0  # always too far: it never crosses its formation distance


def test_bearing_error_wraps_across_pi(write_run, synth):
    t = synth.ticks(5.0)
    leader = synth.truth(t, 0.0, 0.0, 0.0, 0.0)
    angle = math.pi - 0.05  # formation bearing is -pi + 0.05: the difference is 0.1 rad, not 2 pi - 0.1
    f1 = synth.truth(t, 3.0 * math.cos(angle), 3.0 * math.sin(angle))
    path = write_run({"L": leader, "f1": f1}, [FormationCommand(0.0, "f1", 3.0, -math.pi + 0.05)])
    assert _metrics(path)["followers"]["f1"]["rms_bearing_error_rad"] == pytest.approx(0.1, abs=1e-9)


def test_packet_delivery_ratio_from_a_known_event_list(write_run, synth):
    t = synth.ticks(100.0)
    leader = synth.truth(t, t, 0.0)
    f1 = synth.follower_at(leader, 2.0, math.pi / 2)
    f2 = synth.follower_at(leader, 2.0, -math.pi / 2)
    tx, f1_events, f2_events = [], [], []
    for seq in range(10):
        t_tx = 8.0 * seq
        tx.append((t_tx, TX, 0, 0, -1, seq, t_tx))
        if seq in (2, 5):
            f1_events.append((t_tx + 0.5, DROP, DropReason.LOSS, 0, 1, seq, t_tx))
        elif seq == 7:
            f1_events.append((t_tx + 0.5, DROP, DropReason.COLLISION, 0, 1, seq, t_tx))
        else:
            f1_events.append((t_tx + 0.5, DELIVERY, 0, 0, 1, seq, t_tx))
        f2_events.append((t_tx + 0.5, DELIVERY, 0, 0, 2, seq, t_tx))
    # Frames of f2 heard by f1 are not from f1's leader: they do not count for f1.
    tx.append((3.0, TX, 0, 2, -1, 0, 3.0))
    f1_events.append((3.4, DELIVERY, 0, 2, 1, 0, 3.0))
    commands = [FormationCommand(0.0, "f1", 2.0, math.pi / 2), FormationCommand(0.0, "f2", 2.0, -math.pi / 2)]
    modem = {vid: synth.modem_events(ev) for vid, ev in (("L", tx), ("f1", f1_events), ("f2", f2_events))}
    path = write_run({"L": leader, "f1": f1, "f2": f2}, commands, modem=modem)
    m = _metrics(path)
    assert m["followers"]["f1"]["packet_delivery_ratio"] == pytest.approx(0.7)
    assert m["followers"]["f2"]["packet_delivery_ratio"] == pytest.approx(1.0)
    assert m["packet_delivery_ratio"] == pytest.approx(17 / 20)
    assert m["drops_by_reason"] == {"collision": 1, "loss": 2}
    assert m["frames"] == {"transmitted": 11, "delivered": 18, "dropped": 3, "in_flight": 0}


def test_age_of_information_of_a_saw_tooth(write_run, synth):
    period, latency = 4.0, 1.5
    t = synth.ticks(41.5)
    leader = synth.truth(t, t, 0.0)
    f1 = synth.follower_at(leader, 2.0, math.pi / 2)
    tx, rx = [], []
    for seq in range(10):
        t_tx = period * seq
        tx.append((t_tx, TX, 0, 0, -1, seq, t_tx))
        rx.append((t_tx + latency, DELIVERY, 0, 0, 1, seq, t_tx))
    path = write_run({"L": leader, "f1": f1}, [FormationCommand(0.0, "f1", 2.0, math.pi / 2)],
                     modem={"L": synth.modem_events(tx), "f1": synth.modem_events(rx)})
    # From the first delivery on the age climbs from `latency` to `latency + period`, ten times.
    m = _metrics(path)["followers"]["f1"]
    assert m["mean_age_of_information_s"] == pytest.approx(latency + period / 2, abs=1e-9)


def test_age_of_information_ignores_an_older_frame_delivered_late():
    # Frame 1 (sent at 4) arrives at 5; frame 0 (sent at 0) arrives late at 6: the age stays based on 4.
    integral, covered = age_of_information(np.array([5.0, 6.0]), np.array([4.0, 0.0]), 5.0, 9.0)
    assert covered == 4.0
    assert integral == pytest.approx(((9 - 4) ** 2 - (5 - 4) ** 2) / 2)


def test_phases_split_at_formation_commands(write_run, synth):
    t = synth.ticks(60.0)
    leader = synth.circling_leader(t)
    # f1: l_d 3 until t=20, then 5; 1 m, 2 m, 0.5 m off its slot in the three phases.
    offset = np.where(t < 20.0 - 1e-9, 1.0, np.where(t < 35.0 - 1e-9, 2.0, 0.5))
    l_d = np.where(t < 20.0 - 1e-9, 3.0, 5.0)
    sx, sy, _ = slot_position(leader["x"], leader["y"], leader["z"], leader["psi"], l_d, math.pi / 2, 0.0)
    f1 = synth.truth(t, sx + offset, sy, 5.0, leader["psi"])
    f2 = synth.follower_at(leader, 3.0, -math.pi / 2)
    commands = [FormationCommand(0.0, "f1", 3.0, math.pi / 2), FormationCommand(0.0, "f2", 3.0, -math.pi / 2),
                FormationCommand(20.0, "f1", 5.0, math.pi / 2, label="wider"),
                FormationCommand(35.0, "f2", 3.0, -math.pi / 2, leader="f1")]
    path = write_run({"L": leader, "f1": f1, "f2": f2}, commands)
    m = _metrics(path)
    assert m["inflection_points_s"] == [20.0, 35.0]
    phases = m["followers"]["f1"]["phases"]
    assert [(p["start_s"], p["end_s"]) for p in phases] == [(0.0, 20.0), (20.0, 35.0), (35.0, 60.0)]
    assert [p["rms_position_error_m"] for p in phases] == pytest.approx([1.0, 2.0, 0.5], abs=1e-9)
    assert [p["l_d"] for p in phases] == [3.0, 5.0, 5.0]
    assert [p["settling_band_m"] for p in phases] == pytest.approx([0.15, 0.25, 0.25])
    assert phases[1]["label"] == "wider"
    assert [set(p) >= set(METRIC_KEYS) for p in phases] == [True, True, True]
    # f2 follows f1 from t=35 on: its slot is then 3 m to port of f1, where it is not.
    f2_phases = m["followers"]["f2"]["phases"]
    assert [p["leader"] for p in f2_phases] == ["L", "L", "f1"]
    assert f2_phases[0]["rms_position_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert f2_phases[2]["rms_position_error_m"] > 1.0


def test_overshoot_and_control_effort_and_settling_edge_cases():
    assert overshoot(np.array([2.0, 1.0, -0.5, -0.2, 0.0])) == 0.5
    assert overshoot(np.array([-1.0, 0.3, 0.0])) == pytest.approx(0.3)
    assert overshoot(np.array([0.0, 1.0])) == 0.0
    t = np.arange(101) * 0.1
    assert control_effort(t, np.full(101, 1.0), np.full(101, 0.1)) == pytest.approx(0.01 * 10.0)
    assert control_effort(t, 0.2 * t, np.zeros(101)) == pytest.approx(0.04 * 10.0)
    assert settling_time(t, np.zeros(101), 0.1, 0.0) == 0.0
    assert settling_time(t, np.where(t < 3.05, 1.0, 0.0), 0.1, 0.0) == pytest.approx(3.1)
    assert settling_time(t, np.where(t > 9.95, 1.0, 0.0), 0.1, 0.0) is None


def test_min_separation_is_to_the_nearest_other_vehicle(write_run, synth):
    t = synth.ticks(20.0)
    leader = synth.truth(t, t, 0.0)
    f1 = synth.truth(t, t, 4.0)
    f2 = synth.truth(t, t, np.where(t < 10.0, 9.0, 5.5))  # comes within 1.5 m of f1
    commands = [FormationCommand(0.0, "f1", 4.0, math.pi / 2), FormationCommand(0.0, "f2", 8.0, math.pi / 2)]
    m = _metrics(write_run({"L": leader, "f1": f1, "f2": f2}, commands))["followers"]
    assert m["f1"]["min_separation_m"] == pytest.approx(1.5)
    assert m["f2"]["min_separation_m"] == pytest.approx(1.5)


def test_a_follower_without_formation_commands_gets_nulls_and_a_warning(write_run, synth):
    t = synth.ticks(10.0)
    path = write_run({"L": synth.truth(t, t, 0.0), "f1": synth.truth(t, t, 3.0)})
    m = _metrics(path)
    assert m["followers"]["f1"]["rms_position_error_m"] is None
    assert any("f1: no formation command" in w for w in m["warnings"])
    assert any("no transmissions recorded" in w for w in m["warnings"])
