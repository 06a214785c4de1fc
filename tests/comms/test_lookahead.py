"""The lockstep lookahead: brute-force checks against random transmissions, and lockstep runs that
must reproduce a run where every frame is known as soon as it is sent."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from auvform.comms.lookahead import first_tx_tick, window_end_tick
from auvform.comms.modem import Modem
from auvform.comms.params import ChannelParams, LossParams, TdmaParams, preset
from auvform.comms.tdma import TdmaSchedule
from auvform.comms.timebase import tick_at_or_after
from auvform.messages import MODEM_EVENT_DTYPE, AcousticFrame, DropReason, ModemEventKind
from auvform.state import Pose

Position = tuple[float, float, float]


def _schedule(params: ChannelParams, n: int) -> TdmaSchedule | None:
    t = params.tdma
    return None if t is None else TdmaSchedule(list(range(n)), t.slot_s, t.guard_s)


def _random_config(rng: np.random.Generator) -> tuple[ChannelParams, float, int]:
    """A random channel (fitting TDMA, tight TDMA, no TDMA), a tick length and a vehicle count."""
    dt = float(rng.choice([0.05, 0.1, 0.2, 0.25]))
    bit_rate = float(rng.choice([80.0, 600.0, 5000.0])) if rng.random() < 0.8 else None
    airtime = 208.0 / bit_rate if bit_rate else 0.0
    tdma = None
    if rng.random() < 0.7:
        guard = round(float(rng.uniform(0.0, 1.0)), 3)
        slot = round(guard + airtime + float(rng.uniform(0.01, 2.0)), 3)
        tdma = TdmaParams(slot_s=slot, guard_s=guard)
    params = ChannelParams(sound_speed=float(rng.choice([1500.0, 300.0])), bit_rate=bit_rate,
                           jitter_s=float(rng.choice([0.0, 0.2])), tdma=tdma)
    return params, dt, int(rng.integers(2, 5))


@pytest.mark.parametrize("tick_start", [0, 1, 7, 123])
def test_perfect_channel_windows_are_one_tick(tick_start: int) -> None:
    assert window_end_tick(tick_start, 0.1, ChannelParams.perfect(), None, 50) == tick_start + 1


def test_without_tdma_every_tick_may_transmit() -> None:
    assert window_end_tick(10, 0.1, ChannelParams(bit_rate=80.0), None, 50) == 11


def test_tdma_windows_end_after_each_slot_transmission() -> None:
    params = preset("fsk_600")  # transmissions at 0.6, 2.1, 3.6, ... for three vehicles
    tdma = _schedule(params, 3)
    ends, tick = [], 0
    while tick < 60:
        tick = window_end_tick(tick, 0.1, params, tdma, 50)
        ends.append(tick)
    assert ends == [7, 22, 37, 52, 67]
    assert window_end_tick(0, 0.1, params, tdma, 4) == 4  # capped


@pytest.mark.parametrize("trial", range(60))
def test_brute_force_no_frame_sent_in_a_window_is_consumed_inside_it(trial: int) -> None:
    rng = np.random.default_rng(1000 + trial)
    params, dt, n = _random_config(rng)
    tdma = _schedule(params, n)
    max_ticks = int(rng.integers(1, 80))
    tick_start = int(rng.integers(0, 200))
    tick_end = window_end_tick(tick_start, dt, params, tdma, max_ticks)
    assert tick_start < tick_end <= tick_start + max_ticks

    # Random transmissions: every vehicle may send at any tick its schedule allows (or skip it);
    # vehicles sit at random points, some on top of each other (range 0, the worst case).
    positions = [(0.0, 0.0, 0.0) if rng.random() < 0.3 else tuple(rng.uniform(-300, 300, 3))
                 for _ in range(n)]
    modems = [Modem(a, list(range(n)), params, seed=trial, tdma=tdma) for a in range(n)]
    sent_at: dict[tuple[int, int], int] = {}
    resolved_at: dict[tuple[int, int, int], int] = {}
    horizon = tick_start + max_ticks + 200
    for k in range(tick_start, horizon):
        t = k * dt
        for m in modems:
            m.deliver_due(t, heard_until=math.inf)  # omniscient: everything is ingested immediately
            for e in m.drain_events():
                if e["kind"] != ModemEventKind.TX:
                    resolved_at[(int(e["sender"]), int(e["seq"]), m.address)] = k
        frames = []
        for m in modems:
            if k < tick_end + 5 and m.tx_due(t - dt, t) and rng.random() < 0.8:
                frames.append(m.transmit(Pose(t, *positions[m.address], 0.0), t))
                sent_at[(m.address, m.stats.sent - 1)] = k
        for data in frames:
            for m in modems:
                m.ingest_frame(AcousticFrame.decode(data), t, *positions[m.address])

    for (sender, seq, _receiver), k_resolved in resolved_at.items():
        if tick_start <= sent_at[(sender, seq)] < tick_end:
            assert k_resolved >= tick_end
    # Tight: unless capped, someone may transmit at the window's last tick.
    if tick_end < tick_start + max_ticks:
        assert first_tx_tick(tick_start, dt, tdma) == tick_end - 1


def _run(params: ChannelParams, tdma: TdmaSchedule | None, positions: list[Position], n_ticks: int,
         dt: float, seed: int, window: Callable[[int], int]) -> tuple[list[bytes], list[list[tuple]]]:
    """Lockstep: frames sent in a window reach the other agents at the start of the next one."""
    n = len(positions)
    modems = [Modem(a, list(range(n)), params, seed=seed, tdma=tdma) for a in range(n)]
    consumed: list[list[tuple]] = [[] for _ in range(n)]
    in_air: list[tuple[int, int, bytes]] = []
    tick = 0
    while tick < n_ticks:
        end = min(window(tick), n_ticks)
        in_air.sort(key=lambda f: (f[0], f[1]))
        for m in modems:
            for _, _, data in in_air:
                m.ingest_frame(AcousticFrame.decode(data), tick * dt, *positions[m.address])
        in_air = []
        for k in range(tick, end):
            t = k * dt
            for m in modems:
                consumed[m.address] += [(k, d.frame.sender, d.frame.seq, d.t_delivery)
                                        for d in m.deliver_due(t)]
                if m.tx_due(t - dt, t):
                    data = m.transmit(Pose(t, *positions[m.address], 0.0), t)
                    in_air.append((m.address, m.stats.sent, data))
        tick = end
    # Lockstep must never make a frame late or wait for an unknown collision partner.
    assert all(m.stats.late == 0 and m.stats.deferred == 0 for m in modems)
    return [m.drain_events().tobytes() for m in modems], consumed


CHANNELS = {
    "fsk_600": preset("fsk_600"),
    "fsk_80_jitter_loss": ChannelParams(bit_rate=80.0, jitter_s=0.2, tdma=TdmaParams(slot_s=3.5, guard_s=0.8),
                                        loss=LossParams(model="gilbert_elliott", p_good_to_bad=0.1,
                                                        p_bad_to_good=0.3, loss_good=0.03, loss_bad=0.6)),
    # Slots too short for the ranges and jitter: frames of consecutive slots collide.
    "tight_tdma": ChannelParams(sound_speed=300.0, bit_rate=600.0, jitter_s=0.2,
                                tdma=TdmaParams(slot_s=0.5, guard_s=0.1)),
    # Everyone sends whenever not busy: collisions and half-duplex losses everywhere.
    "no_tdma_airtime": ChannelParams(bit_rate=5000.0, jitter_s=0.2, max_range=250.0),
}
POSITIONS = [(0.0, 0.0, 10.0), (40.0, 30.0, 12.0), (-120.0, 60.0, 8.0), (200.0, -90.0, 15.0)]


@pytest.mark.parametrize("name", CHANNELS)
def test_lockstep_windows_reproduce_the_tick_by_tick_run(name: str) -> None:
    params, dt, n_ticks = CHANNELS[name], 0.1, 400
    tdma = _schedule(params, len(POSITIONS))
    lockstep = _run(params, tdma, POSITIONS, n_ticks, dt, 21,
                    lambda k: window_end_tick(k, dt, params, tdma, 50))
    tick_by_tick = _run(params, tdma, POSITIONS, n_ticks, dt, 21, lambda k: k + 1)
    assert lockstep == tick_by_tick
    assert sum(len(c) for c in lockstep[1]) > 0
    if name in ("tight_tdma", "no_tdma_airtime"):  # the collision logic was exercised
        reasons = {r for ev in lockstep[0] for r in np.frombuffer(ev, dtype=MODEM_EVENT_DTYPE)["reason"]}
        assert DropReason.COLLISION in reasons


def test_windows_past_the_first_transmission_would_change_collision_outcomes() -> None:
    # Why a window closes after its first transmission tick rather than at the earliest consumption of
    # that transmission (first transmission + min latency): a frame still in the air when the window's
    # frame is sent would be resolved before its collision partner is known.
    params, dt, n_ticks = CHANNELS["tight_tdma"], 0.1, 400
    tdma = _schedule(params, len(POSITIONS))

    def consumption_only(k: int) -> int:
        k0 = first_tx_tick(k, dt, tdma)
        return max(k0 + 1, tick_at_or_after(k0 * dt + params.airtime_s, dt))

    assert consumption_only(0) > window_end_tick(0, dt, params, tdma, 50)
    wider = _run(params, tdma, POSITIONS, n_ticks, dt, 21, consumption_only)
    tick_by_tick = _run(params, tdma, POSITIONS, n_ticks, dt, 21, lambda k: k + 1)
    assert wider[0] != tick_by_tick[0]
