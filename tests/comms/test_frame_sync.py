"""The schedule tells a receiver which frames to expect by when (long lockstep windows rely on it)."""

from __future__ import annotations

import itertools

import pytest

from auvform.comms.lookahead import frames_sent_before, schedule_predictable
from auvform.comms.modem import Modem
from auvform.comms.params import ChannelParams, TdmaParams
from auvform.comms.tdma import TdmaSchedule
from auvform.state import Pose

DT = 0.1


PLANS = list(itertools.product((1, 3, 5), (0.25, 1.0, 1.37), (0.0, 0.1)))


@pytest.mark.parametrize(("n", "slot", "guard"), PLANS)
def test_frames_sent_before_matches_what_the_modem_sends(n: int, slot: float, guard: float) -> None:
    tdma = TdmaSchedule(list(range(n)), slot, guard)
    params = ChannelParams(bit_rate=5000.0, tdma=TdmaParams(slot_s=slot, guard_s=guard))
    for address in range(n):
        modem = Modem(address, list(range(n)), params, seed=1, tdma=tdma)
        sent = 0
        for k in range(300):
            assert frames_sent_before(k, address, DT, tdma) == sent
            if modem.tx_due((k - 1) * DT, k * DT):
                modem.transmit(Pose(k * DT, 0.0, 0.0, 0.0, 0.0), k * DT)
                sent += 1


def test_without_tdma_every_tick_sends() -> None:
    assert schedule_predictable(ChannelParams.perfect(), None, DT)
    assert [frames_sent_before(k, 3, DT, None) for k in range(4)] == [0, 1, 2, 3]
    assert not schedule_predictable(ChannelParams(bit_rate=100.0), None, DT)  # 2 s frames
