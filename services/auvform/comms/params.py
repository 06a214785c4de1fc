"""Parameters of the acoustic channel (the mission's `channel:` section) and modem presets.

Every class is a frozen dataclass validated on construction; errors name the field relative to the
class (e.g. `tdma.slot_s`), and the mission loader prefixes the path (`channel.tdma.slot_s`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from auvform.errors import ConfigError
from auvform.messages import FRAME_BITS
from auvform.validation import default_of, only_with, require, shown

LOSS_MODELS = ("none", "bernoulli", "gilbert_elliott")


def _require_probability(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
        raise ConfigError(name, f"must be a probability in [0, 1] (got {shown(value)})")


def _require_positive(name: str, value: float | None, *, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
        raise ConfigError(name, f"must be a finite number > 0 (got {shown(value)})")


def _require_non_negative(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
        raise ConfigError(name, f"must be a finite number >= 0 (got {shown(value)})")


@dataclass(frozen=True)
class LossParams:
    """Random frame loss on each link (sender -> receiver), independent between links.

    `model`: "none"; "bernoulli" (each frame lost with probability `p`); or "gilbert_elliott", a
    two-state Markov chain advanced once per frame on the link: in the good state a frame is lost
    with probability `loss_good`, in the bad state with `loss_bad`; after each frame the chain moves
    good -> bad with `p_good_to_bad` and bad -> good with `p_bad_to_good`.
    """

    model: str = "none"
    p: float = 0.0
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_good: float = 0.0
    loss_bad: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in LOSS_MODELS:
            raise ConfigError("model", f"must be one of {', '.join(LOSS_MODELS)} (got {shown(self.model)})")
        for name in ("p", "p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad"):
            _require_probability(name, getattr(self, name))
        ge = ("gilbert_elliott",)
        only_with(self, "model", {"p": ("bernoulli",), "p_good_to_bad": ge, "p_bad_to_good": ge,
                                  "loss_good": ge, "loss_bad": ge})
        if self.model == "gilbert_elliott" and self.p_bad_to_good == 0.0 and self.p_good_to_bad > 0.0:
            raise ConfigError("p_bad_to_good", "must be > 0 for gilbert_elliott: the bad state would "
                              "never end (got 0.0)")

    @property
    def stationary_bad(self) -> float:
        """Long-run fraction of frames sent while the Gilbert-Elliott chain is in the bad state."""
        total = self.p_good_to_bad + self.p_bad_to_good
        return self.p_good_to_bad / total if total > 0.0 else 0.0

    @property
    def mean_loss(self) -> float:
        """Long-run fraction of frames this model loses (the analytic stationary value)."""
        if self.model == "bernoulli":
            return self.p
        if self.model == "gilbert_elliott":
            bad = self.stationary_bad
            return bad * self.loss_bad + (1.0 - bad) * self.loss_good
        return 0.0


@dataclass(frozen=True)
class TdmaParams:
    """Time-division access: each vehicle in `order` owns one slot of `slot_s` per cycle and
    transmits `guard_s` after its slot starts. `order` lists vehicle ids (None: mission order);
    vehicles left out of the order never transmit (pure listeners)."""

    slot_s: float
    guard_s: float = 0.0
    order: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        _require_positive("slot_s", self.slot_s)
        _require_non_negative("guard_s", self.guard_s)
        if self.guard_s >= self.slot_s:
            raise ConfigError("guard_s", f"must be shorter than slot_s = {self.slot_s} s "
                              f"(got {self.guard_s})")
        if self.order is not None:
            if not isinstance(self.order, tuple):
                object.__setattr__(self, "order", tuple(self.order))
            if not self.order:
                raise ConfigError("order", "must name at least one vehicle (or be omitted)")
            if len(set(self.order)) != len(self.order):
                raise ConfigError("order", f"lists a vehicle twice (got {list(self.order)})")


def _require_range(name: str, value: float, low: float, high: float, unit: str = "") -> None:
    if not (isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
            and low <= value <= high):
        raise ConfigError(name, f"must be a number in [{low:g}, {high:g}]{unit} (got {shown(value)})")


def _require_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ConfigError(name, f"must be one of {', '.join(choices)} (got {shown(value)})")


@dataclass(frozen=True)
class WaterParams:
    """The water the link crosses: temperature (deg C), salinity (ppt), depth (m) and pH, as the
    sound speed (Mackenzie) and absorption (Schulkin-Marsh, Francois-Garrison) formulas take them.
    Bounds: the ranges those formulas are fitted over, widened to what a user may plausibly set."""

    temperature_c: float = 25.0
    salinity_ppt: float = 35.0
    depth_m: float = 20.0
    ph: float = 8.0

    def __post_init__(self) -> None:
        _require_range("temperature_c", self.temperature_c, -2.0, 40.0, " deg C")
        _require_range("salinity_ppt", self.salinity_ppt, 0.0, 45.0, " ppt")
        _require_range("depth_m", self.depth_m, 0.0, 11000.0, " m")
        _require_range("ph", self.ph, 6.0, 9.0)


@dataclass(frozen=True)
class NoiseParams:
    """Ambient noise: `four_component` (turbulence, `shipping` activity in [0, 1], `wind_mps`,
    thermal; DESERT's spectrum) or `flat` (`level_db` dB re 1 uPa/sqrt(Hz), UnetStack's
    noiseLevel). Either is integrated over the modem's band (`auvform.comms.acoustics`)."""

    model: str = "four_component"
    shipping: float = 0.5
    wind_mps: float = 0.0
    level_db: float = 60.0

    def __post_init__(self) -> None:
        from auvform.comms.acoustics import NOISE_MODELS

        _require_choice("model", self.model, NOISE_MODELS)
        _require_probability("shipping", self.shipping)
        _require_range("wind_mps", self.wind_mps, 0.0, 60.0, " m/s")
        _require_range("level_db", self.level_db, -50.0, 200.0, " dB re 1 uPa/sqrt(Hz)")
        only_with(self, "model", {"shipping": ("four_component",), "wind_mps": ("four_component",),
                                  "level_db": ("flat",)})


@dataclass(frozen=True)
class ModemPhyParams:
    """The modem's signal: `carrier_hz`, `bandwidth_hz` (at most the carrier), `source_level_db`
    (dB re 1 uPa at 1 m), `modulation` (bpsk, bfsk), `ebn0` (how Eb/N0 follows from the SNR: `snr`
    as DESERT and UnetStack, or `bandwidth_ratio`: SNR + 10 log10(B/R)), `processing_gain_db`
    (spreading/coding gain added to Eb/N0) and `detection_threshold_db` (a frame whose SNR, or SINR
    anywhere in it, is below this is not detected/loses sync: DESERT's AcquisitionThreshold_dB_)."""

    carrier_hz: float = 25000.0
    bandwidth_hz: float = 5000.0
    source_level_db: float = 135.0
    modulation: str = "bpsk"
    ebn0: str = "snr"
    processing_gain_db: float = 0.0
    detection_threshold_db: float = 10.0

    def __post_init__(self) -> None:
        from auvform.comms.phy import EBN0_MODELS, MODULATIONS

        _require_range("carrier_hz", self.carrier_hz, 10.0, 1.0e6, " Hz")
        _require_positive("bandwidth_hz", self.bandwidth_hz)
        if self.bandwidth_hz > self.carrier_hz:
            raise ConfigError("bandwidth_hz", f"must not exceed the carrier frequency {self.carrier_hz:g} Hz "
                              f"(got {shown(self.bandwidth_hz)})")
        _require_range("source_level_db", self.source_level_db, 0.0, 250.0, " dB re 1 uPa at 1 m")
        _require_choice("modulation", self.modulation, MODULATIONS)
        _require_choice("ebn0", self.ebn0, EBN0_MODELS)
        _require_range("processing_gain_db", self.processing_gain_db, -20.0, 60.0, " dB")
        _require_range("detection_threshold_db", self.detection_threshold_db, -30.0, 60.0, " dB")


@dataclass(frozen=True)
class FadingParams:
    """Per-frame fading of the received power: `none`, `rician` with factor `k` (UnetStack's
    ricianK), or `rayleigh` (k = 0)."""

    model: str = "none"
    k: float = 10.0

    def __post_init__(self) -> None:
        from auvform.comms.phy import FADING_MODELS

        _require_choice("model", self.model, FADING_MODELS)
        _require_range("k", self.k, 0.0, 1000.0)
        only_with(self, "model", {"k": ("rician",)})

    @property
    def rician_k(self) -> float | None:
        """The Rician factor drawn with (0 for Rayleigh), None without fading."""
        if self.model == "none":
            return None
        return 0.0 if self.model == "rayleigh" else self.k


PROPAGATION_MODELS = ("statistical", "physical")


@dataclass(frozen=True)
class PropagationParams:
    """How a frame's fate follows from the link (the mission's `channel.propagation`).

    `model: statistical` (the default) is the dial of `loss` alone: range matters only through
    `max_range` and any overlap is a collision. `model: physical` computes each reception's SNR from
    the range (transmission loss `spreading` k 10 log10 r + `absorption`, ambient `noise`, the
    `modem`'s source level and band, `fading`); the frame is lost below the detection threshold or
    by its frame error rate, and overlapping receptions add to the noise (SINR) instead of always
    colliding. `sound_speed: mackenzie` sets `channel.sound_speed` from the `water` (Mackenzie
    1981); `constant` keeps it. See `auvform.comms.acoustics` and `auvform.comms.phy`.
    """

    model: str = "statistical"
    sound_speed: str = "constant"
    water: WaterParams = field(default_factory=WaterParams)
    spreading: float = 1.5
    absorption: str = "thorp"
    noise: NoiseParams = field(default_factory=NoiseParams)
    modem: ModemPhyParams = field(default_factory=ModemPhyParams)
    fading: FadingParams = field(default_factory=FadingParams)

    def __post_init__(self) -> None:
        from auvform.comms.acoustics import ABSORPTION_MODELS, SOUND_SPEED_MODELS

        _require_choice("model", self.model, PROPAGATION_MODELS)
        _require_choice("sound_speed", self.sound_speed, SOUND_SPEED_MODELS)
        _require_range("spreading", self.spreading, 0.5, 3.0)
        _require_choice("absorption", self.absorption, ABSORPTION_MODELS)
        # The statistical model is the loss dial alone: none of the physical model's fields is read.
        physical_only = ("sound_speed", "water", "spreading", "absorption", "noise", "modem", "fading")
        only_with(self, "model", {name: ("physical",) for name in physical_only})
        require(self.sound_speed == "mackenzie" or self.absorption in ("schulkin_marsh", "francois_garrison")
                or self.water == default_of(self, "water"), "water",
                "only used with sound_speed: mackenzie or absorption: schulkin_marsh or francois_garrison "
                f"(sound_speed is {self.sound_speed}, absorption is {self.absorption})")

    @property
    def physical(self) -> bool:
        """Whether frames fare by the physical link model (range, noise, interference), not by statistics."""
        return self.model == "physical"


@dataclass(frozen=True)
class ChannelParams:
    """The acoustic channel every receiver's modem simulates.

    `sound_speed` (m/s; None: no propagation delay), `bit_rate` (bit/s; None: zero airtime),
    `preamble_s` (fixed airtime added to each frame), `jitter_s` (extra delay uniform in
    [0, jitter_s]), `max_range` (m; None: unlimited), `tdma` (None: every vehicle transmits at every
    control tick), `loss` and `propagation` (None: the statistical model; see PropagationParams).
    """

    sound_speed: float | None = 1500.0
    bit_rate: float | None = None
    preamble_s: float = 0.0
    jitter_s: float = 0.0
    max_range: float | None = None
    tdma: TdmaParams | None = None
    loss: LossParams = field(default_factory=LossParams)
    propagation: PropagationParams | None = None

    def __post_init__(self) -> None:
        prop = self.propagation
        if prop is not None and not prop.physical:
            # The statistical model is the absence of a physical one: one representation, so that
            # missions that spell out the default resolve (and log) exactly as those that do not.
            object.__setattr__(self, "propagation", None)
        elif prop is not None and prop.sound_speed == "mackenzie":
            from auvform.comms.acoustics import mackenzie_sound_speed

            w = prop.water
            object.__setattr__(self, "sound_speed",
                               round(mackenzie_sound_speed(w.temperature_c, w.salinity_ppt, w.depth_m), 3))
        _require_positive("sound_speed", self.sound_speed, allow_none=True)
        _require_positive("bit_rate", self.bit_rate, allow_none=True)
        prop = self.propagation
        if prop is not None and prop.modem.ebn0 == "bandwidth_ratio" and self.bit_rate is None:
            raise ConfigError("propagation.modem.ebn0", "bandwidth_ratio needs channel.bit_rate (Eb/N0 = SNR "
                              "+ 10 log10(bandwidth / bit rate)); set one or use ebn0: snr")
        _require_non_negative("preamble_s", self.preamble_s)
        _require_non_negative("jitter_s", self.jitter_s)
        _require_positive("max_range", self.max_range, allow_none=True)
        if self.tdma is not None and self.tdma.guard_s + self.airtime_s >= self.tdma.slot_s:
            raise ConfigError("tdma.slot_s", f"must exceed guard_s + airtime = {self.tdma.guard_s} + "
                              f"{self.airtime_s:.4g} s (got {self.tdma.slot_s})")

    @classmethod
    def perfect(cls) -> ChannelParams:
        """The paper's assumption: every pose arrives at the next control tick, never lost."""
        return cls(sound_speed=None, bit_rate=None)

    @property
    def airtime_s(self) -> float:
        """How long one pose frame occupies the medium."""
        bits = FRAME_BITS / self.bit_rate if self.bit_rate is not None else 0.0
        return bits + self.preamble_s

    def propagation_delay_s(self, range_m: float) -> float:
        """Travel time of sound over `range_m` metres (0 without a sound speed)."""
        return range_m / self.sound_speed if self.sound_speed is not None else 0.0



# Figures of the WHOI Micro-Modem (PSK and FSK rates) and of DESERT Underwater's TDMA examples.
# Presets describe the modem and its TDMA plan only: loss and jitter belong to the experiment and
# default to none (override them).
_PRESETS: dict[str, ChannelParams] = {
    "perfect": ChannelParams.perfect(),
    # Micro-Modem 2 PSK, about 5 kbit/s: a 26-byte frame takes 42 ms; short slots suffice.
    "micromodem_psk": ChannelParams(bit_rate=5000.0, tdma=TdmaParams(slot_s=1.0, guard_s=0.2)),
    # FSK at 600 bit/s (0.35 s per frame): DESERT-like 1.5 s slots (6 s frames for 4 nodes), 0.6 s guard.
    "fsk_600": ChannelParams(bit_rate=600.0, tdma=TdmaParams(slot_s=1.5, guard_s=0.6)),
    # FH-FSK at 80 bit/s (2.6 s per frame): the slot must hold guard + airtime, so 3.5 s with 0.8 s guard.
    "fsk_80": ChannelParams(bit_rate=80.0, tdma=TdmaParams(slot_s=3.5, guard_s=0.8)),
    # Physical channels (propagation.model: physical). Values the sources fix are theirs; the
    # others are our choices, named as such.
    # UnetStack's BasicAcousticChannel defaults (docs, "Channel models"): 25 kHz carrier, 4096 Hz
    # band, spreading 2, 25 degC, 35 ppt, flat noise 60 dB re 1 uPa/sqrt(Hz), 20 m water, Rician
    # K = 10, processing gain 0 dB, Schulkin-Marsh absorption and Mackenzie sound speed (Urick
    # model). Ours: 185 dB source level, 2400 bit/s (the DATA rate of UnetStack's HalfDuplexModem
    # examples), a 3 dB detection threshold standing in for its pfa-based detector, and the
    # micromodem_psk TDMA plan.
    "unetstack_basic": ChannelParams(
        bit_rate=2400.0, tdma=TdmaParams(slot_s=1.0, guard_s=0.2),
        propagation=PropagationParams(
            model="physical", sound_speed="mackenzie",
            water=WaterParams(temperature_c=25.0, salinity_ppt=35.0, depth_m=20.0),
            spreading=2.0, absorption="schulkin_marsh", noise=NoiseParams(model="flat", level_db=60.0),
            modem=ModemPhyParams(carrier_hz=25000.0, bandwidth_hz=4096.0, source_level_db=185.0,
                                 modulation="bpsk", ebn0="snr", processing_gain_db=0.0,
                                 detection_threshold_db=3.0),
            fading=FadingParams(model="rician", k=10.0))),
    # DESERT Underwater's AUV sample: 25 kHz, 5 kHz band, 4800 bit/s, 135 dB source level, practical
    # spreading 1.5, shipping 0.5, wind 0, Thorp, BPSK with Eb/N0 = SNR. Ours: a 5 dB acquisition
    # threshold (DESERT's samples use 4-15 dB), 1500 m/s, no fading, the micromodem_psk TDMA plan.
    "desert_bpsk": ChannelParams(
        sound_speed=1500.0, bit_rate=4800.0, tdma=TdmaParams(slot_s=1.0, guard_s=0.2),
        propagation=PropagationParams(
            model="physical", spreading=1.5, absorption="thorp",
            noise=NoiseParams(model="four_component", shipping=0.5, wind_mps=0.0),
            modem=ModemPhyParams(carrier_hz=25000.0, bandwidth_hz=5000.0, source_level_db=135.0,
                                 modulation="bpsk", ebn0="snr", detection_threshold_db=5.0))),
    # A WHOI Micro-Modem-like PSK link (our figures, not the vendor's): band B around 25 kHz, 5 kHz
    # wide, about 5 kbit/s PSK, Francois-Garrison absorption, spherical spreading, a moderately noisy
    # sea (shipping 0.5, wind 5 m/s), Eb/N0 from the bandwidth ratio, 7 dB detection threshold,
    # Rician K = 10, and a 175 dB source level: below the transducer's nominal level, standing in for
    # the multipath this model leaves out, so that the cliff falls at the few km reported for the
    # Micro-Modem's PSK rates.
    "micromodem_phy": ChannelParams(
        bit_rate=5000.0, tdma=TdmaParams(slot_s=1.0, guard_s=0.2),
        propagation=PropagationParams(
            model="physical", sound_speed="mackenzie", spreading=2.0, absorption="francois_garrison",
            noise=NoiseParams(model="four_component", shipping=0.5, wind_mps=5.0),
            modem=ModemPhyParams(carrier_hz=25000.0, bandwidth_hz=5000.0, source_level_db=175.0,
                                 modulation="bpsk", ebn0="bandwidth_ratio", detection_threshold_db=7.0),
            fading=FadingParams(model="rician", k=10.0))),
}
PRESET_NAMES = tuple(_PRESETS)


PHYSICAL_PRESET_NAMES = tuple(n for n, p in _PRESETS.items() if p.propagation is not None)


def preset(name: str) -> ChannelParams:
    """A named channel configuration ("perfect", "micromodem_psk", "fsk_600", "fsk_80"; physical:
    "unetstack_basic", "desert_bpsk", "micromodem_phy")."""
    try:
        return _PRESETS[name]
    except KeyError:
        raise ConfigError("preset", f"unknown channel preset {shown(name)} "
                          f"(known: {', '.join(PRESET_NAMES)})") from None
