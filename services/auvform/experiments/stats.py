"""Small statistics for sweeps: Student t quantiles and confidence intervals of a mean (SciPy)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from scipy import stats as _stats


def t_quantile(p: float, df: float) -> float:
    """The t with P(T <= t) = p for Student's t distribution with `df` degrees of freedom."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must be in (0, 1) (got {p})")
    if not df > 0.0:
        raise ValueError(f"degrees of freedom must be > 0 (got {df})")
    return float(_stats.t.ppf(p, df))


@dataclass(frozen=True)
class MeanCI:
    """The mean of `n` values and the half-width of its two-sided confidence interval (None if n < 2)."""

    mean: float | None
    half_width: float | None
    n: int


def mean_ci(values: Iterable[float | None], level: float = 0.95) -> MeanCI:
    """Mean and Student t confidence interval of the finite values (None and NaN are left out)."""
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    n = len(xs)
    if n == 0:
        return MeanCI(None, None, 0)
    # math.fsum keeps the mean exact to the last bit (and equal to the results' own means).
    mean = math.fsum(xs) / n
    if n < 2:
        return MeanCI(mean, None, n)
    sd = math.sqrt(math.fsum((x - mean) ** 2 for x in xs) / (n - 1))
    return MeanCI(mean, t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n), n)
