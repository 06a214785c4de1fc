"""The receiver-side modem: timing, loss, collisions, half-duplex, range, determinism, events."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvform.comms.modem import Modem
from auvform.comms.params import ChannelParams, LossParams
from auvform.errors import ConfigError
from auvform.messages import (
    FRAME_BITS,
    MODEM_EVENT_DTYPE,
    AcousticFrame,
    DropReason,
    MessageError,
    ModemEventKind,
)
from auvform.state import Pose

DT = 0.1
# The `ingest` fixture (tests/comms/conftest.py): decode, then Modem.ingest_frame.
Ingest = Callable[[Modem, bytes, float, float, float, float], float | None]
# Whole-millisecond airtime without a bit rate keeps interval arithmetic exact in these tests.
HALF_SECOND = ChannelParams(sound_speed=None, preamble_s=0.5)


def frame(sender: int, seq: int, t: float, x: float = 0.0, y: float = 0.0, z: float = 0.0) -> bytes:
    return AcousticFrame(sender, seq, t, x, y, z, 0.0).encode()


def run_ticks(modem: Modem, t0: float, t1: float) -> list[tuple[float, int, int, float]]:
    """deliver_due at every tick in [t0, t1]: (tick time, sender, seq, delivery time) per delivery."""
    out = []
    for k in range(round(t0 / DT), round(t1 / DT) + 1):
        out += [(k * DT, d.frame.sender, d.frame.seq, d.t_delivery) for d in modem.deliver_due(k * DT)]
    return out


def reasons(modem: Modem) -> dict[tuple[int, int], int]:
    """(sender, seq) -> DropReason (NONE when delivered) from the modem's events."""
    ev = modem.drain_events()
    ev = ev[ev["kind"] != ModemEventKind.TX]
    return {(int(e["sender"]), int(e["seq"])): int(e["reason"]) for e in ev}


def test_delivery_is_propagation_plus_airtime_in_3d(ingest: Ingest) -> None:
    params = ChannelParams(sound_speed=1500.0, bit_rate=600.0)
    m = Modem(0, [0, 1], params, seed=1, tdma=None)
    ingest(m, frame(1, 0, 1.0, 120.0, 90.0, 80.0), 1.0, 0.0, 0.0, 0.0)  # range 170 m
    expected = 1.0 + 170.0 / 1500.0 + FRAME_BITS / 600.0
    got = run_ticks(m, 1.0, 3.0)
    assert len(got) == 1
    tick, sender, seq, t_delivery = got[0]
    assert (sender, seq) == (1, 0)
    assert t_delivery == pytest.approx(expected, abs=1e-6)
    assert tick == pytest.approx(math.ceil(expected / DT) * DT)  # the first tick at or after delivery
    ev = m.drain_events()
    assert ev["kind"].tolist() == [ModemEventKind.DELIVERY]
    assert ev["latency"][0] == pytest.approx(expected - 1.0, abs=1e-6)
    assert ev["airtime"][0] == pytest.approx(FRAME_BITS / 600.0)


def test_jitter_stays_within_its_bounds_and_is_uniform(ingest: Ingest) -> None:
    jitter, n = 0.2, 2000
    params = ChannelParams(sound_speed=1500.0, bit_rate=600.0, jitter_s=jitter)
    m = Modem(0, [0, 1], params, seed=2, tdma=None)
    for seq in range(n):
        ingest(m, frame(1, seq, float(seq), 150.0), float(seq), 0.0, 0.0, 0.0)
    extra = np.array([d.t_delivery - d.frame.t_tx for d in m.deliver_due(n + 1.0)]) - (0.1 + params.airtime_s)
    assert len(extra) == n
    assert extra.min() >= -1e-6 and extra.max() <= jitter + 1e-6  # never earlier than the minimum latency
    assert extra.min() < 0.01 and extra.max() > jitter - 0.01
    assert abs(extra.mean() - jitter / 2) < 4 * jitter / math.sqrt(12 * n)


def test_bernoulli_loss_rate_through_the_modem(ingest: Ingest) -> None:
    p, n = 0.2, 5000
    m = Modem(0, [0, 1], ChannelParams(sound_speed=None, loss=LossParams(model="bernoulli", p=p)), seed=3,
              tdma=None)
    for seq in range(n):
        ingest(m, frame(1, seq, seq * DT), seq * DT, 0.0, 0.0, 0.0)
    m.deliver_due(n * DT + 1.0)
    lost = m.stats.dropped[DropReason.LOSS] / n
    assert abs(lost - p) < 4 * math.sqrt(p * (1 - p) / n)
    assert m.stats.delivered + sum(m.stats.dropped.values()) == n


def test_changing_the_jitter_does_not_change_which_frames_are_lost(ingest: Ingest) -> None:
    def lost(jitter: float) -> set[int]:
        params = ChannelParams(bit_rate=600.0, jitter_s=jitter, loss=LossParams(model="bernoulli", p=0.3))
        m = Modem(0, [0, 1], params, seed=4, tdma=None)
        for seq in range(300):
            ingest(m, frame(1, seq, float(seq), 10.0), float(seq), 0.0, 0.0, 0.0)
        m.deliver_due(400.0)
        return {s for (_, s), r in reasons(m).items() if r == DropReason.LOSS}

    assert lost(0.0) == lost(0.2)
    assert 50 < len(lost(0.0)) < 130


def test_overlapping_frames_from_two_senders_are_both_lost(ingest: Ingest) -> None:
    m = Modem(0, [0, 1, 2], HALF_SECOND, seed=5, tdma=None)
    ingest(m, frame(1, 0, 1.0), 1.0, 0.0, 0.0, 0.0)  # [1.0, 1.5)
    ingest(m, frame(2, 0, 1.3), 1.3, 0.0, 0.0, 0.0)  # [1.3, 1.8)
    assert run_ticks(m, 1.1, 3.0) == []
    assert reasons(m) == {(1, 0): DropReason.COLLISION, (2, 0): DropReason.COLLISION}
    assert m.stats.dropped[DropReason.COLLISION] == 2


def test_back_to_back_frames_do_not_collide(ingest: Ingest) -> None:
    m = Modem(0, [0, 1, 2], HALF_SECOND, seed=5, tdma=None)
    ingest(m, frame(1, 0, 1.0), 1.0, 0.0, 0.0, 0.0)  # [1.0, 1.5)
    ingest(m, frame(2, 0, 1.5), 1.5, 0.0, 0.0, 0.0)  # [1.5, 2.0): touches, does not overlap
    assert [(s, q) for _, s, q, _ in run_ticks(m, 1.1, 3.0)] == [(1, 0), (2, 0)]


@pytest.mark.parametrize(("range_m", "collide"), [(0.0, False), (300.0, True)])
def test_propagation_delay_decides_whether_frames_overlap(range_m: float, collide: bool,
                                                          ingest: Ingest) -> None:
    # Sent 0.6 s apart with 0.5 s airtime: they overlap only if the first one travels 0.2 s longer.
    params = ChannelParams(sound_speed=1500.0, preamble_s=0.5)
    m = Modem(0, [0, 1, 2], params, seed=5, tdma=None)
    ingest(m, frame(1, 0, 0.4, range_m), 1.0, 0.0, 0.0, 0.0)  # [0.4, 0.9) or [0.6, 1.1)
    ingest(m, frame(2, 0, 1.0), 1.0, 0.0, 0.0, 0.0)           # [1.0, 1.5)
    run_ticks(m, 1.1, 3.0)
    expected = DropReason.COLLISION if collide else DropReason.NONE
    assert reasons(m) == {(1, 0): expected, (2, 0): expected}


def test_collision_outranks_random_loss_and_lost_frames_still_collide(ingest: Ingest) -> None:
    params = ChannelParams(sound_speed=None, preamble_s=0.5, loss=LossParams(model="bernoulli", p=1.0))
    m = Modem(0, [0, 1, 2], params, seed=5, tdma=None)
    ingest(m, frame(1, 0, 1.0), 1.0, 0.0, 0.0, 0.0)
    ingest(m, frame(2, 0, 1.2), 1.2, 0.0, 0.0, 0.0)
    ingest(m, frame(1, 1, 3.0), 3.0, 0.0, 0.0, 0.0)
    run_ticks(m, 1.1, 4.0)
    assert reasons(m) == {(1, 0): DropReason.COLLISION, (2, 0): DropReason.COLLISION,
                          (1, 1): DropReason.LOSS}


def test_frames_beyond_max_range_are_dropped_and_do_not_collide(ingest: Ingest) -> None:
    params = ChannelParams(sound_speed=None, preamble_s=0.5, max_range=100.0)
    m = Modem(0, [0, 1, 2], params, seed=5, tdma=None)
    ingest(m, frame(1, 0, 1.0, 99.0), 1.0, 0.0, 0.0, 0.0)
    ingest(m, frame(2, 0, 1.2, 60.0, 80.0, 10.0), 1.2, 0.0, 0.0, 0.0)  # 100.5 m in 3-D
    run_ticks(m, 1.1, 3.0)
    assert reasons(m) == {(1, 0): DropReason.NONE, (2, 0): DropReason.OUT_OF_RANGE}


def test_half_duplex_loses_frames_heard_while_transmitting(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], HALF_SECOND, seed=6, tdma=None)
    m.transmit(Pose(2.0, 0.0, 0.0, 0.0, 0.0), 2.0)  # busy [2.0, 2.5)
    ingest(m, frame(1, 0, 1.8), 2.0, 0.0, 0.0, 0.0)  # [1.8, 2.3): overlaps
    ingest(m, frame(1, 1, 1.5), 2.0, 0.0, 0.0, 0.0)  # [1.5, 2.0): ends as the transmission starts
    ingest(m, frame(1, 2, 2.5), 2.5, 0.0, 0.0, 0.0)  # [2.5, 3.0): starts as it ends
    run_ticks(m, 1.6, 4.0)
    assert reasons(m) == {(1, 0): DropReason.HALF_DUPLEX, (1, 1): DropReason.NONE, (1, 2): DropReason.NONE}


def test_perfect_channel_delivers_every_frame_at_the_next_tick_with_zero_latency(ingest: Ingest) -> None:
    n_ticks, addresses = 50, [0, 1, 2]
    modems = [Modem(a, addresses, ChannelParams.perfect(), seed=7, tdma=None) for a in addresses]
    in_air: list[bytes] = []
    received: dict[int, list[tuple[int, int, float]]] = {a: [] for a in addresses}
    for k in range(n_ticks):
        t = k * DT
        for data in in_air:
            for m in modems:
                ingest(m, data, t, 1.0, 2.0, 3.0)
        in_air = []
        for m in modems:
            received[m.address] += [(k, d.frame.sender, d.t_delivery - d.frame.t_tx)
                                    for d in m.deliver_due(t)]
            if m.tx_due(t - DT, t):
                in_air.append(m.transmit(Pose(t, 5.0 * m.address, 0.0, 0.0, 0.0), t))
    for a in addresses:
        got = received[a]
        assert len(got) == 2 * (n_ticks - 1)
        assert {(k, s) for k, s, _ in got} == {(k, s) for k in range(1, n_ticks) for s in addresses if s != a}
        assert all(latency == 0.0 for _, _, latency in got)
        assert modems[a].stats.sent == n_ticks
        assert sum(modems[a].stats.dropped.values()) == 0


def test_a_frame_is_never_consumed_at_the_tick_it_was_sent(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], ChannelParams.perfect(), seed=8, tdma=None)
    ingest(m, frame(1, 0, 1.0), 1.0, 0.0, 0.0, 0.0)
    assert m.deliver_due(1.0) == []
    assert [d.frame.seq for d in m.deliver_due(1.1)] == [0]


def test_transmitter_is_busy_for_the_airtime_without_tdma() -> None:
    m = Modem(0, [0, 1], ChannelParams(bit_rate=800.0), seed=9, tdma=None)  # 0.26 s per frame
    sent = []
    for k in range(10):
        if m.tx_due((k - 1) * DT, k * DT):
            m.transmit(Pose(k * DT, 0.0, 0.0, 0.0, 0.0), k * DT)
            sent.append(k)
    assert sent == [0, 3, 6, 9]


def _scenario(ingest: Ingest, seed: int, jitter: float = 0.1) -> np.ndarray:
    params = ChannelParams(bit_rate=600.0, jitter_s=jitter, max_range=500.0,
                           loss=LossParams(model="gilbert_elliott", p_good_to_bad=0.2, p_bad_to_good=0.3,
                                           loss_good=0.05, loss_bad=0.8))
    m = Modem(0, [0, 1, 2], params, seed=seed, tdma=None)
    ranges = np.random.default_rng(0).uniform(0.0, 600.0, 200)  # the geometry, not the channel's draws
    for seq in range(200):
        t = seq * 0.4
        ingest(m, frame(1 + seq % 2, seq // 2, t, ranges[seq]), t, 0.0, 0.0, 0.0)
        if seq % 9 == 0:
            m.transmit(Pose(t, 0.0, 0.0, 0.0, 0.0), t)
        m.deliver_due(t)
    m.deliver_due(200.0)
    return m.drain_events()


def test_same_seed_same_events_different_seed_different_events(ingest: Ingest) -> None:
    a, b, c = _scenario(ingest, 10), _scenario(ingest, 10), _scenario(ingest, 11)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    kinds = set(a["reason"].tolist())
    assert {DropReason.BURST, DropReason.COLLISION, DropReason.HALF_DUPLEX, DropReason.OUT_OF_RANGE} <= kinds


def test_a_links_loss_pattern_does_not_depend_on_other_vehicles(ingest: Ingest) -> None:
    params = ChannelParams(sound_speed=None, loss=LossParams(model="bernoulli", p=0.5))

    def lost_from_1(addresses: list[int]) -> list[int]:
        m = Modem(0, addresses, params, seed=12, tdma=None)
        for seq in range(200):
            for sender in addresses[1:]:
                ingest(m, frame(sender, seq, seq * DT), seq * DT, 0.0, 0.0, 0.0)
            m.deliver_due(seq * DT)
        m.deliver_due(100.0)
        return sorted(q for (s, q), r in reasons(m).items() if s == 1 and r == DropReason.LOSS)

    alone, with_third = lost_from_1([0, 1]), lost_from_1([0, 1, 2])
    assert alone == with_third
    assert 60 < len(alone) < 140


def test_malformed_frames_raise_and_unknown_senders_are_counted(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], ChannelParams.perfect(), seed=13, tdma=None)
    good = frame(1, 0, 1.0)
    corrupted = bytes([good[0], good[1] ^ 0x04, *good[2:]])
    for data in (b"\x00" * 5, corrupted, frame(9, 0, 1.0)):
        with pytest.raises(MessageError):
            ingest(m, data, 1.0, 0.0, 0.0, 0.0)
    assert m.stats.rejected_malformed == 1  # the unknown sender: garbage never reaches the modem
    assert m.deliver_due(10.0) == [] and len(m.drain_events()) == 0  # nothing was taken in


def test_own_echo_is_ignored(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], ChannelParams.perfect(), seed=13, tdma=None)
    ingest(m, m.transmit(Pose(0.0, 0.0, 0.0, 0.0, 0.0), 0.0), 0.0, 0.0, 0.0, 0.0)
    assert m.deliver_due(1.0) == []
    assert m.drain_events()["kind"].tolist() == [ModemEventKind.TX]  # its own transmission only


def test_events_are_time_ordered_and_drained_once(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], HALF_SECOND, seed=14, tdma=None)
    ingest(m, frame(1, 0, 0.2), 0.3, 0.0, 0.0, 0.0)  # delivered at 0.7
    m.transmit(Pose(0.8, 1.0, 2.0, 3.0, 0.5), 0.8)     # logged before the delivery, happens after it
    m.deliver_due(0.8)
    ev = m.drain_events()
    assert ev.dtype == MODEM_EVENT_DTYPE
    assert ev["kind"].tolist() == [ModemEventKind.DELIVERY, ModemEventKind.TX]
    assert ev["t"].tolist() == pytest.approx([0.7, 0.8])
    tx = ev[1]
    assert (tx["sender"], tx["receiver"], tx["seq"]) == (0, -1, 0)
    assert math.isnan(tx["latency"])
    assert len(m.drain_events()) == 0


def test_transmitted_frame_carries_pose_sender_and_sequence() -> None:
    m = Modem(3, [0, 3], ChannelParams.perfect(), seed=15, tdma=None)
    m.transmit(Pose(0.0, 0.0, 0.0, 0.0, 0.0), 0.0)
    decoded = AcousticFrame.decode(m.transmit(Pose(1.0, 10.5, -4.25, 2.0, 0.75), 1.0))
    assert (decoded.sender, decoded.seq, decoded.t_tx) == (3, 1, 1.0)
    assert (decoded.x, decoded.y, decoded.z, decoded.psi) == pytest.approx((10.5, -4.25, 2.0, 0.75))
    assert m.stats.sent == 2


def test_heard_until_defers_frames_an_unknown_frame_could_overlap(ingest: Ingest) -> None:
    m = Modem(0, [0, 1, 2], HALF_SECOND, seed=16, tdma=None)
    ingest(m, frame(1, 0, 0.0), 0.0, 0.0, 0.0, 0.0)  # [0.0, 0.5)
    assert m.deliver_due(0.6, heard_until=0.3) == []  # a frame sent at 0.3..0.5 could still overlap
    assert m.stats.deferred == 1
    ingest(m, frame(2, 0, 0.4), 0.7, 0.0, 0.0, 0.0)  # it did
    assert m.deliver_due(1.0) == []
    assert reasons(m) == {(1, 0): DropReason.COLLISION, (2, 0): DropReason.COLLISION}


def test_realtime_late_frames_are_delivered_unless_too_old(ingest: Ingest) -> None:
    m = Modem(0, [0, 1], ChannelParams.perfect(), seed=17, tdma=None, late_bound_s=0.5)
    m.deliver_due(5.0)
    ingest(m, frame(1, 0, 4.8), 5.05, 0.0, 0.0, 0.0)  # 0.25 s late: still delivered
    ingest(m, frame(1, 1, 4.0), 5.05, 0.0, 0.0, 0.0)  # 1.05 s late: dropped
    assert [d.frame.seq for d in m.deliver_due(5.1)] == [0]
    assert m.stats.late == 1
    assert m.stats.dropped[DropReason.LATE] == 1


def test_constructor_validation() -> None:
    with pytest.raises(ConfigError) as err:
        Modem(5, [0, 1], ChannelParams.perfect(), seed=0, tdma=None)
    assert err.value.field == "address"
    with pytest.raises(ConfigError) as err:
        Modem(0, [0, 1], ChannelParams.perfect(), seed=-1, tdma=None)
    assert err.value.field == "seed"


# `ingest` is stateless: sharing it between examples is safe.
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(1, 4), st.integers(0, 16)), min_size=1, max_size=12, unique=True))
def test_a_frame_collides_exactly_when_another_senders_reception_overlaps_it(
        ingest: Ingest, sends: list[tuple[int, int]]) -> None:
    m = Modem(0, [0, 1, 2, 3, 4], HALF_SECOND, seed=1, tdma=None)
    seqs: dict[int, int] = {}
    intervals = {}
    for sender, quarters in sorted(sends, key=lambda s: s[1]):
        t = quarters / 4.0  # exact, as are the intervals' ends: receptions that only touch do not collide
        seq = seqs[sender] = seqs.get(sender, -1) + 1
        ingest(m, frame(sender, seq, t), t, 0.0, 0.0, 0.0)
        intervals[sender, seq] = (t, t + 0.5)
    run_ticks(m, 0.0, 5.0)
    got = reasons(m)
    for key, (a, d) in intervals.items():
        overlapped = any(max(a, b0) < min(d, b1)
                         for other, (b0, b1) in intervals.items() if other[0] != key[0])
        assert (got[key] == DropReason.COLLISION) == overlapped, (key, intervals)
