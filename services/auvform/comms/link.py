"""The physical link budget: from a range to an SNR, a bit error rate and a frame's fate.

`PhysicalLink` precomputes, once per channel, everything that depends only on the parameters (the
absorption coefficient, the band noise level, the Eb/N0 offset), so that a frame costs a log10,
an erfc and an expm1 (`auvform.comms.acoustics`, `auvform.comms.phy` for the formulas and their
sources):

    SNR (dB)   = SL - TL(r) + fading - NL          TL = k 10 log10 r + a r,  NL over the band
    Eb/N0 (dB) = SINR + offset                     offset = processing gain (+ 10 log10 B/R)
    FER        = 1 - (1 - BER(Eb/N0))^bits         bits = the frame's FRAME_BITS

A reception whose SNR is below the detection threshold is not detected; one that overlaps others
is judged chunk by chunk (DESERT's `CHUNK` interference model in `UnderwaterPhysical::endRx`): over
each stretch of the frame the interference is constant, the SINR is signal / (noise + the power of
the receptions heard then), and the frame survives when every chunk does. `frame_survival` returns
the probability; the modem compares it with one uniform draw per frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from auvform.comms import acoustics, phy
from auvform.comms.params import ChannelParams, PropagationParams
from auvform.messages import FRAME_BITS


@dataclass(frozen=True)
class BudgetRow:
    """The link budget at one range (what `auvsim link-budget --json` prints)."""

    range_m: float
    tl_db: float
    nl_db: float
    snr_db: float
    ber: float
    fer: float
    delay_s: float


class PhysicalLink:
    """The physical model of a channel whose `propagation.model` is physical."""

    def __init__(self, channel: ChannelParams, frame_bits: int = FRAME_BITS) -> None:
        prop = channel.propagation
        if prop is None:
            raise ValueError("PhysicalLink needs a channel with propagation.model: physical")
        self.channel = channel
        self.prop: PropagationParams = prop
        m = prop.modem
        w = prop.water
        self.bits = frame_bits
        self.modulation = m.modulation
        self.source_level_db = m.source_level_db
        self.threshold_db = m.detection_threshold_db
        self.spreading = prop.spreading
        self.alpha_db_per_m = float(acoustics.absorption_db_per_km(
            prop.absorption, m.carrier_hz, w.temperature_c, w.salinity_ppt, w.depth_m, w.ph)) / 1000.0
        low, high = m.carrier_hz - 0.5 * m.bandwidth_hz, m.carrier_hz + 0.5 * m.bandwidth_hz
        if prop.noise.model == "flat":
            self.noise_db = acoustics.flat_band_noise_db(prop.noise.level_db, m.bandwidth_hz)
        else:
            n = prop.noise
            self.noise_db = acoustics.band_noise_db(
                lambda f: float(acoustics.four_component_noise_psd_db(f, n.shipping, n.wind_mps)), low, high)
        self.noise_power = 10.0 ** (0.1 * self.noise_db)
        self.ebn0_offset_db = phy.ebn0_offset_db(m.ebn0, m.bandwidth_hz, channel.bit_rate,
                                                 m.processing_gain_db)
        self.rician_k = prop.fading.rician_k

    # -- one frame (the modem's path) ------------------------------------------------------------

    def tl_db(self, range_m: float) -> float:
        """Transmission loss (dB) at `range_m` (clamped to 1 m)."""
        r = range_m if range_m > 1.0 else 1.0
        return self.spreading * 10.0 * math.log10(r) + self.alpha_db_per_m * r

    def received_level_db(self, range_m: float, fading_db: float = 0.0) -> float:
        """Received signal level (dB re 1 uPa)."""
        return self.source_level_db - self.tl_db(range_m) + fading_db

    def fading_db(self, rng: np.random.Generator) -> float:
        """One frame's fading gain (dB) drawn from `rng` (0 without fading; no draw then)."""
        k = self.rician_k
        return 0.0 if k is None else phy.rician_gain_db(rng, k)

    def chunk_fer(self, sinr_db: float, bits: float) -> float:
        """Frame error rate of `bits` bits received at `sinr_db`."""
        b = phy.ber_scalar(self.modulation, sinr_db + self.ebn0_offset_db)
        return phy.frame_error_rate_scalar(b, bits)

    def frame_survival(self, signal_power: float,
                       chunks: Sequence[tuple[float, float]]) -> tuple[float, float]:
        """(probability that the frame is decoded, worst SINR in dB) for a reception of received power
        `signal_power` (linear, uPa^2) whose airtime splits into `chunks` of (fraction of the frame,
        interference power). Zero if any chunk is below the detection threshold."""
        noise = self.noise_power
        sinrs = [(fraction, 10.0 * math.log10(signal_power / (noise + interference)))
                 for fraction, interference in chunks]
        worst = min(s for _, s in sinrs)
        if worst < self.threshold_db:
            return 0.0, worst
        survive = 1.0
        for fraction, sinr_db in sinrs:
            survive *= 1.0 - self.chunk_fer(sinr_db, self.bits * fraction)
        return survive, worst

    # -- the budget (link-budget command, tests, sizing) -----------------------------------------

    def snr_db(self, range_m: float | np.ndarray) -> float | np.ndarray:
        """Mean SNR (dB, no fading) at `range_m`."""
        tl = acoustics.transmission_loss_db(range_m, self.spreading, self.alpha_db_per_m * 1000.0)
        return self.source_level_db - tl - self.noise_db

    def delivery_probability(self, range_m: float) -> float:
        """Probability that a lone frame (no interference) sent over `range_m` is decoded, averaged
        over the fading: detected (SNR above threshold) and free of bit errors."""
        snr = float(self.snr_db(range_m))
        k = self.rician_k
        s = snr + (np.zeros(1) if k is None else _fading_quantiles_db(k))
        fer = phy.frame_error_rate(phy.ber(self.modulation, s + self.ebn0_offset_db), self.bits)
        ok = 1.0 - np.asarray(fer)
        ok = np.where(s >= self.threshold_db, ok, 0.0)
        return float(np.mean(ok))

    def budget(self, ranges_m: Sequence[float]) -> list[BudgetRow]:
        """The link budget at each range (no fading, no interference; `fer` from the mean SNR)."""
        rows = []
        for r in ranges_m:
            tl = float(acoustics.transmission_loss_db(r, self.spreading, self.alpha_db_per_m * 1000.0))
            snr = self.source_level_db - tl - self.noise_db
            b = float(phy.ber(self.modulation, snr + self.ebn0_offset_db))
            fer = float(phy.frame_error_rate(b, self.bits))
            rows.append(BudgetRow(range_m=float(r), tl_db=tl, nl_db=self.noise_db, snr_db=snr, ber=b, fer=fer,
                                  delay_s=self.channel.propagation_delay_s(float(r))))
        return rows


_QUANTILES: dict[float, np.ndarray] = {}


def _fading_quantiles_db(k: float, samples: int = 2001) -> np.ndarray:
    """Equally likely fading power gains (dB) of a Rician(k) channel with unit mean power."""
    cached = _QUANTILES.get(k)
    if cached is not None:
        return cached
    qs = (np.arange(samples) + 0.5) / samples
    if k == 0.0:
        gains = -np.log1p(-qs)
    else:
        from scipy.stats import ncx2

        # |h|^2 (K+1) * 2 is non-central chi-square with 2 degrees of freedom and non-centrality 2K.
        gains = ncx2.ppf(qs, df=2, nc=2.0 * k) * (0.5 / (k + 1.0))
    out = 10.0 * np.log10(np.maximum(gains, 1e-30))
    _QUANTILES[k] = out
    return out
