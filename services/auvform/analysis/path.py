"""How far the leader strayed from its path: the cross-track error of its true track (pure, but for
reading the logged trajectory).

The path is the leader trajectory's curve, sampled every `PATH_SAMPLE_S` seconds of trajectory time
from its start to `PATH_MARGIN_S` past the end of the run (a leader behind or ahead of schedule is
still measured against the curve), as a polyline; each truth position's error is its distance to the
nearest segment. The polyline's chords depart from a curve of radius R by c^2 / (8 R): 4e-5 m for
c = 7.5 cm (1.5 m/s) and R = 20 m.
"""

from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any, Final

import numpy as np

if TYPE_CHECKING:
    from auvform.analysis.load import Run


class LeaderKey:
    """The keys of `leader_path_metrics` (a public interface, as `auvform.analysis.metrics.MetricKey`)."""

    ID: Final = "id"
    RMS_CROSS_TRACK_ERROR_M: Final = "rms_cross_track_error_m"
    MAX_CROSS_TRACK_ERROR_M: Final = "max_cross_track_error_m"


PATH_SAMPLE_S = 0.05
PATH_MARGIN_S = 120.0


def cross_track_errors(x: np.ndarray, y: np.ndarray, path_x: np.ndarray, path_y: np.ndarray) -> np.ndarray:
    """Distance (m) of each point (x, y) to the polyline through (path_x, path_y)."""
    from scipy.spatial import cKDTree

    points = np.column_stack([path_x, path_y])
    query = np.column_stack([x, y])
    _, nearest = cKDTree(points).query(query)
    best = np.full(len(x), np.inf)
    for first in (nearest - 1, nearest):  # the segments on either side of the nearest vertex
        a = np.clip(first, 0, len(points) - 2)
        p0, p1 = points[a], points[a + 1]
        d = p1 - p0
        length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
        s = np.clip(np.einsum("ij,ij->i", query - p0, d) / length2, 0.0, 1.0)
        foot = p0 + s[:, None] * d
        best = np.minimum(best, np.hypot(*(query - foot).T))
    return best


def leader_path_metrics(run: Run) -> dict[str, Any] | None:
    """The mission leader's id, RMS and largest cross-track error (m) from its trajectory's path; None
    when the log has no leader truth or no logged trajectory."""
    from auvform.config.loader import spec_from_data
    from auvform.config.schema import TrajectorySpec
    from auvform.errors import ConfigError
    from auvform.onboard.factory import make_trajectory

    leader = next((v.id for v in run.vehicles if v.role == "leader"), None)
    if leader is None or leader not in run.truth or run.info is None or not run.info.config_json:
        return None
    raw = json.loads(run.info.config_json).get("leader_trajectory")
    try:
        trajectory = make_trajectory(spec_from_data(TrajectorySpec, raw, "leader_trajectory"))
    except ConfigError:
        return None
    rows = run.truth[leader]
    if len(rows) == 0:
        return None
    t0 = trajectory.t_start
    t = np.arange(t0, float(rows["t"][-1]) + PATH_MARGIN_S, PATH_SAMPLE_S)
    samples = [trajectory.sample(float(ti)) for ti in t]
    errors = cross_track_errors(rows["x"], rows["y"], np.array([s.x for s in samples]),
                                np.array([s.y for s in samples]))
    return {LeaderKey.ID: leader, LeaderKey.RMS_CROSS_TRACK_ERROR_M: math.sqrt(float(np.mean(errors ** 2))),
            LeaderKey.MAX_CROSS_TRACK_ERROR_M: float(errors.max())}
