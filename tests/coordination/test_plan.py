"""Inflection points become formation commands at the right tick; losses trigger fallbacks."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from auvform.config.loader import load_mission, mission_from_data
from auvform.coordination.lockstep import LockstepCoordinator
from auvform.coordination.plan import MissionPlan
from auvform.messages import WindowReport

ROOT = Path(__file__).parents[2]


def _mission(*overrides: str):
    return load_mission(ROOT / "mission" / "formation_change.yaml", overrides)


def test_initial_commands_hold_the_mission_formation() -> None:
    cmds = MissionPlan(_mission()).initial_commands()
    assert [c.follower for c in cmds] == ["f1", "f2", "f3"]
    assert cmds[0].l_d == 4 and cmds[0].alpha_d == pytest.approx(math.pi / 2) and cmds[0].t == 0


def test_time_trigger_fires_once_at_its_tick() -> None:
    plan = MissionPlan(_mission())
    assert plan.next_time_trigger_tick(0) == 1000
    assert plan.due(999, None) == []
    cmds = plan.due(1000, None)
    assert {c.follower for c in cmds} == {"f1", "f2", "f3"}
    assert all(c.alpha_d == pytest.approx(math.pi) and c.leader == "leader" for c in cmds)
    assert sorted(c.l_d for c in cmds) == [4, 8, 12]
    assert plan.due(1001, None) == []


def test_place_trigger_fires_when_the_leader_is_near() -> None:
    m = mission_from_data(
        __import__("yaml").safe_load((ROOT / "mission" / "formation_change.yaml").read_text()),
        ["inflection_points.0.at={x: 50, y: 0, radius: 2}"],
    )
    plan = MissionPlan(m)
    assert plan.due(10, (40.0, 0.0)) == []
    assert len(plan.due(11, (48.5, 0.5))) == 3


def test_fallback_leader_on_loss() -> None:
    m = _mission("vehicles.f3.fallback_leader=f1")
    plan = MissionPlan(m)
    assert plan.on_vehicle_lost("f2", 5.0) == []
    cmds = plan.on_vehicle_lost("leader", 5.0)
    assert [(c.follower, c.leader) for c in cmds] == [("f3", "f1")]


def _report(vid: str, window: int, tick: int, sent: int, x: float = 0.0) -> WindowReport:
    return WindowReport(window=window, vehicle=vid, tick=tick, frames_sent=sent, x=x, y=0, z=0, psi=0)


def test_windows_are_cut_at_triggers_and_capped() -> None:
    coord = LockstepCoordinator(_mission())
    g = coord.first_grant()
    assert coord.frame_sync  # a perfect channel: every vehicle sends every tick, so receivers know
    assert (g.tick_start, g.tick_end) == (0, 200) and len(g.commands) == 3  # max_window_s = 20 s
    while g.tick_end < 1000:
        g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 0) for v in coord.active})
        assert g.commands == []
    assert g.tick_end == 1000
    g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 0) for v in coord.active})
    assert g.tick_start == 1000 and len(g.commands) == 3


def test_a_pending_place_trigger_shortens_windows_until_it_fires() -> None:
    coord = LockstepCoordinator(_mission(
        "inflection_points=[{at: {x: 30, y: 0, radius: 5}, shape: column, spacing: 4}]"))
    g = coord.first_grant()
    assert coord.plan.place_triggers_pending
    assert g.tick_end - g.tick_start == 50  # place_check_s = 5 s
    g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 0, x=29.0) for v in coord.active})
    assert len(g.commands) == 3 and not coord.plan.place_triggers_pending
    g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 0, x=40.0) for v in coord.active})
    assert g.tick_end - g.tick_start == 200  # max_window_s again


def test_without_a_predictable_schedule_windows_are_the_lookahead() -> None:
    # No TDMA and frames longer than a tick: when a modem sends depends on its own past, so the
    # coordinator falls back to one-tick windows.
    coord = LockstepCoordinator(_mission("channel.bit_rate=1000", "channel.sound_speed=1500"))
    assert not coord.frame_sync
    g = coord.first_grant()
    assert (g.tick_start, g.tick_end) == (0, 1)


def test_acoustic_windows_are_long_and_never_cross_a_trigger() -> None:
    coord = LockstepCoordinator(load_mission(ROOT / "mission" / "formation_change_acoustic.yaml"))
    g = coord.first_grant()
    lengths = []
    while not g.stop:
        assert not (g.tick_start < 1500 < g.tick_end)
        lengths.append(g.tick_end - g.tick_start)
        g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 0) for v in coord.active})
    assert sum(lengths) == 4500
    assert sum(lengths) / len(lengths) >= 5  # about half a second or more on average
    assert g.tick_start == 4500


def test_dropped_agent_leaves_the_barrier_and_is_announced() -> None:
    coord = LockstepCoordinator(_mission("vehicles.f3.fallback_leader=f1"))
    g = coord.first_grant()
    cmds = coord.drop("leader")
    assert [c.follower for c in cmds] == ["f3"]
    g = coord.next_grant(g, {v: _report(v, g.window, g.tick_end, 1) for v in coord.active})
    assert "leader" not in coord.active and g.dropped == ["leader"]
    assert any(c.follower == "f3" and c.leader == "f1" for c in g.commands)


def test_a_shape_after_the_leader_is_lost_keeps_the_fallback_leader() -> None:
    plan = MissionPlan(_mission("vehicles.f3.fallback_leader=f1"))
    plan.on_vehicle_lost("leader", 50.0)
    cmds = plan.due(1000, None)  # the column of t = 100 s
    f3 = next(c for c in cmds if c.follower == "f3")
    assert f3.leader == "f1" and f3.alpha_d == pytest.approx(math.pi)


def test_with_frame_sync_agents_may_run_a_window_apart() -> None:
    coord = LockstepCoordinator(_mission())
    g0 = coord.first_grant()
    assert coord.reports_needed(g0) == {}  # window 1 needs no report: agents run a window apart
    g1 = coord.next_grant(g0, {})
    assert coord.reports_needed(g1) == {v: 0 for v in coord.active}  # everyone's window 0
    while g1.tick_end < coord.n_ticks:
        g1 = coord.next_grant(g1, {})
    assert coord.reports_needed(g1) == {v: g1.window for v in coord.active}  # the end waits for all


def test_a_pending_place_trigger_waits_for_the_leaders_report_of_the_window() -> None:
    coord = LockstepCoordinator(_mission("inflection_points.0.at={x: 30, y: 0, radius: 2}"))
    g = coord.first_grant()
    assert coord.reports_needed(g) == {"leader": 0}
    g = coord.next_grant(g, {"leader": _report("leader", 0, g.tick_end, 0, x=30.5)})
    assert [c.label for c in g.commands] == ["column"] * 3  # fired on the leader's position
    g = coord.next_grant(g, {})
    assert coord.reports_needed(g) == {v: g.window - 1 for v in coord.active}  # none pending now


def test_without_frame_sync_every_window_is_a_barrier() -> None:
    coord = LockstepCoordinator(_mission("channel.bit_rate=1000", "channel.sound_speed=1500"))
    g = coord.first_grant()
    assert coord.reports_needed(g) == {v: 0 for v in coord.active}
