"""The frame a vehicle plans in when it compensates the current: the frame that moves with the water.

In a current c(t) a vehicle's position over ground is its position in the water frame plus the water's
displacement D(t) = integral of c from 0 to t. The follower controller and leader guidance are written
for still water; fed positions in the water frame (own pose and leader samples less D at their times)
they plan the motion through the water, and the vehicle's FMU adds the current's. For a uniform steady
current known exactly (`known`) D = c t, and a fleet that all know it flies its still-water run
carried by the current. `estimated` (followers) integrates the vehicle's own estimate of the current:
a DVL with bottom lock that also water-tracks measures the velocity over ground and through the water,
whose difference is the current where the vehicle is; the estimate follows it through a first-order
low-pass of time constant `tau_s` (so a tide's turning shows late). A leader sample stamped t_tx gets
D(t) - c_hat (t - t_tx), the displacement extrapolated back over the sample's age.

This departs from Neettiyath and Thondiyath (2012), whose controller has no current (docs/currents.md).
"""

from __future__ import annotations

from auvform.state import Pose


class WaterFrame:
    """The water's displacement since t = 0 as a vehicle believes it (see the module docstring)."""

    __slots__ = ("_dt", "_gain", "_known", "ce", "cn", "de", "dn")

    def __init__(self, dt: float, *, known: tuple[float, float] | None = None,
                 tau_s: float = 10.0) -> None:
        self._dt = dt
        self._known = known
        self._gain = min(dt / tau_s, 1.0)
        self.cn, self.ce = known if known is not None else (0.0, 0.0)  # the current believed
        self.dn = self.de = 0.0  # the displacement D at the last `advance`

    def advance(self, t: float, felt: tuple[float, float] | None) -> None:
        """Move to tick time t, `felt` being the current measured over the step now ending."""
        if self._known is not None:
            self.dn, self.de = self.cn * t, self.ce * t
            return
        if felt is not None:
            g = self._gain
            self.cn += g * (felt[0] - self.cn)
            self.ce += g * (felt[1] - self.ce)
        self.dn += self.cn * self._dt
        self.de += self.ce * self._dt

    def own(self, pose: Pose) -> Pose:
        """The vehicle's pose (at the time of the last `advance`) in the water frame."""
        return pose._replace(x=pose.x - self.dn, y=pose.y - self.de)

    def sample(self, pose: Pose, now: float) -> Pose:
        """A leader sample stamped `pose.t` in the water frame, at tick time `now`."""
        if self._known is not None:
            return pose._replace(x=pose.x - self.cn * pose.t, y=pose.y - self.ce * pose.t)
        age = now - pose.t
        return pose._replace(x=pose.x - (self.dn - self.cn * age), y=pose.y - (self.de - self.ce * age))
