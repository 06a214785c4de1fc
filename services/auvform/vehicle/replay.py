"""A vehicle whose motion is read from a log instead of simulated: the recorded track, interpolated at
the control ticks (pure; `auvform.analysis.replay` loads tracks from our logs and from ROS 2 bags).

It offers what the agent asks of a vehicle (`set_inputs`, `step`, `state_tuple`, `pose`), so it
sends acoustic frames and is logged like any vehicle; the autopilot commands it is given change
nothing. On a time of the track it returns that sample exactly (so replaying a vehicle from our own
log reproduces its states bit for bit); between samples, each quantity is interpolated linearly (the
angles unwrapped first); past the track's end it holds the last sample.
"""

from __future__ import annotations

import numpy as np

from auvform.state import Pose

STATE_FIELDS = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r", "rudder", "stern", "rpm")
"""The columns of a replayed track, in the order of FmuVehicle.state_tuple."""
_ANGLES = (3, 4, 5)
_ON_SAMPLE_S = 1e-6


class ReplayVehicle:
    """Flies a recorded track: `t` (s, increasing) and `states` (len(t) x STATE_FIELDS, NED/FRD)."""

    def __init__(self, t: np.ndarray, states: np.ndarray, start_s: float = 0.0) -> None:
        if len(t) < 2 or states.shape != (len(t), len(STATE_FIELDS)):
            raise ValueError("a replayed track needs at least two samples of every state field")
        if not np.all(np.diff(t) > 0):
            raise ValueError("a replayed track's times must increase")
        self._t = np.asarray(t, dtype=np.float64)
        self._states = np.asarray(states, dtype=np.float64)
        self._unwrapped = self._states.copy()
        for i in _ANGLES:
            self._unwrapped[:, i] = np.unwrap(self._states[:, i])
        self._time = start_s
        self._steps = 0
        self._start = start_s

    @property
    def time(self) -> float:
        """The vehicle's simulation time (s)."""
        return self._time

    def set_inputs(self, *values: float) -> None:
        """Commands are ignored: the track is what it is."""

    def step(self, dt: float) -> None:
        """Advance the time by `dt` (counted in whole steps, so the ticks do not drift)."""
        self._steps += 1
        self._time = self._start + self._steps * dt

    def state_tuple(self) -> tuple[float, ...]:
        """x y z phi theta psi u v w p q r rudder stern rpm at the current time."""
        t = self._time
        i = int(np.searchsorted(self._t, t - _ON_SAMPLE_S))
        if i >= len(self._t):
            return tuple(self._states[-1].tolist())
        if abs(self._t[i] - t) <= _ON_SAMPLE_S or i == 0:
            return tuple(self._states[i].tolist())
        w = (t - self._t[i - 1]) / (self._t[i] - self._t[i - 1])
        values = (1.0 - w) * self._unwrapped[i - 1] + w * self._unwrapped[i]
        for k in _ANGLES:
            values[k] = float(np.arctan2(np.sin(values[k]), np.cos(values[k])))
        return tuple(values.tolist())

    def pose(self) -> Pose:
        """The current NED pose."""
        s = self.state_tuple()
        return Pose(self._time, s[0], s[1], s[2], s[5], s[3], s[4])

    def close(self) -> None:
        """Nothing to release (for symmetry with FmuVehicle)."""
