"""Underwater acoustics for the physical link: sound speed, transmission loss, ambient noise.

Pure functions of numbers (scalars or numpy arrays), no I/O. Units: frequency in Hz at the interface
(the formulas take kHz inside), range in metres, levels in dB re 1 uPa (noise spectra per Hz).

Sources (read through their public code and documentation):

* Sound speed: K. V. Mackenzie, "Nine-term equation for sound speed in the oceans", JASA 70(3), 1981,
  as UnetStack's `UrickAcousticModel` and arlpy's `uwa.soundspeed` evaluate it (temperature deg C,
  salinity ppt, depth m; arlpy's doctest: 25 degC, 35 ppt, 20 m -> 1534.6 m/s).
* Transmission loss: TL = k 10 log10(r) + a(f) r, k the spreading factor (1 cylindrical, 1.5
  "practical" as DESERT's `MPropagation/Underwater practicalSpreading_`, 2 spherical as UnetStack's
  `BasicAcousticChannel.spreading` default), r in m and a in dB/m. The absorption a(f) by one of:

  - `thorp`: W. H. Thorp (1967) as DESERT's underwater propagation and M. Stojanovic, "On the
    relationship between capacity and distance in an underwater acoustic communication channel"
    (WUWNet 2006) write it, in dB/km with f in kHz:
    0.11 f^2/(1+f^2) + 44 f^2/(4100+f^2) + 2.75e-4 f^2 + 0.003. It takes no water properties.
  - `schulkin_marsh`: M. Schulkin and H. W. Marsh, JASA 34, 1962, as UnetStack's `UrickAcousticModel`
    (R. J. Urick, Principles of Underwater Sound, 3rd ed., pp. 105-111) and arlpy's `uwa.absorption`
    evaluate it above 3 kHz, in dB/m: 8.68 (S A fT f^2/(fT^2+f^2) + B f^2/fT)(1 - 6.54e-4 P), with
    A = 2.34e-6, B = 3.38e-6, fT = 21.9 10^(6 - 1520/(T+273)) kHz and P the pressure in kg/cm^2
    from the density (Fofonoff 1985, IES 80) and depth. Below 3 kHz those implementations switch to
    Thorp & Browning (1973): 1e-3 (0.11 f^2/(1+f^2) + 44 f^2/(4100+f^2)) dB/m; so do we.
  - `francois_garrison`: R. E. Francois and G. R. Garrison, JASA 72(3) and 72(6), 1982: boric acid,
    magnesium sulphate and pure-water terms, in dB/km with f in kHz, taking temperature, salinity,
    depth and pH (the form of arlpy's later `uwa.absorption`).
  - `none`: spreading only.

* Ambient noise: the four-component power spectral density of Coates (1989) and Stojanovic (2006),
  as DESERT's underwater propagation (after A. F. Harris and M. Zorzi, "Modeling the underwater
  acoustic channel in ns2", ValueTools 2007; also ns-3's `UanNoiseModelDefault`) writes it, in dB re
  1 uPa^2/Hz with f in kHz, shipping activity s in [0, 1] and wind speed w in m/s:
  turbulence 17 - 30 log10 f, shipping 40 + 20 (s - 0.5) + 26 log10 f - 60 log10(f + 0.03),
  wind 50 + 7.5 sqrt(w) + 20 log10 f - 40 log10(f + 0.4), thermal -15 + 20 log10 f; the four are
  added as powers. Or a flat spectrum of `level` dB re 1 uPa/sqrt(Hz), UnetStack's `noiseLevel`.
  The modem hears the spectrum integrated over its band [fc - B/2, fc + B/2] (`band_noise_db`);
  DESERT multiplies the density at the carrier by the bandwidth instead, which differs by a
  fraction of a dB for the bands used here (our choice: integrate, as the issue asks).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

ABSORPTION_MODELS = ("thorp", "schulkin_marsh", "francois_garrison", "none")
NOISE_MODELS = ("four_component", "flat")
SOUND_SPEED_MODELS = ("constant", "mackenzie")

ArrayLike = float | np.ndarray


def mackenzie_sound_speed(temperature_c: float, salinity_ppt: float, depth_m: float) -> float:
    """Sound speed in sea water (m/s), Mackenzie (1981) nine-term equation."""
    t, s, d = temperature_c, salinity_ppt - 35.0, depth_m
    return (1448.96 + 4.591 * t - 5.304e-2 * t**2 + 2.374e-4 * t**3 + 1.340 * s + 1.630e-2 * d
            + 1.675e-7 * d**2 - 1.025e-2 * t * s - 7.139e-13 * t * d**3)


def seawater_density(temperature_c: float, salinity_ppt: float) -> float:
    """Density of sea water near the surface (kg/m^3), Fofonoff (1985, IES 80) at zero pressure."""
    t, s = temperature_c, salinity_ppt
    a = 1.001685e-04 + t * (-1.120083e-06 + t * 6.536332e-09)
    a = 999.842594 + t * (6.793952e-02 + t * (-9.095290e-03 + t * a))
    b = 7.6438e-05 + t * (-8.2467e-07 + t * 5.3875e-09)
    b = 0.824493 + t * (-4.0899e-03 + t * b)
    c = -5.72466e-03 + t * (1.0227e-04 - t * 1.6546e-06)
    return a + s * (b + c * math.sqrt(s) + 4.8314e-04 * s)


def thorp_db_per_km(frequency_hz: ArrayLike) -> ArrayLike:
    """Thorp's absorption (dB/km), as DESERT and Stojanovic (2006) write it."""
    f2 = (np.asarray(frequency_hz, dtype=float) / 1000.0) ** 2
    out = 0.11 * f2 / (1.0 + f2) + 44.0 * f2 / (4100.0 + f2) + 2.75e-4 * f2 + 0.003
    return float(out) if np.ndim(out) == 0 else out


def schulkin_marsh_db_per_km(frequency_hz: ArrayLike, temperature_c: float, salinity_ppt: float,
                             depth_m: float) -> ArrayLike:
    """Schulkin & Marsh (1962) absorption (dB/km) above 3 kHz, Thorp & Browning (1973) below, as in
    UnetStack's Urick model and arlpy."""
    f = np.asarray(frequency_hz, dtype=float) / 1000.0
    t, s = temperature_c, salinity_ppt
    pressure = (seawater_density(t, s) * depth_m + 1e5 / 9.8) * 1e-4  # kg/cm^2
    f_t = 21.9 * 10.0 ** (6.0 - 1520.0 / (t + 273.0))
    sm = (8.68e3 * (s * 2.34e-6 * f_t * f**2 / (f_t**2 + f**2) + 3.38e-6 * f**2 / f_t)
          * (1.0 - 6.54e-4 * pressure))
    tb = 0.11 * f**2 / (1.0 + f**2) + 44.0 * f**2 / (4100.0 + f**2)
    out = np.where(f > 3.0, sm, tb)
    return float(out) if np.ndim(out) == 0 else out


def francois_garrison_db_per_km(frequency_hz: ArrayLike, temperature_c: float, salinity_ppt: float,
                                depth_m: float, ph: float) -> ArrayLike:
    """Francois & Garrison (1982) absorption (dB/km)."""
    f = np.asarray(frequency_hz, dtype=float) / 1000.0
    t, s, d = temperature_c, salinity_ppt, depth_m
    c = 1412.0 + 3.21 * t + 1.19 * s + 0.0167 * d
    theta = t + 273.0
    a1 = 8.86 / c * 10.0 ** (0.78 * ph - 5.0)
    f1 = 2.8 * math.sqrt(s / 35.0) * 10.0 ** (4.0 - 1245.0 / theta)
    a2 = 21.44 * s / c * (1.0 + 0.025 * t)
    p2 = 1.0 - 1.37e-4 * d + 6.2e-9 * d * d
    f2 = 8.17 * 10.0 ** (8.0 - 1990.0 / theta) / (1.0 + 0.0018 * (s - 35.0))
    p3 = 1.0 - 3.83e-5 * d + 4.9e-10 * d * d
    if t <= 20.0:
        a3 = 4.937e-4 - 2.59e-5 * t + 9.11e-7 * t**2 - 1.5e-8 * t**3
    else:
        a3 = 3.964e-4 - 1.146e-5 * t + 1.45e-7 * t**2 - 6.5e-10 * t**3
    out = a1 * f1 * f**2 / (f1**2 + f**2) + a2 * p2 * f2 * f**2 / (f2**2 + f**2) + a3 * p3 * f**2
    return float(out) if np.ndim(out) == 0 else out


def absorption_db_per_km(model: str, frequency_hz: ArrayLike, temperature_c: float = 25.0,
                         salinity_ppt: float = 35.0, depth_m: float = 20.0, ph: float = 8.0) -> ArrayLike:
    """Absorption coefficient (dB/km) by the named formula (`ABSORPTION_MODELS`)."""
    if model == "thorp":
        return thorp_db_per_km(frequency_hz)
    if model == "schulkin_marsh":
        return schulkin_marsh_db_per_km(frequency_hz, temperature_c, salinity_ppt, depth_m)
    if model == "francois_garrison":
        return francois_garrison_db_per_km(frequency_hz, temperature_c, salinity_ppt, depth_m, ph)
    if model == "none":
        return 0.0 * np.asarray(frequency_hz, dtype=float) if np.ndim(frequency_hz) else 0.0
    raise ValueError(f"unknown absorption model {model!r} (known: {', '.join(ABSORPTION_MODELS)})")


def transmission_loss_db(range_m: ArrayLike, spreading: float, absorption_db_km: float) -> ArrayLike:
    """TL = k 10 log10(r) + a r (dB), r in m (clamped to 1 m: the source level is given at 1 m)."""
    r = np.maximum(np.asarray(range_m, dtype=float), 1.0)
    out = spreading * 10.0 * np.log10(r) + absorption_db_km * r / 1000.0
    return float(out) if np.ndim(out) == 0 else out


def four_component_noise_psd_db(frequency_hz: ArrayLike, shipping: float, wind_mps: float) -> ArrayLike:
    """Ambient noise power spectral density (dB re 1 uPa^2/Hz), turbulence + shipping + wind + thermal
    as DESERT writes it (f in kHz inside)."""
    f = np.asarray(frequency_hz, dtype=float) / 1000.0
    lf = np.log10(f)
    turbulence = 17.0 - 30.0 * lf
    ship = 40.0 + 20.0 * (shipping - 0.5) + 26.0 * lf - 60.0 * np.log10(f + 0.03)
    wind = 50.0 + 7.5 * math.sqrt(wind_mps) + 20.0 * lf - 40.0 * np.log10(f + 0.4)
    thermal = -15.0 + 20.0 * lf
    total = sum(10.0 ** (0.1 * x) for x in (turbulence, ship, wind, thermal))
    out = 10.0 * np.log10(total)
    return float(out) if np.ndim(out) == 0 else out


# QUADPACK's 21-point Gauss-Kronrod rule (dqk21): abscissae, Kronrod weights, and the weights of the
# 10-point Gauss rule at the even-numbered abscissae.
_XGK = (0.995657163025808080735527280689003, 0.973906528517171720077964012084452,
        0.930157491355708226001207180059508, 0.865063366688984510732096688423493,
        0.780817726586416897063717578345042, 0.679409568299024406234327365114874,
        0.562757134668604683339000099272694, 0.433395394129247190799265943165784,
        0.294392862701460198131126603103866, 0.148874338981631210884826001129720, 0.0)
_WGK = (0.011694638867371874278064396062192, 0.032558162307964727478818972459390,
        0.054755896574351996031381300244580, 0.075039674810919952767043140916190,
        0.093125454583697605535065465083366, 0.109387158802297641899210590325805,
        0.123491976262065851077958109831074, 0.134709217311473325928054001771707,
        0.142775938577060080797094273138717, 0.147739104901338491374841515972068,
        0.149445554002916905664936468389821)
_WG = (0.066671344308688137593568809893332, 0.149451349150580593145776339657697,
       0.219086362515982043995534934228163, 0.269266719309996355091226921569469,
       0.295524224714752870173892994651338)
_EPMACH = 2.220446049250313e-16
_UFLOW = 2.2250738585072014e-308
_QUAD_EPS = 1.49e-8  # scipy.integrate.quad's default epsabs and epsrel


def _gauss_kronrod_21(f: Callable[[float], float], a: float, b: float) -> tuple[float, float, float]:
    """QUADPACK's dqk21 on [a, b], operation for operation: (result, abserr, resasc)."""
    centr, hlgth = 0.5 * (a + b), 0.5 * (b - a)
    dhlgth = abs(hlgth)
    fc = f(centr)
    resg, resk = 0.0, _WGK[10] * fc
    resabs = abs(resk)
    fv1, fv2 = [0.0] * 10, [0.0] * 10
    for j in (1, 3, 5, 7, 9):  # the Gauss abscissae (QUADPACK's jtw = 2, 4, ..., 10)
        absc = hlgth * _XGK[j]
        fval1, fval2 = f(centr - absc), f(centr + absc)
        fv1[j], fv2[j] = fval1, fval2
        fsum = fval1 + fval2
        resg = resg + _WG[j // 2] * fsum
        resk = resk + _WGK[j] * fsum
        resabs = resabs + _WGK[j] * (abs(fval1) + abs(fval2))
    for j in (0, 2, 4, 6, 8):  # the Kronrod-only abscissae (jtwm1 = 1, 3, ..., 9)
        absc = hlgth * _XGK[j]
        fval1, fval2 = f(centr - absc), f(centr + absc)
        fv1[j], fv2[j] = fval1, fval2
        fsum = fval1 + fval2
        resk = resk + _WGK[j] * fsum
        resabs = resabs + _WGK[j] * (abs(fval1) + abs(fval2))
    reskh = resk * 0.5
    resasc = _WGK[10] * abs(fc - reskh)
    for j in range(10):
        resasc = resasc + _WGK[j] * (abs(fv1[j] - reskh) + abs(fv2[j] - reskh))
    result = resk * hlgth
    resabs = resabs * dhlgth
    resasc = resasc * dhlgth
    abserr = abs((resk - resg) * hlgth)
    if resasc != 0.0 and abserr != 0.0:
        abserr = resasc * min(1.0, (200.0 * abserr / resasc) ** 1.5)
    if resabs > _UFLOW / (50.0 * _EPMACH):
        abserr = max((_EPMACH * 50.0) * resabs, abserr)
    return result, abserr, resasc


def band_noise_db(psd_db: Callable[[float], float], low_hz: float, high_hz: float) -> float:
    """Noise level (dB re 1 uPa) in the band [low_hz, high_hz]: the integral of the linear spectral
    density, as `scipy.integrate.quad` computes it (QUADPACK's dqagse, default tolerances).

    The spectrum is smooth over a modem's band, so dqagse's first 21-point Gauss-Kronrod estimate
    meets the tolerance and is its answer: that step is done here, bit for bit, without SciPy (some
    40 MB of an agent's memory); a band where it does not converge goes to SciPy.
    """
    def density(f: float) -> float:
        return float(10.0 ** (0.1 * psd_db(f)))

    result, abserr, resasc = _gauss_kronrod_21(density, low_hz, high_hz)
    if (abserr <= max(_QUAD_EPS, _QUAD_EPS * abs(result)) and abserr != resasc) or abserr == 0.0:
        return 10.0 * math.log10(result)
    from scipy.integrate import quad  # a band too wide or too rough for one rule

    power, _err = quad(density, low_hz, high_hz, limit=100)
    return 10.0 * math.log10(power)


def flat_band_noise_db(level_db: float, bandwidth_hz: float) -> float:
    """Noise level (dB re 1 uPa) of a flat spectrum of `level_db` (dB re 1 uPa/sqrt(Hz)) over a band."""
    return level_db + 10.0 * math.log10(bandwidth_hz)
