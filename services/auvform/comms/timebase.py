"""How the channel compares simulation times, shared by the modem, the TDMA schedule and the lookahead.

Control tick k happens at time `k * dt` (never an accumulated sum). Two times closer than
`TIME_EPS_S` are the same instant: this absorbs float rounding such as `17 * 0.1 = 1.7000000000000002`
so that a slot scheduled at 1.7 s is sent at tick 17, not 18. All three modules must use the same
rule, or the lookahead could promise a window the modem then breaks.
"""

from __future__ import annotations

import math

TIME_EPS_S = 1e-9


def tick_at_or_after(t: float, dt: float) -> int:
    """The first control tick k whose time `k * dt` is at or after `t` (within TIME_EPS_S)."""
    k = math.ceil((t - TIME_EPS_S) / dt)
    # The division can land one off either way; settle on the exact rule.
    while (k - 1) * dt + TIME_EPS_S >= t:
        k -= 1
    while k * dt + TIME_EPS_S < t:
        k += 1
    return k
