"""Navigation metrics of a run: how far each vehicle's belief was from the truth (pure, no I/O).

Definitions:

* navigation error: horizontal distance between the position a vehicle believed (its navigation
  rows) and its true position at the same tick. A vehicle without navigation rows knew its pose
  (perfect navigation): its error is 0.
* distance travelled: the length of its true horizontal track.
* error per distance: the final navigation error over the distance travelled (the figure quoted for
  dead-reckoning systems, e.g. "0.2 % of distance travelled").
* believed formation error of a follower: horizontal distance from where it believed it was to the
  slot its controller aimed for, computed from its own estimate of its leader's pose (the controller
  rows' est_x, est_y, est_psi) and the formation it held: the error it thought it had, beside the
  true one of `auvform.analysis.metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from auvform.analysis.series import rms
from auvform.geometry import slot_position
from auvform.messages import ControllerMode

if TYPE_CHECKING:
    from auvform.analysis.load import Run


class NavigationKey:
    """The keys of a vehicle's entry in `navigation_metrics` (a public interface, as
    `auvform.analysis.metrics.MetricKey`)."""

    RMS_ERROR_M: Final = "rms_error_m"
    MAX_ERROR_M: Final = "max_error_m"
    FINAL_ERROR_M: Final = "final_error_m"
    DISTANCE_M: Final = "distance_m"
    ERROR_PER_DISTANCE: Final = "error_per_distance"
    MODELLED: Final = "modelled"
    FIXES: Final = "fixes"


NAVIGATION_KEYS = (NavigationKey.RMS_ERROR_M, NavigationKey.MAX_ERROR_M, NavigationKey.FINAL_ERROR_M,
                   NavigationKey.DISTANCE_M, NavigationKey.ERROR_PER_DISTANCE)
"""The navigation metrics of each vehicle (None where it has no truth)."""

BELIEVED_RMS_POSITION_ERROR_M: Final = "believed_rms_position_error_m"
"""The key of a follower's believed formation error (`believed_follower_metrics`)."""


def believed_positions(truth: np.ndarray, navigation: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The believed north and east of a vehicle at its truth rows' times (the truth itself without
    navigation rows; interpolated if the two are not on the same ticks)."""
    if navigation is None or len(navigation) == 0:
        return truth["x"], truth["y"]
    t = truth["t"]
    if len(navigation) == len(t) and np.array_equal(navigation["t"], t):
        return navigation["x"], navigation["y"]
    return np.interp(t, navigation["t"], navigation["x"]), np.interp(t, navigation["t"], navigation["y"])


def navigation_error(truth: np.ndarray, navigation: np.ndarray | None) -> np.ndarray:
    """Horizontal navigation error (m) at each truth row."""
    x, y = believed_positions(truth, navigation)
    return np.hypot(x - truth["x"], y - truth["y"])


def distance_travelled(truth: np.ndarray) -> np.ndarray:
    """Cumulative horizontal distance (m) of the true track at each truth row (0 at the first)."""
    if len(truth) == 0:
        return np.zeros(0)
    steps = np.hypot(np.diff(truth["x"]), np.diff(truth["y"]))
    return np.concatenate([[0.0], np.cumsum(steps)])


def vehicle_navigation_metrics(truth: np.ndarray, navigation: np.ndarray | None) -> dict[str, Any]:
    """The NAVIGATION_KEYS of one vehicle, plus whether it modelled navigation and its fix count."""
    if len(truth) == 0:
        return {**dict.fromkeys(NAVIGATION_KEYS), NavigationKey.MODELLED: navigation is not None,
                NavigationKey.FIXES: 0}
    error = navigation_error(truth, navigation)
    distance = float(distance_travelled(truth)[-1])
    final = float(error[-1])
    fixes = int(np.count_nonzero(navigation["fix"])) if navigation is not None else 0
    return {NavigationKey.RMS_ERROR_M: rms(error), NavigationKey.MAX_ERROR_M: float(np.max(error)),
            NavigationKey.FINAL_ERROR_M: final, NavigationKey.DISTANCE_M: distance,
            NavigationKey.ERROR_PER_DISTANCE: final / distance if distance > 0 else None,
            NavigationKey.MODELLED: navigation is not None, NavigationKey.FIXES: fixes}


def navigation_metrics(run: Run) -> dict[str, dict[str, Any]]:
    """Per vehicle id (every vehicle of the run), its navigation metrics."""
    out = {}
    for vid in run.ids:
        truth = run.truth.get(vid)
        if truth is None:
            out[vid] = {**dict.fromkeys(NAVIGATION_KEYS), NavigationKey.MODELLED: vid in run.navigation,
                        NavigationKey.FIXES: 0}
            continue
        out[vid] = vehicle_navigation_metrics(truth, run.navigation.get(vid))
    return out


def believed_formation_error(truth: np.ndarray, navigation: np.ndarray | None,
                             controller: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t, error) of the formation error a follower believed, at its controller rows' ticks where it
    had a leader estimate (module docstring)."""
    ok = (controller["mode"] != ControllerMode.NO_LEADER_DATA) & np.isfinite(controller["est_x"]) \
        & np.isfinite(controller["l_d"])
    rows = controller[ok]
    if len(rows) == 0 or len(truth) == 0:
        return np.zeros(0), np.zeros(0)
    bx, by = believed_positions(truth, navigation)
    x = np.interp(rows["t"], truth["t"], bx)
    y = np.interp(rows["t"], truth["t"], by)
    sx, sy, _ = slot_position(rows["est_x"], rows["est_y"], rows["est_z"], rows["est_psi"], rows["l_d"],
                              rows["alpha_d"], 0.0)
    return rows["t"], np.hypot(x - sx, y - sy)


def believed_follower_metrics(run: Run) -> dict[str, dict[str, float | None]]:
    """Per follower, `BELIEVED_RMS_POSITION_ERROR_M` (None for one without controller rows)."""
    out: dict[str, dict[str, float | None]] = {}
    navigation: Mapping[str, np.ndarray] = run.navigation
    for fid in run.follower_ids:
        if fid not in run.truth or fid not in run.controller:
            out[fid] = {BELIEVED_RMS_POSITION_ERROR_M: None}
            continue
        _, err = believed_formation_error(run.truth[fid], navigation.get(fid),
                                          run.controller[fid])
        out[fid] = {BELIEVED_RMS_POSITION_ERROR_M: rms(err)}
    return out
