"""One vehicle's acoustic modem, simulated on the receiving side in simulation time.

Every vehicle broadcasts its pose frames on a shared medium; each receiver's modem decides for itself,
for every frame it hears, when the frame arrives and whether it decodes. For a frame sent at t_tx
from a sender at range r (the sender's true position, `AcousticFrame.origin` if the frame carries
only its estimate, else its pose; the receiver's at ingestion):

    arrival  = t_tx + r / sound_speed + jitter      (jitter uniform in [0, jitter_s])
    delivery = arrival + airtime                     (a frame is decoded once it has been heard fully)

The reception occupies [arrival, delivery). A frame is dropped, first matching reason wins:
OUT_OF_RANGE (beyond max_range: not heard at all, so it disturbs nothing), HALF_DUPLEX (the reception
overlaps one of the receiver's own transmissions), COLLISION (it overlaps a heard reception from a
different sender; both are lost), LOSS / BURST (the link's random loss), LATE (realtime only, see
`late_bound_s`). Frames lost for the last three reasons still occupied the medium and collide.

With a physical channel (`channel.propagation.model: physical`, `auvform.comms.link`), each
reception also gets, at ingestion, its received power and SNR from the range and one fading draw,
and a uniform draw; at resolution COLLISION gives way to the physics: the receptions that overlap it
(heard ones from other senders, detected or not) add their power to the noise over the stretches
they overlap (SINR chunk by chunk), and the frame is dropped as BELOW_THRESHOLD (its SNR under the
detection threshold), INTERFERENCE (its SINR under the threshold somewhere, or the draw falls
between its survival probability with and without the overlaps) or BIT_ERRORS (lost at its SNR
alone). So a strong frame survives a weak overlapping one (capture) and its outcome still depends
only on the receptions overlapping it. Such runs also record one LINK_DTYPE row per resolved
reception (`drain_link_quality`): its range, SNR and worst SINR.

Random draws (loss, jitter) happen at ingestion, in ingestion order, from one stream per link and
purpose (`auvform.comms.loss.link_rng`): a link's draws depend only on that link's frames.

Timing rule (shared with `auvform.comms.lookahead`): `deliver_due(now)` resolves a frame once its
delivery time is at or before `now` and it was sent strictly before `now`, so a frame sent at a tick
is never consumed at that same tick. Times are compared within `timebase.TIME_EPS_S`.

Precondition of `deliver_due(now)`: every frame transmitted before `now` (or before `heard_until`, if
given) has been ingested. Collision outcomes need every frame that could overlap, and an unknown
frame can only overlap a reception that ends after that frame was sent. The lockstep windows of
`lookahead.window_end_tick` guarantee this when the agent ingests, at the start of each window, every
frame sent before it. Frame times are carried in whole milliseconds, so control ticks should be
multiples of 1 ms for the rule to be exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import chain, pairwise
from operator import attrgetter, itemgetter
from typing import NamedTuple, cast

import numpy as np

from auvform.comms.link import PhysicalLink
from auvform.comms.loss import (
    PURPOSE_BIT_ERRORS,
    PURPOSE_FADING,
    PURPOSE_JITTER,
    PURPOSE_LOSS,
    LinkLoss,
    link_rng,
)
from auvform.comms.params import ChannelParams
from auvform.comms.tdma import TdmaSchedule
from auvform.comms.timebase import TIME_EPS_S
from auvform.errors import ConfigError
from auvform.messages import (
    LINK_DTYPE,
    MODEM_EVENT_DTYPE,
    AcousticFrame,
    DropReason,
    MessageError,
    ModemEventKind,
)
from auvform.state import Pose


class Delivery(NamedTuple):
    """A frame decoded by the receiver, with the simulation time at which it was fully heard.

    (A NamedTuple: a receiver with 15 senders on a perfect channel builds 150 a second, and a frozen
    dataclass costs several times as much to construct.)
    """

    frame: AcousticFrame
    t_delivery: float


@dataclass
class ModemStats:
    """Counters of one modem (`dropped` is keyed by DropReason value)."""

    sent: int = 0
    delivered: int = 0
    dropped: dict[int, int] = field(
        default_factory=lambda: {r: 0 for r in DropReason.labels() if r != DropReason.NONE})
    rejected_malformed: int = 0
    late: int = 0      # delivered although ingested after the call that should have resolved them
    deferred: int = 0  # resolved after their due call, waiting for frames that might collide


class _Reception:
    """A frame heard (or not, if out of range) at this receiver, with its draws already made."""

    __slots__ = ("arrival", "deferred", "delivery", "frame", "heard", "late_drop", "loss")

    def __init__(self, frame: AcousticFrame, arrival: float, delivery: float, heard: bool, loss: int,
                 late_drop: bool) -> None:
        self.frame = frame
        self.arrival = arrival
        self.delivery = delivery
        self.heard = heard
        self.loss = loss
        self.late_drop = late_drop
        self.deferred = False


class _PhysReception(_Reception):
    """A reception on a physical channel: with its received power, SNR and survival draw."""

    __slots__ = ("distance", "power", "snr_db", "u")

    def __init__(self, frame: AcousticFrame, arrival: float, delivery: float, heard: bool, loss: int,
                 late_drop: bool, distance: float, power: float, snr_db: float, u: float) -> None:
        super().__init__(frame, arrival, delivery, heard, loss, late_drop)
        self.distance = distance
        self.power = power
        self.snr_db = snr_db
        self.u = u


class _Link:
    __slots__ = ("bit_rng", "fading_rng", "jitter_rng", "loss")

    def __init__(self, loss: LinkLoss, jitter_rng: np.random.Generator) -> None:
        self.loss = loss
        self.jitter_rng = jitter_rng
        self.fading_rng: np.random.Generator | None = None
        self.bit_rng: np.random.Generator | None = None


_resolution_order = attrgetter("delivery", "frame.sender", "frame.seq")
# Plain ints for the event rows built per frame (the same values numpy stores for the enum members).
_DELIVERY, _DROP, _NONE = int(ModemEventKind.DELIVERY), int(ModemEventKind.DROP), int(DropReason.NONE)


def _overlap(a0: float, a1: float, b0: float, b1: float) -> bool:
    # Half-open intervals; a zero-length reception (no airtime) overlaps nothing.
    return max(a0, b0) < min(a1, b1)


def _chunks(a: float, d: float, overlaps: list[tuple[float, float, float]]) -> list[tuple[float, float]]:
    """The reception [a, d) cut where the interference changes: (fraction of the frame, interference
    power) per piece, from the overlapping receptions' clipped (start, end, power)."""
    cuts = sorted({a, d, *(s for s, _, _ in overlaps), *(e for _, e, _ in overlaps)})
    span = d - a
    out = []
    for lo, hi in pairwise(cuts):
        if hi <= lo:
            continue
        mid = 0.5 * (lo + hi)
        power = sum(p for s, e, p in overlaps if s <= mid < e)
        out.append(((hi - lo) / span, power))
    return out


class Modem:
    """The modem one agent runs: transmits its own pose frames and resolves the frames it hears.

    `address` is this vehicle's modem address, `addresses` all addresses of the mission (frames from
    others are rejected), `seed` the mission seed (>= 0). `late_bound_s` is for realtime runs only:
    a frame ingested after the call that should have resolved it is still delivered, at the next
    call, unless it is more than `late_bound_s` past its delivery time, in which case it is dropped
    as LATE (None: never dropped as late).
    """

    def __init__(self, address: int, addresses: Sequence[int], params: ChannelParams, seed: int,
                 tdma: TdmaSchedule | None, *, late_bound_s: float | None = None) -> None:
        if address not in addresses:
            raise ConfigError("address", f"{address} is not one of the mission's addresses {list(addresses)}")
        if not (isinstance(seed, int) and seed >= 0):
            raise ConfigError("seed", f"must be an integer >= 0 (got {seed!r})")
        if late_bound_s is not None and not late_bound_s >= 0.0:
            raise ConfigError("late_bound_s", f"must be >= 0 or None (got {late_bound_s!r})")
        self.address = address
        self.params = params
        self.tdma = tdma
        self.late_bound_s = late_bound_s
        self.stats = ModemStats()
        self._airtime = params.airtime_s
        # Read for every frame heard: copied out of `params` once.
        self._sound_speed = params.sound_speed
        self._jitter_s = params.jitter_s
        self._max_range = params.max_range
        self._links = {
            sender: _Link(LinkLoss(params.loss, link_rng(seed, sender, address, PURPOSE_LOSS)),
                          link_rng(seed, sender, address, PURPOSE_JITTER))
            for sender in addresses if sender != address
        }
        self._phys: PhysicalLink | None = None
        self._link_rows: list[tuple[float, int, int, int, int, float, float, float]] = []
        if params.propagation is not None:
            self._phys = PhysicalLink(params)
            for sender, link in self._links.items():
                link.fading_rng = link_rng(seed, sender, address, PURPOSE_FADING)
                link.bit_rng = link_rng(seed, sender, address, PURPOSE_BIT_ERRORS)
        self._seq = 0
        self._busy_until = -math.inf
        self._own_tx: list[tuple[float, float]] = []
        self._pending: list[_Reception] = []
        self._recent: list[_Reception] = []  # resolved receptions that may still overlap others
        self._next_due = math.inf
        self._last_now = -math.inf
        self._horizon = -math.inf
        self._events: list[tuple[float, int, int, int, int, int, float, float, float]] = []
        # Cache of the next TDMA slot: valid for any t_prev in [_slot_from, _next_slot).
        self._slot_from = math.inf
        self._next_slot = math.inf

    # -- transmitting ----------------------------------------------------------------------------

    def tx_due(self, t_prev: float, t_now: float) -> bool:
        """Whether to transmit at the control tick `t_now` (the previous tick was `t_prev`).

        With TDMA, a transmission happens at the first control tick at or after its scheduled time
        (t_prev < scheduled <= t_now), so it lags the schedule by less than one tick. Pass
        t_prev = t_now - dt at every tick, the first one included: `lookahead.first_tx_tick` assumes
        it. Without TDMA, every tick. Either way, never while the previous frame is still being sent.
        """
        if t_now < self._busy_until - TIME_EPS_S:
            return False
        tdma = self.tdma
        if tdma is None:
            return True
        if not (self._slot_from <= t_prev and t_prev + TIME_EPS_S < self._next_slot):
            self._next_slot = tdma.next_tx_time_after(self.address, t_prev)
            self._slot_from = t_prev
        return self._next_slot <= t_now + TIME_EPS_S

    def transmit(self, pose: Pose, t: float, origin: tuple[float, float, float] | None = None) -> bytes:
        """Encode `pose` as this modem's next frame sent at time `t`; marks the modem busy for the
        frame's airtime (half-duplex) and logs a TX event. `origin`: where the sender really is, if
        `pose` is only its estimate (`AcousticFrame.origin`)."""
        seq = self._seq & 0xFFFF
        data = AcousticFrame(self.address, seq, t, pose.x, pose.y, pose.z, pose.psi, origin).encode()
        self._seq += 1
        self._busy_until = t + self._airtime
        if self._airtime > 0.0:
            self._own_tx.append((t, self._busy_until))
            self._prune()
        self.stats.sent += 1
        self._events.append((t, ModemEventKind.TX, DropReason.NONE, self.address, -1, seq, t, math.nan,
                             self._airtime))
        return data

    # -- receiving -------------------------------------------------------------------------------

    def ingest_frame(self, frame: AcousticFrame, now: float, own_x: float, own_y: float,
                     own_z: float) -> float | None:
        """Take a frame heard on the medium at time `now`, the receiver being at (own_x, own_y, own_z).

        Its arrival and delivery times and its link's random draws are fixed now, so the caller must
        ingest each sender's frames in seq order (draws come from one stream per link, so the order
        across senders does not matter). The caller also picks the receiver's position: the agent
        uses its position one tick after the frame was sent, whenever it ingests it. Returns the
        delivery time (None for an own echo, which is ignored). Raises MessageError for an unknown
        sender.
        """
        sender = frame.sender
        if sender == self.address:
            return None
        link = self._links.get(sender)
        if link is None:
            self.stats.rejected_malformed += 1
            raise MessageError(f"acoustic frame from unknown modem address {sender}")
        origin = frame.origin  # sound travels from where the sender is, not where it thinks it is
        if origin is None:
            distance = math.hypot(frame.x - own_x, frame.y - own_y, frame.z - own_z)
        else:
            distance = math.hypot(origin[0] - own_x, origin[1] - own_y, origin[2] - own_z)
        t_tx = frame.t_tx
        arrival = t_tx
        if self._sound_speed is not None:
            arrival += distance / self._sound_speed
        if self._jitter_s > 0.0:
            arrival += link.jitter_rng.random() * self._jitter_s
        loss = link.loss.draw()
        delivery = arrival + self._airtime
        max_range = self._max_range
        heard = max_range is None or distance <= max_range
        # Late: an earlier deliver_due call promised to know it (it was sent before that call's
        # horizon) and would already have resolved it (realtime transport lag).
        late = delivery <= self._last_now + TIME_EPS_S and t_tx < self._horizon - TIME_EPS_S
        late_drop = late and self.late_bound_s is not None and now - delivery > self.late_bound_s
        if late and not late_drop:
            self.stats.late += 1
        phys = self._phys
        if phys is None:
            self._pending.append(_Reception(frame, arrival, delivery, heard, loss, late_drop))
        else:
            assert link.fading_rng is not None and link.bit_rng is not None  # a physical link's
            level = phys.received_level_db(distance, phys.fading_db(link.fading_rng))
            self._pending.append(_PhysReception(frame, arrival, delivery, heard, loss, late_drop, distance,
                                                10.0 ** (0.1 * level), level - phys.noise_db,
                                                link.bit_rng.random()))
        if delivery < self._next_due:
            self._next_due = delivery
        return delivery

    def deliver_due(self, now: float, heard_until: float | None = None) -> list[Delivery]:
        """Resolve every ingested frame due at `now`: delivery time <= now and sent before now.

        Returns the deliveries ordered by (delivery time, sender, seq) and logs DELIVERY and DROP
        events. Precondition (see the module docstring): every frame sent before `heard_until`
        (default `now`) has been ingested. A due frame that a still-unknown frame could overlap
        (its reception ends after `heard_until`) waits for a later call; `stats.deferred` counts them.
        """
        self._last_now = now
        horizon = self._horizon = now if heard_until is None else heard_until
        if now + TIME_EPS_S < self._next_due:
            return []
        ready: list[_Reception] = []
        waiting: list[_Reception] = []
        due_by, sent_before = now + TIME_EPS_S, now - TIME_EPS_S
        safe_until = horizon + TIME_EPS_S if self._airtime > 0.0 else math.inf
        for rec in self._pending:
            if rec.delivery <= due_by and rec.frame.t_tx < sent_before:
                if rec.delivery <= safe_until or not rec.heard:
                    ready.append(rec)
                    continue
                if not rec.deferred:
                    rec.deferred = True
                    self.stats.deferred += 1
            waiting.append(rec)
        self._pending = waiting
        self._next_due = min(rec.delivery for rec in waiting) if waiting else math.inf
        if not ready:
            return []
        if len(ready) > 1:
            ready.sort(key=_resolution_order)
        deliveries = []
        outcome = self._outcome if self._phys is None else self._physical_outcome
        events = self._events
        stats = self.stats
        address, airtime = self.address, self._airtime
        for rec in ready:
            reason = outcome(rec, ready)
            frame = rec.frame
            if reason == _NONE:
                deliveries.append(Delivery(frame, rec.delivery))
                stats.delivered += 1
                events.append((rec.delivery, _DELIVERY, _NONE, frame.sender, address,
                               frame.seq, frame.t_tx, rec.delivery - frame.t_tx, airtime))
            else:
                stats.dropped[reason] += 1
                events.append((rec.delivery, _DROP, reason, frame.sender, address,
                               frame.seq, frame.t_tx, math.nan, airtime))
        if self._airtime > 0.0:
            self._recent.extend(rec for rec in ready if rec.heard)
            self._prune()
        return deliveries

    def _outcome(self, rec: _Reception, ready: list[_Reception]) -> int:
        """The DropReason of a resolved reception (NONE: delivered)."""
        if not rec.heard:
            return DropReason.OUT_OF_RANGE
        if self._airtime > 0.0:
            a, d = rec.arrival, rec.delivery
            for start, end in self._own_tx:
                if _overlap(a, d, start, end):
                    return DropReason.HALF_DUPLEX
            if self._interferers(rec, ready):
                return DropReason.COLLISION
        if rec.loss != DropReason.NONE:
            return rec.loss
        if rec.late_drop:
            return DropReason.LATE
        return DropReason.NONE

    def _interferers(self, rec: _Reception, ready: list[_Reception]) -> list[_Reception]:
        """The heard receptions of other senders that overlap `rec` in time (`_overlap`)."""
        a, d = rec.arrival, rec.delivery
        if not a < d:
            return []
        sender = rec.frame.sender
        # `_overlap(a, d, o.arrival, o.delivery)` written out, given a < d: every reception resolved is
        # compared with every one held, and with 16 vehicles on TDMA the calls took a tenth of a tick.
        return [o for o in chain(self._recent, ready, self._pending)
                if o.arrival < d and a < o.delivery and o.arrival < o.delivery and o.heard
                and o.frame.sender != sender]

    def _physical_outcome(self, rec: _Reception, ready: list[_Reception]) -> int:
        """`_outcome` on a physical channel (module docstring), logging the reception's link row."""
        rec = cast(_PhysReception, rec)  # every reception of a physical modem is one
        reason, sinr = self._physics(rec, ready, cast(PhysicalLink, self._phys))
        frame = rec.frame
        self._link_rows.append((rec.delivery, frame.sender, self.address, frame.seq, reason, rec.distance,
                                rec.snr_db, sinr))
        return reason

    def _physics(self, rec: _PhysReception, ready: list[_Reception], phys: PhysicalLink) -> tuple[int, float]:
        """(DropReason, worst SINR in dB) of a reception on a physical channel."""
        if not rec.heard:
            return DropReason.OUT_OF_RANGE, math.nan
        a, d = rec.arrival, rec.delivery
        chunks = [(1.0, 0.0)]
        if self._airtime > 0.0:
            for start, end in self._own_tx:
                if _overlap(a, d, start, end):
                    return DropReason.HALF_DUPLEX, math.nan
            overlaps = [(max(a, o.arrival), min(d, o.delivery), cast(_PhysReception, o).power)
                        for o in self._interferers(rec, ready)]
            if overlaps:
                chunks = _chunks(a, d, overlaps)
        clean, _ = phys.frame_survival(rec.power, ((1.0, 0.0),))
        survive, worst = (clean, rec.snr_db) if len(chunks) == 1 and chunks[0][1] == 0.0 \
            else phys.frame_survival(rec.power, chunks)
        if rec.snr_db < phys.threshold_db:
            return DropReason.BELOW_THRESHOLD, worst
        if rec.u >= survive:
            return (DropReason.INTERFERENCE if rec.u < clean else DropReason.BIT_ERRORS), worst
        if rec.loss != DropReason.NONE:
            return rec.loss, worst
        if rec.late_drop:
            return DropReason.LATE, worst
        return DropReason.NONE, worst

    def _prune(self) -> None:
        # Keep what may still overlap a pending reception or one not yet ingested (those were sent at
        # or after the horizon; late realtime frames up to late_bound_s before it).
        cutoff = min(self._horizon, min((rec.arrival for rec in self._pending), default=math.inf))
        cutoff -= self.late_bound_s or 0.0
        self._own_tx = [iv for iv in self._own_tx if iv[1] > cutoff]
        self._recent = [rec for rec in self._recent if rec.delivery > cutoff]

    # -- telemetry -------------------------------------------------------------------------------

    def pending_from(self, sender: int) -> list[float]:
        """Delivery times of the frames from `sender` ingested but not resolved yet."""
        return [rec.delivery for rec in self._pending if rec.frame.sender == sender]

    def drain_link_quality(self) -> np.ndarray:
        """LINK_DTYPE rows of the receptions resolved since the last call, ordered by time (always
        empty on a statistical channel)."""
        if not self._link_rows:
            return np.empty(0, dtype=LINK_DTYPE)
        rows = sorted(self._link_rows, key=itemgetter(0))
        self._link_rows = []
        return np.array(rows, dtype=LINK_DTYPE)

    def drain_events(self) -> np.ndarray:
        """MODEM_EVENT_DTYPE rows logged since the last call, ordered by event time."""
        if not self._events:
            return np.empty(0, dtype=MODEM_EVENT_DTYPE)
        events = sorted(self._events, key=itemgetter(0))
        self._events = []
        return np.array(events, dtype=MODEM_EVENT_DTYPE)
