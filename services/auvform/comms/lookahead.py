"""Conservative lookahead of the channel: how many control ticks agents may run without syncing.

In lockstep, an agent runs a window of ticks [tick_start, tick_end) after ingesting every frame sent
before tick_start; frames sent inside the window reach the other agents only when the next window
starts. The window is safe when, at every tick `now` inside it, every frame sent before `now` is
already ingested: that is `Modem.deliver_due`'s precondition, and it covers both consumption (a frame
sent inside the window cannot be consumed inside it) and collisions (a frame due inside the window
cannot be overlapped by a frame the receiver has not seen yet).

So a window may hold at most one tick at which anyone transmits, as its last tick. Without TDMA
every tick may transmit: one-tick windows. With TDMA the window ends just after the next scheduled
transmission, giving about one window per slot (slot_s >= 1 s in the presets).
"""

from __future__ import annotations

from auvform.comms.params import ChannelParams
from auvform.comms.tdma import TdmaSchedule
from auvform.comms.timebase import tick_at_or_after

# With a predictable schedule, agents may run this many lockstep windows apart: a receiver starts a
# window by taking the frames sent before the window this many back began, so the coordinator
# (`coordination.lockstep`) grants a window once everyone has reported that far.
WINDOW_LAG = 1


def first_tx_tick(tick_start: int, dt: float, tdma: TdmaSchedule | None) -> int:
    """The first control tick at or after `tick_start` at which any vehicle may transmit.

    Mirrors `Modem.tx_due`: a slot scheduled in ((k-1) dt, k dt] is sent at tick k.
    """
    if tdma is None:
        return tick_start
    return tick_at_or_after(tdma.next_any_tx_time_after((tick_start - 1) * dt), dt)


def window_end_tick(tick_start: int, dt: float, params: ChannelParams, tdma: TdmaSchedule | None,
                    max_ticks: int) -> int:
    """The end (exclusive) of the lockstep window starting at `tick_start`, at most `max_ticks` long.

    No frame transmitted at a tick in [tick_start, tick_end) can be consumed (or change the outcome
    of a frame consumed) at a tick < tick_end. The bound does not depend on `params`: a frame sent
    at range 0 with zero airtime is due at the very next tick, and with a positive airtime a frame
    still in the air may collide with anything sent after it, so the window closes after its first
    transmission tick either way. The perfect channel gives tick_start + 1.
    """
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0 (got {dt!r})")
    if max_ticks < 1:
        raise ValueError(f"max_ticks must be >= 1 (got {max_ticks!r})")
    return min(first_tx_tick(tick_start, dt, tdma) + 1, tick_start + max_ticks)


# --------------------------------------------------------------------------------------------------
# Windows longer than the lookahead: agents synchronise on the frames themselves
# --------------------------------------------------------------------------------------------------
#
# The schedule says, for every sender, how many frames it has sent before any tick: with TDMA one per
# slot, without TDMA one per tick (when a frame's airtime is shorter than a tick). A receiver that
# knows this needs no barrier to respect the lookahead: before a tick it waits until it holds the
# frames sent before that tick that the tick needs (`frames_sent_before`; which ones, see
# `auvform.comms.receiver`), ingests them, and goes on. The coordinator's windows can then span many
# slots, and the result is the same as with one window per slot.


def schedule_predictable(params: ChannelParams, tdma: TdmaSchedule | None, dt: float) -> bool:
    """Whether `frames_sent_before` can tell every sender's transmissions from the schedule alone.

    Without TDMA a modem skips ticks while its previous frame is still in the air, which depends on
    when it started: predictable only if a frame takes less than a tick.
    """
    return tdma is not None or params.airtime_s < dt


def frames_sent_before(tick: int, address: int, dt: float, tdma: TdmaSchedule | None) -> int:
    """How many frames the modem `address` has sent at ticks < `tick` (see `schedule_predictable`)."""
    if tick <= 0:
        return 0
    if tdma is None:
        return tick
    base = tdma.tx_offset_s(address)
    if base is None:
        return 0
    cycle = tdma.cycle_s
    last = (tick - 1) * dt
    # Slots n = 0, 1, ... are sent at tick_at_or_after(base + n * cycle); count those before `tick`.
    n = max(-1, int((last - base) // cycle) + 1)
    while n >= 0 and tick_at_or_after(base + n * cycle, dt) >= tick:
        n -= 1
    while tick_at_or_after(base + (n + 1) * cycle, dt) < tick:
        n += 1
    return n + 1


class SentCounter:
    """`frames_sent_before` for one sender, asked at ticks that mostly go forward (every tick for a
    leader, once a TDMA cycle for the others): the count is carried from one question to the next,
    slot by slot, instead of being worked out again (a tick may ask it of every sender)."""

    def __init__(self, address: int, dt: float, tdma: TdmaSchedule | None) -> None:
        self.address = address
        self.dt = dt
        self.tdma = tdma
        self._base = None if tdma is None else tdma.tx_offset_s(address)
        # The answer is _count for every tick in [_from, _next_tick]; _next_tick is slot _count's tick.
        self._count = 0
        self._from = 1
        if tdma is None:
            self._next_tick = -1  # one frame per tick: nothing to carry
        elif self._base is None:
            self._next_tick = 1 << 62  # no slot: never sends
        else:
            self._next_tick = tick_at_or_after(self._base, dt)

    def before(self, tick: int) -> int:
        """How many frames the sender has sent at ticks < `tick`."""
        if self._from <= tick <= self._next_tick:
            return self._count
        base, tdma = self._base, self.tdma
        if tdma is None or base is None or tick <= 0:
            return frames_sent_before(tick, self.address, self.dt, tdma)
        if tick < self._from:  # back in time (rare): from the schedule
            self._count = frames_sent_before(tick, self.address, self.dt, tdma)
            self._from = tick
            self._next_tick = tick_at_or_after(base + self._count * tdma.cycle_s, self.dt)
        # Slot n is sent at tick_at_or_after(base + n * cycle), the expression frames_sent_before uses.
        while self._next_tick < tick:
            self._from = self._next_tick + 1
            self._count += 1
            self._next_tick = tick_at_or_after(base + self._count * tdma.cycle_s, self.dt)
        return self._count
