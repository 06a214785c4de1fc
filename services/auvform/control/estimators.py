"""Leader state estimators: what a follower believes about its leader from timestamped pose samples.

Samples arrive late, irregularly and sometimes not at all (acoustic link). Every estimator here keeps
only samples newer than the newest one it has: an older or equal timestamp (a duplicate or an
out-of-order delivery) is ignored, as is a sample with a non-finite value.

* `paper`  - eq. 5 generalised to timestamps: constant velocity (and constant yaw rate, since eq. 5
             acts on the whole pose vector eta) from the two newest samples, extrapolated over the real
             time to the requested instant. Exact for constant-velocity motion.
* `hold`   - the newest sample as it is (the naive baseline).
* `kalman` - an extended Kalman filter with a constant turn rate and velocity (CTRV) model over
             (x, y, psi, v, r); depth is the newest sample's depth. It can also fuse the acoustic
             range to the leader measured from the same frame (`observe_range`).

`estimate(t)` is a pure query (it does not change the estimator) and costs a few microseconds.
"""

from __future__ import annotations

import inspect
import math
from typing import NamedTuple, Protocol

import numpy as np

from auvform.errors import ConfigError
from auvform.geometry import wrap_angle
from auvform.state import Pose


class LeaderEstimate(NamedTuple):
    """The leader's estimated state at a requested time (NED; `r` is the yaw rate in rad/s).

    `age` is the requested time minus the time of the newest sample used; `n_samples` counts the
    samples accepted since the last reset. (A NamedTuple: controllers build two per tick.)
    """

    x: float
    y: float
    z: float
    psi: float
    vx: float
    vy: float
    r: float
    age: float
    n_samples: int


class LeaderEstimator(Protocol):
    """Turns leader pose samples into an estimate at any time."""

    def observe(self, sample: Pose) -> None: ...

    def estimate(self, t: float) -> LeaderEstimate | None: ...

    def reset(self) -> None: ...


def _usable(sample: Pose, newest: Pose | None) -> bool:
    if newest is not None and sample.t <= newest.t:
        return False
    return all(math.isfinite(v) for v in (sample.t, sample.x, sample.y, sample.z, sample.psi))


class HoldEstimator:
    """The newest sample, unchanged, with zero velocity."""

    def __init__(self) -> None:
        self._last: Pose | None = None
        self._n = 0

    def observe(self, sample: Pose) -> None:
        """Keep the sample if it is newer than the newest one."""
        if _usable(sample, self._last):
            self._last = sample
            self._n += 1

    def estimate(self, t: float) -> LeaderEstimate | None:
        """The newest sample (None before the first)."""
        s = self._last
        if s is None:
            return None
        return LeaderEstimate(s.x, s.y, s.z, s.psi, 0.0, 0.0, 0.0, t - s.t, self._n)

    def reset(self) -> None:
        """Forget all samples."""
        self._last = None
        self._n = 0


class PaperEstimator:
    """Eq. 5 with real timestamps: eta(t) = eta_1 + (eta_1 - eta_0) (t - t_1) / (t_1 - t_0).

    With one sample only, that sample is held (no velocity yet).
    """

    def __init__(self) -> None:
        self._prev: Pose | None = None
        self._last: Pose | None = None
        self._n = 0
        self._rates = (0.0, 0.0, 0.0, 0.0)  # vx, vy, vz, r of the two newest samples

    def observe(self, sample: Pose) -> None:
        """Keep the sample if it is newer than the newest one; the newest becomes the previous."""
        if _usable(sample, self._last):
            self._prev, self._last = self._last, sample
            self._n += 1
            s1, s0 = sample, self._prev
            if s0 is not None:  # the rates of eq. 5, once per sample rather than per estimate
                h = s1.t - s0.t
                self._rates = ((s1.x - s0.x) / h, (s1.y - s0.y) / h, (s1.z - s0.z) / h,
                               wrap_angle(s1.psi - s0.psi) / h)

    def estimate(self, t: float) -> LeaderEstimate | None:
        """The constant-velocity extrapolation of the two newest samples to time t."""
        s1 = self._last
        if s1 is None:
            return None
        age = t - s1.t
        if self._prev is None:
            return LeaderEstimate(s1.x, s1.y, s1.z, s1.psi, 0.0, 0.0, 0.0, age, self._n)
        vx, vy, vz, r = self._rates
        return LeaderEstimate(s1.x + vx * age, s1.y + vy * age, s1.z + vz * age,
                              wrap_angle(s1.psi + r * age), vx, vy, r, age, self._n)

    def reset(self) -> None:
        """Forget all samples."""
        self._prev = self._last = None
        self._n = 0


def ctrv_predict(x: float, y: float, psi: float, v: float, r: float,
                 tau: float) -> tuple[float, float, float]:
    """Position and heading after `tau` seconds at constant speed v and yaw rate r (NED)."""
    psi1 = psi + r * tau
    if abs(r) > 1e-6:
        k = v / r
        return x + k * (math.sin(psi1) - math.sin(psi)), y + k * (math.cos(psi) - math.cos(psi1)), psi1
    return x + v * tau * math.cos(psi), y + v * tau * math.sin(psi), psi1


def _ctrv_jacobian(psi: float, v: float, r: float, tau: float) -> np.ndarray:
    f = np.eye(5)
    psi1 = psi + r * tau
    s0, c0, s1, c1 = math.sin(psi), math.cos(psi), math.sin(psi1), math.cos(psi1)
    if abs(r) > 1e-6:
        f[0, 2] = v / r * (c1 - c0)
        f[0, 3] = (s1 - s0) / r
        f[0, 4] = v / r**2 * (s0 - s1) + v * tau / r * c1
        f[1, 2] = v / r * (s1 - s0)
        f[1, 3] = (c0 - c1) / r
        f[1, 4] = v / r**2 * (c1 - c0) + v * tau / r * s1
    else:
        f[0, 2] = -v * tau * s0
        f[0, 3] = tau * c0
        f[0, 4] = -0.5 * v * tau**2 * s0
        f[1, 2] = v * tau * c0
        f[1, 3] = tau * s0
        f[1, 4] = 0.5 * v * tau**2 * c0
    f[2, 4] = tau
    return f


class CtrvKalmanEstimator:
    """EKF over (x, y, psi, v, r) with a constant turn rate and velocity motion model.

    Measurements are (x, y, psi) with standard deviations `measurement_noise` (m) and `heading_noise`
    (rad). The process noise is white surge acceleration `process_noise` (m/s^2) and white yaw
    acceleration `yaw_process_noise` (rad/s^2). The first sample initialises the filter at rest with
    wide speed and yaw-rate uncertainty (`initial_speed_sigma` m/s, `initial_rate_sigma` rad/s), so
    the second sample fixes the velocity. Heading is taken as the direction of motion (no sideslip).
    """

    def __init__(self, process_noise: float = 0.05, measurement_noise: float = 0.1,
                 yaw_process_noise: float = 0.01, heading_noise: float = 0.02,
                 initial_speed_sigma: float = 2.0, initial_rate_sigma: float = 0.3):
        for name, value in (("process_noise", process_noise), ("measurement_noise", measurement_noise),
                            ("yaw_process_noise", yaw_process_noise), ("heading_noise", heading_noise),
                            ("initial_speed_sigma", initial_speed_sigma),
                            ("initial_rate_sigma", initial_rate_sigma)):
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(name, f"must be a positive finite number (got {value})")
        pos, psi = measurement_noise**2, heading_noise**2
        self._r_meas = np.diag([pos, pos, psi])
        self._q_accel = process_noise**2
        self._q_yaw = yaw_process_noise**2
        self._p0 = np.diag([pos, pos, psi, initial_speed_sigma**2, initial_rate_sigma**2])
        self._h = np.zeros((3, 5))
        self._h[0, 0] = self._h[1, 1] = self._h[2, 2] = 1.0
        self.reset()

    def reset(self) -> None:
        """Forget all samples."""
        self._state: tuple[float, float, float, float, float] | None = None
        self._p = self._p0.copy()
        self._last: Pose | None = None
        self._n = 0

    def observe(self, sample: Pose) -> None:
        """Predict to the sample's time and fuse it (ignored unless newer than the newest)."""
        if not _usable(sample, self._last):
            return
        self._n += 1
        if self._state is None:
            self._state = (sample.x, sample.y, sample.psi, 0.0, 0.0)
            self._last = sample
            return
        x, y, psi, v, r = self._state
        tau = sample.t - self._last.t  # type: ignore[union-attr]  # set together with _state
        f = _ctrv_jacobian(psi, v, r, tau)
        px, py, ppsi = ctrv_predict(x, y, psi, v, r, tau)
        c, s, h2 = math.cos(psi), math.sin(psi), 0.5 * tau * tau
        g = np.array([[h2 * c, 0.0], [h2 * s, 0.0], [0.0, h2], [tau, 0.0], [0.0, tau]])
        p = f @ self._p @ f.T + g @ np.diag([self._q_accel, self._q_yaw]) @ g.T
        innovation = np.array([sample.x - px, sample.y - py, wrap_angle(sample.psi - ppsi)])
        s_mat = self._h @ p @ self._h.T + self._r_meas
        k = np.linalg.solve(s_mat, self._h @ p).T
        dx = k @ innovation
        ikh = np.eye(5) - k @ self._h
        self._p = ikh @ p @ ikh.T + k @ self._r_meas @ k.T  # Joseph form: stays symmetric positive
        self._state = (px + float(dx[0]), py + float(dx[1]), wrap_angle(ppsi + float(dx[2])),
                       v + float(dx[3]), r + float(dx[4]))
        self._last = sample

    def observe_range(self, t: float, range_m: float, own_x: float, own_y: float, own_z: float,
                      sigma_m: float) -> bool:
        """Fuse a one-way-travel-time range to the leader, measured from the frame whose pose was the
        newest sample (time `t`), from where the follower believed it was (own_*), with noise
        `sigma_m`. A scalar EKF update along the line of sight: the leader's reported position
        carries its navigation error, the range does not, so the pair constrains the leader's
        position relative to the follower's own belief. Only the position is corrected. Ignored
        (False) unless `t` is the newest sample's time, or if the geometry is degenerate."""
        last = self._last
        if self._state is None or last is None or abs(t - last.t) > 1e-9 or not math.isfinite(range_m):
            return False
        x, y, psi, v, r = self._state
        dx, dy, dz = x - own_x, y - own_y, last.z - own_z
        h = math.sqrt(dx * dx + dy * dy + dz * dz)
        if h < 1e-3:
            return False
        hrow = np.array([dx / h, dy / h, 0.0, 0.0, 0.0])
        ph = self._p @ hrow
        s = float(hrow @ ph) + sigma_m * sigma_m
        k = ph / s
        # Position only: a range says nothing of the leader's heading, speed or turn rate, and
        # letting it move them through their correlations with position made the filter diverge in
        # turns (the range to a follower that steers by this very estimate is self-referential).
        # The Joseph form keeps the covariance right for this suboptimal gain.
        k[2:] = 0.0
        dxs = k * (range_m - h)
        ikh = np.eye(5) - np.outer(k, hrow)
        self._p = ikh @ self._p @ ikh.T + np.outer(k, k) * sigma_m * sigma_m
        self._state = (x + float(dxs[0]), y + float(dxs[1]), wrap_angle(psi + float(dxs[2])),
                       v + float(dxs[3]), r + float(dxs[4]))
        return True

    def estimate(self, t: float) -> LeaderEstimate | None:
        """The filter's mean propagated from the newest sample to time t (CTRV)."""
        if self._state is None or self._last is None:
            return None
        x, y, psi, v, r = self._state
        age = t - self._last.t
        px, py, ppsi = ctrv_predict(x, y, psi, v, r, age)
        return LeaderEstimate(px, py, self._last.z, wrap_angle(ppsi), v * math.cos(ppsi),
                              v * math.sin(ppsi), r, age, self._n)


_ESTIMATORS = {"hold": HoldEstimator, "kalman": CtrvKalmanEstimator, "paper": PaperEstimator}


def make_estimator(name: str, **params: float) -> LeaderEstimator:
    """A new estimator by name ("paper", "hold" or "kalman"), with that estimator's parameters."""
    cls = _ESTIMATORS.get(name)
    if cls is None:
        valid_names = ", ".join(sorted(_ESTIMATORS))
        raise ConfigError("estimator", f"unknown estimator {name!r} (valid: {valid_names})")
    valid = sorted(inspect.signature(cls).parameters)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ConfigError(unknown[0], f"not a parameter of the {name!r} estimator (valid: {valid or 'none'})")
    estimator: LeaderEstimator = cls(**params)
    return estimator
