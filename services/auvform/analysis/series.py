"""Reductions of a time series shared by the formation and the navigation metrics (pure)."""

from __future__ import annotations

import numpy as np


def rms(values: np.ndarray) -> float | None:
    """Root mean square, None for no values."""
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else None
