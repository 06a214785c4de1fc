"""Agents take frames lazily (only what a tick needs), with exactly the result of taking them all:
real FMUs, the in-process medium and the lockstep coordinator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvform.comms.lookahead import SentCounter, frames_sent_before
from auvform.comms.tdma import TdmaSchedule
from auvform.config.loader import load_mission, mission_from_data
from auvform.messages import BatchKind, DropReason
from auvform.onboard import factory
from auvform.onboard.agent import Agent
from auvform.transport.inproc_medium import FrameStore
from auvform.vehicle import FmuVehicle, fmu_path

SHORT = ["timing.duration_s=60", "inflection_points.0.at.t=20", "inflection_points.1.at.t=40"]

# Channels that exercise every way a frame can be lost, plus a leader change mid-run (f2 and f3 then
# follow f1, whose earlier frames were resolved lazily while it was nobody's leader).
CHANNELS = {
    "tdma": ["channel.tdma.slot_s=1.0", "channel.tdma.guard_s=0.2"],
    "crowded": ["channel.tdma.slot_s=0.36", "channel.tdma.guard_s=0.0", "channel.jitter_s=0.5",
                "channel.loss.model=gilbert_elliott", "channel.loss.p=0", "channel.loss.p_good_to_bad=0.1",
                "channel.loss.p_bad_to_good=0.3", "channel.max_range=25"],
}
LEADER_CHANGE = ['inflection_points.1.leaders={"f2": "f1", "f3": "f1"}']


def _same_rows(a: np.ndarray, b: np.ndarray) -> bool:
    return len(a) == len(b) and all(np.array_equal(a[n], b[n], equal_nan=True) for n in a.dtype.names)


@pytest.mark.parametrize("channel", sorted(CHANNELS))
def test_lazy_hearing_gives_the_result_of_hearing_everything(missions_dir: Path, channel: str,
                                                             every_frame_every_tick: type, fly) -> None:
    mission = load_mission(missions_dir / "formation_change_acoustic.yaml",
                           [*SHORT, *CHANNELS[channel], *LEADER_CHANGE])
    lazy, eager = fly(mission), fly(mission, every_frame_every_tick)
    for vid in mission.ids:
        assert lazy[vid][BatchKind.TRUTH].tobytes() == eager[vid][BatchKind.TRUTH].tobytes(), vid
        if BatchKind.CONTROLLER in eager[vid]:
            assert _same_rows(lazy[vid][BatchKind.CONTROLLER], eager[vid][BatchKind.CONTROLLER]), vid
        a, b = lazy[vid][BatchKind.MODEM], eager[vid][BatchKind.MODEM]
        names = list(b.dtype.names)
        assert _same_rows(np.sort(a, order=names), np.sort(b, order=names)), vid
    reasons = {int(r) for vid in mission.ids for r in eager[vid][BatchKind.MODEM]["reason"]}
    if channel == "crowded":  # the comparison covered every kind of loss
        assert {DropReason.COLLISION, DropReason.HALF_DUPLEX, DropReason.BURST,
                DropReason.OUT_OF_RANGE} <= reasons
    # After the change f2 really follows f1: its controller rows name f1's address.
    rows = eager["f2"][BatchKind.CONTROLLER]
    assert set(rows["leader"][rows["t"] > 45].tolist()) == {mission.address("f1")}


class _NothingFrom:
    """A medium that never has frames of some senders (and the in-process store's for the rest)."""

    def __init__(self, store: FrameStore, silent: set[int]) -> None:
        self.store = store
        self.silent = silent
        self.asked: set[int] = set()

    def frames(self, address: int, start: int, stop: int):
        self.asked.add(address)
        return None if address in self.silent else self.store.frames(address, start, stop)


def _agents(raw: dict) -> tuple[list[Agent], list[FmuVehicle]]:
    mission = mission_from_data(raw)
    vehicles = [FmuVehicle(fmu_path(s.model), factory.fmu_parameters(s), instance_name=s.id)
                for s in mission.vehicles]
    return [Agent(mission, s.id, v) for s, v in zip(mission.vehicles, vehicles, strict=True)], vehicles


def _raw(n_followers: int) -> dict:
    from auvform.experiments.bench import bench_mission

    return bench_mission(n_followers, "tdma4s", 30.0)


def test_a_leader_never_waits_for_followers_inside_a_window() -> None:
    agents, vehicles = _agents(_raw(2))
    try:
        leader = agents[0]
        store = FrameStore(3)
        medium = _NothingFrom(store, silent={1, 2})
        assert leader.advance(300, store.sender(leader.address), medium)
        assert leader.tick == 300
        assert medium.asked == set()  # it took nothing: its guidance does not use frames
    finally:
        for v in vehicles:
            v.close()


def test_a_follower_waits_for_its_leader_and_for_the_others_only_when_a_leader_frame_is_due() -> None:
    agents, vehicles = _agents(_raw(2))
    try:
        leader, f1, _ = agents
        store = FrameStore(3)
        assert leader.advance(300, store.sender(leader.address), store)
        # Without the leader's frames the follower stops right after the leader's first transmission.
        blind = _NothingFrom(store, silent={0})
        assert not f1.advance(300, store.sender(f1.address), blind)
        first_tx = min(k for k in range(300) if frames_sent_before(k + 1, 0, 0.1, _tdma(3)) == 1)
        assert f1.tick == first_tx + 1
        # With them, it runs until a leader frame is due and it needs the other follower's.
        medium = _NothingFrom(store, silent={2})
        assert not f1.advance(300, store.sender(f1.address), medium)
        assert medium.asked == {0, 2}
        assert first_tx < f1.tick < 300
    finally:
        for v in vehicles:
            v.close()


def _tdma(n: int) -> TdmaSchedule:
    return TdmaSchedule(list(range(n)), 4.0 / n, min(0.05, 1.0 / n))


@pytest.mark.parametrize("address", [0, 1, 2])
def test_sent_counter_matches_frames_sent_before(address: int) -> None:
    tdma = _tdma(3)
    counter = SentCounter(address, 0.1, tdma)
    assert [counter.before(k) for k in range(400)] == [frames_sent_before(k, address, 0.1, tdma)
                                                      for k in range(400)]
    assert counter.before(5) == frames_sent_before(5, address, 0.1, tdma)  # going back works too
    jumping = SentCounter(address, 0.1, tdma)  # asked once a cycle, as for a collision check
    assert [jumping.before(k) for k in range(0, 4000, 37)] == [frames_sent_before(k, address, 0.1, tdma)
                                                               for k in range(0, 4000, 37)]
    everyone = SentCounter(address, 0.1, None)
    assert [everyone.before(k) for k in range(5)] == [0, 1, 2, 3, 4]


@settings(max_examples=200, deadline=None)
@given(n=st.integers(1, 20), address=st.integers(0, 19), dt=st.sampled_from([0.05, 0.1, 0.2, 0.25]),
       offset=st.floats(0.0, 10.0), slot=st.floats(0.05, 3.0),
       ticks=st.lists(st.integers(-5, 3000), min_size=1, max_size=60))
def test_sent_counter_agrees_with_the_schedule_whatever_it_is_asked(
        n: int, address: int, dt: float, offset: float, slot: float, ticks: list[int]) -> None:
    tdma = TdmaSchedule(list(range(n)), slot, min(0.01, slot / 2), offset_s=offset)
    counter = SentCounter(address, dt, tdma)
    assert [counter.before(k) for k in ticks] == [frames_sent_before(k, address, dt, tdma) for k in ticks]
