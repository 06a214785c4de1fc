"""Per-tick cost of the modem (a benchmark, not a test: run `python tests/comms/bench_modem.py`).

The modem runs at every control tick of every agent, so its idle path (`tx_due` + `deliver_due` with
nothing due) must stay around a microsecond.
"""

from __future__ import annotations

import timeit

from auvform.comms.modem import Modem
from auvform.comms.params import ChannelParams, LossParams, preset
from auvform.comms.tdma import TdmaSchedule
from auvform.messages import AcousticFrame

DT = 0.1
N = 200_000


def idle_us(params: ChannelParams, tdma: TdmaSchedule | None) -> float:
    """Microseconds per tick for tx_due + deliver_due when nothing is due (and nothing is sent)."""
    modem = Modem(0, [0, 1, 2], params, seed=0, tdma=tdma)
    ticks = iter(range(1, 10 * N))

    def tick() -> None:
        k = next(ticks)
        t = k * DT
        modem.tx_due(t - DT, t)
        modem.deliver_due(t)

    return min(timeit.repeat(tick, number=N, repeat=5)) / N * 1e6


def frame_us(params: ChannelParams) -> float:
    """Microseconds to ingest and resolve one frame (decode, draws, collision check, event); the
    frame decode in auvform.messages is about a third of it."""
    modem = Modem(0, [0, 1, 2], params, seed=0, tdma=None)
    frames = [AcousticFrame(1 + k % 2, k // 2 & 0xFFFF, k * 2.0, 50.0, 0.0, 0.0, 0.0).encode()
              for k in range(N // 10)]
    it = iter(enumerate(frames))

    def one() -> None:
        k, data = next(it)
        modem.ingest_frame(AcousticFrame.decode(data), k * 2.0, 0.0, 0.0, 0.0)
        modem.deliver_due(k * 2.0 + 1.0)

    return timeit.timeit(one, number=len(frames)) / len(frames) * 1e6


def main() -> None:
    """Print the benchmark figures."""
    fsk = preset("fsk_600")
    tdma = TdmaSchedule([0, 1, 2], fsk.tdma.slot_s, fsk.tdma.guard_s)
    print(f"idle tick, perfect channel:      {idle_us(ChannelParams.perfect(), None):.2f} us")
    print(f"idle tick, fsk_600 with TDMA:    {idle_us(fsk, tdma):.2f} us")
    print(f"one frame, perfect channel:      {frame_us(ChannelParams.perfect()):.2f} us")
    busy = ChannelParams(bit_rate=600.0, jitter_s=0.1,
                         loss=LossParams(model="gilbert_elliott", p_good_to_bad=0.1, p_bad_to_good=0.3))
    print(f"one frame, 600 bit/s, jitter, GE: {frame_us(busy):.2f} us")


if __name__ == "__main__":
    main()
