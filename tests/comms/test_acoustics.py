"""Sound speed, absorption and ambient noise against the published formulas, worked by hand."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from auvform.comms import acoustics


def test_mackenzie_matches_arlpy_doctests() -> None:
    # arlpy.uwa.soundspeed (Mackenzie 1981): 1539.1 m/s at 27 degC, 35 ppt, 10 m; 1534.6 at 25 degC, 20 m.
    assert acoustics.mackenzie_sound_speed(27.0, 35.0, 10.0) == pytest.approx(1539.1, abs=0.05)
    assert acoustics.mackenzie_sound_speed(25.0, 35.0, 20.0) == pytest.approx(1534.6, abs=0.05)
    # Fresher and colder water is slower (1.34 m/s per ppt, about 4.6 m/s per degC near 0).
    assert acoustics.mackenzie_sound_speed(5.0, 30.0, 0.0) < acoustics.mackenzie_sound_speed(25.0, 35.0, 0.0)


def test_thorp_by_hand_at_10_and_25_khz() -> None:
    # f = 25 kHz, f^2 = 625: 0.11*625/626 + 44*625/4725 + 2.75e-4*625 + 0.003
    #                      = 0.10982 + 5.82011 + 0.171875 + 0.003 = 6.10481 dB/km
    assert acoustics.thorp_db_per_km(25000.0) == pytest.approx(6.10481, abs=1e-4)
    # f = 10 kHz, f^2 = 100: 0.10891 + 1.04762 + 0.0275 + 0.003 = 1.18703 dB/km
    assert acoustics.thorp_db_per_km(10000.0) == pytest.approx(1.18703, abs=1e-4)


def test_schulkin_marsh_matches_arlpy_and_switches_to_thorp_browning_below_3_khz() -> None:
    # arlpy.uwa.absorption(50000) (Marsh & Schulkin, 27 degC, 35 ppt, 10 m): -9.21 dB over 1 km.
    assert acoustics.schulkin_marsh_db_per_km(50000.0, 27.0, 35.0, 10.0) == pytest.approx(9.21, abs=0.01)
    # By hand at 25 kHz, 25 degC, 35 ppt, 20 m: fT = 21.9*10^(6-1520/298) = 172.17 kHz,
    # P = (1023.3*20 + 1e5/9.8)*1e-4 = 3.067 kg/cm^2,
    # 8.68e3*(35*2.34e-6*172.17*625/(172.17^2+625) + 3.38e-6*625/172.17)*(1-6.54e-4*3.067) = 2.606 dB/km
    assert acoustics.schulkin_marsh_db_per_km(25000.0, 25.0, 35.0, 20.0) == pytest.approx(2.606, abs=0.002)
    # Below 3 kHz: Thorp & Browning, 0.11 f^2/(1+f^2) + 44 f^2/(4100+f^2) at f = 2 kHz = 0.0880 + 0.0428
    assert acoustics.schulkin_marsh_db_per_km(2000.0, 25.0, 35.0, 20.0) == pytest.approx(0.13079, abs=1e-4)
    # The formula matters: Thorp is about twice Schulkin-Marsh at 25 kHz.
    ratio = acoustics.thorp_db_per_km(25000.0) / acoustics.schulkin_marsh_db_per_km(25000.0, 25.0, 35.0, 20.0)
    assert 2.0 < ratio < 2.6


def test_francois_garrison_matches_arlpy() -> None:
    # arlpy.uwa.absorption(50000) with Francois-Garrison (27 degC, 35 ppt, 10 m, pH 8.1): -10.71 dB/km.
    fg = acoustics.francois_garrison_db_per_km(50000.0, 27.0, 35.0, 10.0, 8.1)
    assert fg == pytest.approx(10.71, abs=0.01)
    # Absorption grows with frequency.
    f = np.array([1e3, 1e4, 5e4, 1e5])
    assert np.all(np.diff(acoustics.francois_garrison_db_per_km(f, 10.0, 35.0, 100.0, 8.0)) > 0)


def test_transmission_loss_is_spreading_plus_absorption() -> None:
    # k = 1.5 at 1 km: 15*3 = 45 dB, plus 6.1 dB/km of absorption.
    assert acoustics.transmission_loss_db(1000.0, 1.5, 6.1) == pytest.approx(51.1)
    # Spherical spreading at 100 m, no absorption: 40 dB; below 1 m the source level holds (0 dB).
    assert acoustics.transmission_loss_db(100.0, 2.0, 0.0) == pytest.approx(40.0)
    assert acoustics.transmission_loss_db(0.2, 2.0, 10.0) == pytest.approx(0.01)


def test_four_component_noise_by_hand_at_25_khz() -> None:
    # f = 25 kHz, s = 0.5, w = 0 (dB re uPa^2/Hz): turbulence 17 - 30*1.39794 = -24.94,
    # shipping 40 + 26*1.39794 - 60*log10(25.03) = -7.56, wind 50 + 20*1.39794 - 40*log10(25.4) = 21.77,
    # thermal -15 + 20*1.39794 = 12.96; as powers 0.0032 + 0.1753 + 150.14 + 19.76 = 170.08 -> 22.31 dB.
    assert acoustics.four_component_noise_psd_db(25000.0, 0.5, 0.0) == pytest.approx(22.306, abs=0.005)
    # At 100 Hz shipping dominates: s 0 -> 1 is +20 dB of its 57.2 dB, over turbulence's 47 dB and the
    # wind's 42 dB: 58.1 -> 77.3 dB.
    low = acoustics.four_component_noise_psd_db(100.0, 0.0, 0.0)
    high = acoustics.four_component_noise_psd_db(100.0, 1.0, 0.0)
    assert high - low == pytest.approx(19.2, abs=0.3)
    # Wind raises the 25 kHz level, where it dominates: 7.5 sqrt(10) = 23.7 dB more wind noise.
    windy = acoustics.four_component_noise_psd_db(25000.0, 0.5, 10.0)
    assert windy == pytest.approx(21.765 + 23.717, abs=0.1)


def test_band_noise_integrates_the_spectrum() -> None:
    # A flat spectrum of 60 dB re 1 uPa/sqrt(Hz) over 4096 Hz: 60 + 10 log10(4096) = 96.12 dB re 1 uPa.
    assert acoustics.flat_band_noise_db(60.0, 4096.0) == pytest.approx(96.124, abs=1e-3)
    # The integral of a constant density equals the flat formula.
    assert acoustics.band_noise_db(lambda f: 60.0, 22952.0, 27048.0) == pytest.approx(96.124, abs=1e-3)
    # The four-component density over 22.5-27.5 kHz: within a fraction of a dB of density x bandwidth.
    nl = acoustics.band_noise_db(lambda f: acoustics.four_component_noise_psd_db(f, 0.5, 0.0),
                                 22500.0, 27500.0)
    assert nl == pytest.approx(22.306 + 10 * math.log10(5000.0), abs=0.3)


@pytest.mark.parametrize("carrier, bandwidth, shipping, wind", [
    (25000.0, 5000.0, 0.5, 0.0),  # desert_bpsk
    (25000.0, 5000.0, 0.5, 5.0),  # micromodem_phy
    (12000.0, 4096.0, 1.0, 10.0),
    (9000.0, 8000.0, 0.0, 2.0),
])
def test_band_noise_is_scipy_quad_to_the_last_bit(carrier: float, bandwidth: float, shipping: float,
                                                  wind: float) -> None:
    """The band noise is a constant of the mission that goes into every reception's SNR: it must be
    the float scipy.integrate.quad gives (the logs' digests), though the agent does not import SciPy."""
    from scipy.integrate import quad

    def psd(f: float) -> float:
        return float(acoustics.four_component_noise_psd_db(f, shipping, wind))

    low, high = carrier - 0.5 * bandwidth, carrier + 0.5 * bandwidth
    power, _err = quad(lambda f: 10.0 ** (0.1 * psd(f)), low, high, limit=100)
    assert acoustics.band_noise_db(psd, low, high) == 10.0 * math.log10(power)


def test_a_physical_link_does_not_import_scipy() -> None:
    """An agent on desert_bpsk (no fading) builds its link without SciPy (some 40 MB of memory)."""
    code = ("import sys\n"
            "from auvform.comms.link import PhysicalLink\n"
            "from auvform.comms.params import preset\n"
            "PhysicalLink(preset('desert_bpsk'))\n"
            "print(any(m.split('.')[0] == 'scipy' for m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "False"
