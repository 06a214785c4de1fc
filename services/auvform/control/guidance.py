"""Leader guidance: turning the leader's trajectory into autopilot commands.

* IdealTrajectoryFollower - the paper's ideal leader: the trajectory's own speed, yaw rate and depth at
  t (pure feed-forward), plus a weak correction towards the scheduled pose (gains default small, zero
  turns it off) so that the vehicle's speed and yaw lags do not leave a permanent offset.
* LineOfSightGuidance - for a vehicle that cannot follow the schedule exactly (Remus100): lookahead
  line-of-sight path following on the closest point of the path, with curvature feed-forward and a small
  along-track speed correction to stay on schedule.
* IntegralLineOfSightGuidance - the same with integral action on the cross-track error (ILOS), so that a
  steady current across the path is crabbed into instead of leaving a standing offset.
"""

from __future__ import annotations

import math

from auvform.control.base import VehicleLimits, clamp
from auvform.control.trajectory import Trajectory, TrajectorySample
from auvform.errors import ConfigError
from auvform.geometry import wrap_angle
from auvform.state import AutopilotCommand, Pose


def _path_errors(own: Pose, s: TrajectorySample) -> tuple[float, float]:
    """Along-track (positive when the point is ahead) and cross-track (positive to starboard of the
    path) components of the vector from the vehicle to the trajectory point."""
    c, sn = math.cos(s.psi), math.sin(s.psi)
    dx, dy = s.x - own.x, s.y - own.y
    return dx * c + dy * sn, -(-dx * sn + dy * c)


def _check_gain(name: str, value: float) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(name, f"must be a finite number >= 0 (got {value})")


class IdealTrajectoryFollower:
    """Feed-forward of the trajectory's speed and yaw rate at t, with a weak pull onto the schedule.

    u_ref = speed + k_along * (along-track error)
    r_ref = yaw_rate + k_heading * (heading error) - k_cross * (cross-track error)
    with errors measured from the vehicle to the scheduled point. Limits are not applied: the paper's
    ideal leader flies whatever its trajectory asks.
    """

    def __init__(self, trajectory: Trajectory, *, k_along: float = 0.2, k_heading: float = 0.5,
                 k_cross: float = 0.1):
        for name, value in (("k_along", k_along), ("k_heading", k_heading), ("k_cross", k_cross)):
            _check_gain(name, value)
        self.trajectory = trajectory
        self.k_along = k_along
        self.k_heading = k_heading
        self.k_cross = k_cross

    def command(self, own: Pose, t: float) -> AutopilotCommand:
        """The command at time t for a vehicle at `own`."""
        s = self.trajectory.sample(t)
        along, cross = _path_errors(own, s)
        u = s.speed + self.k_along * along
        r = s.yaw_rate + self.k_heading * wrap_angle(s.psi - own.psi) - self.k_cross * cross
        return AutopilotCommand(u, r, s.z)


class LineOfSightGuidance:
    """Lookahead-based line-of-sight path following along a trajectory.

    Each call finds the path point closest to the vehicle (a few Newton steps from the previous one,
    so a path that crosses itself is followed in order). From there:
    * desired heading = path heading - atan(cross-track error / lookahead);
    * r_ref = path yaw rate (curvature feed-forward) + k_psi * (desired heading - heading);
    * u_ref = path speed + k_along * (distance behind schedule), the schedule being the trajectory at t;
    * z_ref = the trajectory's depth at t.
    u_ref and r_ref are saturated to the limits.
    """

    def __init__(self, trajectory: Trajectory, lookahead: float, k_psi: float, limits: VehicleLimits, *,
                 k_along: float = 0.1):
        if not (math.isfinite(lookahead) and lookahead > 0.0):
            raise ConfigError("lookahead", f"must be a positive distance in metres (got {lookahead})")
        _check_gain("k_psi", k_psi)
        _check_gain("k_along", k_along)
        self.trajectory = trajectory
        self.lookahead = lookahead
        self.k_psi = k_psi
        self.k_along = k_along
        self.limits = limits
        self._t_path: float | None = None

    def _closest_point(self, own: Pose, t: float) -> tuple[float, TrajectorySample]:
        """The trajectory time and sample of the path point closest to the vehicle."""
        trajectory = self.trajectory
        tau = t if self._t_path is None else self._t_path
        for _ in range(3):
            s = trajectory.sample(tau)
            ex, ey = s.x - own.x, s.y - own.y
            g = ex * s.vx + ey * s.vy
            curvature_term = ex * s.ax + ey * s.ay
            slope = s.speed * s.speed + curvature_term
            if slope <= 1e-9:
                slope = max(s.speed * s.speed, 1e-9)
            # Bounded steps: far from the path the Newton step is unreliable.
            step = clamp(g / slope, -2.0, 2.0)
            if abs(step) < 1e-4:  # converged at tau (warm-started, this is usually the second sample)
                break
            tau -= step
        else:
            s = trajectory.sample(tau)
        if tau < trajectory.t_start:
            tau = trajectory.t_start
            s = trajectory.sample(tau)
        self._t_path = tau
        return tau, s

    def command(self, own: Pose, t: float) -> AutopilotCommand:
        """The command at time t for a vehicle at `own`."""
        tau, s = self._closest_point(own, t)
        _, cross = _path_errors(own, s)
        psi_d = s.psi - math.atan2(cross, self.lookahead)
        lim = self.limits
        r = clamp(s.yaw_rate + self.k_psi * wrap_angle(psi_d - own.psi), -lim.r_max, lim.r_max)
        u = clamp(s.speed + self.k_along * (t - tau) * s.speed, lim.u_min, lim.u_max)
        # Depth is scheduled on the path point (depth profiles vary slowly along the path).
        return AutopilotCommand(u, r, s.z)

    def reset(self) -> None:
        """Forget the tracked path point (e.g. after the vehicle was moved)."""
        self._t_path = None


class IntegralLineOfSightGuidance(LineOfSightGuidance):
    """Integral line-of-sight path following (ILOS): LOS whose desired heading also integrates the
    cross-track error y_e, in the form of Borhaug, Pavlov and Pettersen (2008, "Integral LOS control for
    path following of underactuated marine surface vessels in the presence of constant ocean currents",
    IEEE CDC), which Lekkas and Fossen (2014, "Integral LOS path following for curved paths based on a
    monotone cubic Hermite spline parametrization", IEEE TCST 22(6)) carry to curved paths and Fossen
    (2021, "Handbook of Marine Craft Hydrodynamics and Motion Control", 2nd ed., ch. 12) presents:

        psi_d = psi_path - atan((y_e + kappa y_int) / Delta)
        y_int' = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

    with Delta the lookahead distance and kappa > 0 the integral gain. The integral grows slowly when
    the vehicle is far from the path (the denominator), which limits wind-up. In a steady current of
    component v_c across the path, at speed U through the water, plain LOS settles where the heading
    offset atan(y_e / Delta) equals the crab angle asin(v_c / U), a standing error y_e = Delta tan(crab
    angle); ILOS drives y_e to zero with kappa y_int taking that part. The integral is advanced by
    forward Euler between calls, with the error of the previous call.
    """

    def __init__(self, trajectory: Trajectory, lookahead: float, k_psi: float, limits: VehicleLimits, *,
                 kappa: float = 0.5, k_along: float = 0.1):
        super().__init__(trajectory, lookahead, k_psi, limits, k_along=k_along)
        if not (math.isfinite(kappa) and kappa > 0.0):
            raise ConfigError("ilos_kappa", f"must be a finite number > 0 (got {kappa})")
        self.kappa = kappa
        self.y_int = 0.0
        self._last: tuple[float, float] | None = None  # (t, y_e) of the previous call

    def command(self, own: Pose, t: float) -> AutopilotCommand:
        """The command at time t for a vehicle at `own`."""
        tau, s = self._closest_point(own, t)
        _, cross = _path_errors(own, s)
        delta, kappa = self.lookahead, self.kappa
        if self._last is not None:
            t_prev, y_prev = self._last
            e = y_prev + kappa * self.y_int
            self.y_int += (t - t_prev) * delta * y_prev / (delta * delta + e * e)
        self._last = (t, cross)
        psi_d = s.psi - math.atan2(cross + kappa * self.y_int, delta)
        lim = self.limits
        r = clamp(s.yaw_rate + self.k_psi * wrap_angle(psi_d - own.psi), -lim.r_max, lim.r_max)
        u = clamp(s.speed + self.k_along * (t - tau) * s.speed, lim.u_min, lim.u_max)
        return AutopilotCommand(u, r, s.z)

    def reset(self) -> None:
        """Forget the tracked path point and the integral."""
        super().reset()
        self.y_int = 0.0
        self._last = None
