"""A TDMA schedule over modem addresses: who may transmit when.

The cycle is `len(order) * slot_s` long; the vehicle in position i of `order` owns the slot starting
at `offset_s + i * slot_s` (modulo the cycle) and transmits `guard_s` into it, once per cycle. Times
before `offset_s` have no slots. Vehicles absent from `order` never transmit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from auvform.comms.timebase import TIME_EPS_S
from auvform.errors import ConfigError


def _first_after(base: float, period: float, t: float) -> float:
    """The first time `base + n * period` (n >= 0) that has not happened by `t`, happened meaning
    `<= t + TIME_EPS_S` as everywhere in the channel: so consecutive ticks never both claim one slot."""
    if base > t + TIME_EPS_S:
        return base
    n = math.floor((t - base) / period) + 1
    while n > 0 and base + (n - 1) * period > t + TIME_EPS_S:
        n -= 1
    while base + n * period <= t + TIME_EPS_S:
        n += 1
    return base + n * period


class TdmaSchedule:
    """Slot arithmetic of one TDMA plan (pure; times in seconds of simulation time)."""

    def __init__(self, order: Sequence[int], slot_s: float, guard_s: float, offset_s: float = 0.0) -> None:
        if not order:
            raise ConfigError("order", "a TDMA schedule needs at least one address")
        if len(set(order)) != len(order):
            raise ConfigError("order", f"lists an address twice (got {list(order)})")
        if not (math.isfinite(slot_s) and slot_s > 0.0):
            raise ConfigError("slot_s", f"must be a finite number > 0 (got {slot_s!r})")
        if not (math.isfinite(guard_s) and 0.0 <= guard_s < slot_s):
            raise ConfigError("guard_s", f"must be in [0, slot_s = {slot_s}) (got {guard_s!r})")
        if not (math.isfinite(offset_s) and offset_s >= 0.0):
            raise ConfigError("offset_s", f"must be a finite number >= 0 (got {offset_s!r})")
        self.order = tuple(order)
        self.slot_s = slot_s
        self.guard_s = guard_s
        self.offset_s = offset_s
        self._slot_index = {address: i for i, address in enumerate(self.order)}

    @property
    def cycle_s(self) -> float:
        """Length of one TDMA cycle (every vehicle in the order transmits once)."""
        return len(self.order) * self.slot_s

    def tx_offset_s(self, address: int) -> float | None:
        """Time of the first scheduled transmission of `address` (None if it has no slot)."""
        i = self._slot_index.get(address)
        return None if i is None else self.offset_s + i * self.slot_s + self.guard_s

    def next_tx_time_after(self, address: int, t: float) -> float:
        """First scheduled transmission of `address` strictly after `t` (inf if it has no slot)."""
        base = self.tx_offset_s(address)
        return math.inf if base is None else _first_after(base, self.cycle_s, t)

    def next_any_tx_time_after(self, t: float) -> float:
        """First scheduled transmission of any vehicle strictly after `t`."""
        # Slots tile the timeline, so the transmissions of all vehicles form one grid of period slot_s.
        return _first_after(self.offset_s + self.guard_s, self.slot_s, t)
