"""Which lockstep agents hold their window's frames to its end (`FrameHolding`)."""

from __future__ import annotations

from auvform.config.loader import mission_from_data
from auvform.coordination.lockstep import FrameHolding
from auvform.experiments.bench import bench_mission
from auvform.messages import FormationCommand
from auvform.onboard.agent import make_receiver


def _holding(channel: str, vehicle: str, **kw: bool) -> FrameHolding:
    mission = mission_from_data(bench_mission(3, channel, 20))
    receiver = make_receiver(mission, vehicle)
    leader = mission.vehicle(vehicle).leader
    if leader is not None:
        receiver.follow(mission.address(leader))  # as the agent's receiver does
    return FrameHolding(mission, vehicle, receiver, **kw)


def test_without_airtime_only_frames_someone_follows_are_wanted_inside_a_window() -> None:
    assert _holding("perfect", "f1").hold()  # nobody follows f1
    assert _holding("perfect", "leader").hold()  # everyone follows it, but it never waits
    assert not _holding("perfect", "leader", when_not_waiting=False).hold()
    f1 = _holding("perfect", "f1")
    f1.apply([FormationCommand(t=1.0, follower="f2", l_d=3.0, alpha_d=1.0, leader="f1")], [])
    assert not f1.hold()  # f2 now takes f1's frames at every tick
    f1.apply([], ["f2"])
    assert f1.hold()  # and f2 is gone


def test_with_airtime_every_follower_may_take_anyone_s_frames_for_collisions() -> None:
    assert not _holding("tdma4s", "f1").hold()
    assert _holding("tdma4s", "leader").hold()
    assert not _holding("tdma4s", "leader", when_not_waiting=False).hold()
