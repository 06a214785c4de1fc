"""A budgeted Nelder-Mead from a start point, in the unit box of the bounds (SciPy's implementation).

The local search of `auvsim tune --sampler nelder-mead`: for budgets of a few tens of points and a
good start (the mission's own values), where the paper scenarios' measurements (README, `auvsim
tune`) favour it over Optuna's global samplers. The search runs in the unit cube, each parameter
scaled to [0, 1] over its bounds (logarithmically where asked), so that one simplex size suits
every parameter; SciPy clips every point onto the box. The initial simplex steps `initial_step` of
each range from the start, inwards where outwards would leave the box, and is evaluated as one
batch (its points run in parallel); after it the method needs one point at a time.

Pure code: `evaluate` gets points in the user's units, rounded to `digits` decimals; a point met
twice is evaluated once (points in `known` are never evaluated), and the budget counts distinct
points, `known` ones included. The same start, bounds and values give the same points, which is
how a stored search resumes: replayed from `known`, it asks for new points only where it stopped.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

Point = tuple[float, ...]
BatchEvaluate = Callable[[list[Point]], list[float]]

XATOL = 1e-3
"""The simplex size (a fraction of each range) below which, with equal values at its vertices, it stops."""


@dataclass(frozen=True)
class NelderMeadResult:
    """The best point met, its value and the number of distinct points met."""

    x: Point
    fx: float
    points: int


class _BudgetSpent(Exception):
    pass


@dataclass(frozen=True)
class _Box:
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    log: tuple[bool, ...]
    digits: int

    def to_box(self, u: Sequence[float] | np.ndarray) -> Point:
        xs = []
        for ui, lo, hi, log in zip(u, self.lower, self.upper, self.log, strict=True):
            ui = min(1.0, max(0.0, float(ui)))
            x = lo * (hi / lo) ** ui if log else lo + ui * (hi - lo)
            # Rounding must not step over a bound that has more decimals than `digits`.
            xs.append(min(hi, max(lo, round(x, self.digits))))
        return tuple(xs)

    def to_unit(self, x: Sequence[float]) -> np.ndarray:
        us = [math.log(xi / lo) / math.log(hi / lo) if log else (xi - lo) / (hi - lo)
              for xi, lo, hi, log in zip(x, self.lower, self.upper, self.log, strict=True)]
        return np.clip(np.array(us), 0.0, 1.0)


def nelder_mead(evaluate: BatchEvaluate, start: Sequence[float], lower: Sequence[float],
                upper: Sequence[float], log: Sequence[bool] | None = None, *, budget: int,
                digits: int = 4, initial_step: float = 0.2,
                known: Mapping[Point, float] | None = None) -> NelderMeadResult:
    """Minimise over the box [lower, upper] from `start` (clipped onto it) until `budget` distinct
    points have values, or the simplex is smaller than `XATOL` of the ranges with equal values."""
    n = len(start)
    log = tuple(log) if log is not None else (False,) * n
    if n == 0 or not n == len(lower) == len(upper) == len(log):
        raise ValueError("start, lower, upper and log must have the same, non-zero length")
    if any(not lo < hi for lo, hi in zip(lower, upper, strict=True)):
        raise ValueError(f"every lower bound must be < its upper bound (got {list(lower)}, {list(upper)})")
    if any(lg and lo <= 0 for lg, lo in zip(log, lower, strict=True)):
        raise ValueError("a log scale needs a positive lower bound")
    if budget < 1:
        raise ValueError(f"the budget must be at least 1 point (got {budget})")
    if not 0.0 < initial_step <= 1.0:
        raise ValueError(f"initial_step must be in (0, 1] (got {initial_step})")
    box = _Box(tuple(map(float, lower)), tuple(map(float, upper)), log, digits)
    values: dict[Point, float] = dict(known or {})

    def batch(us: list[np.ndarray]) -> list[float]:
        xs = [box.to_box(u) for u in us]
        new = [x for x in dict.fromkeys(xs) if x not in values]
        room = max(0, budget - len(values))
        if new[:room]:
            for x, v in zip(new[:room], evaluate(new[:room]), strict=True):
                values[x] = float(v) if not math.isnan(v) else math.inf  # NaN would break the ordering
        if len(new) > room:
            raise _BudgetSpent
        return [values[x] for x in xs]

    u0 = box.to_unit(start)
    simplex = [u0]
    for i in range(n):
        step = np.zeros(n)
        step[i] = initial_step if u0[i] + initial_step <= 1.0 else -initial_step
        simplex.append(u0 + step)
    try:
        batch(simplex)  # the initial simplex in one batch; SciPy then finds its values known
        minimize(lambda u: batch([u])[0], u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
                 options={"initial_simplex": np.array(simplex), "xatol": XATOL, "fatol": 0.0,
                          # Known points cost no budget: bound the iterations too, in case
                          # clipping at the bounds makes the simplex cycle.
                          "maxfev": 100 * budget, "maxiter": 100 * budget})
    except _BudgetSpent:
        pass
    best = min(values, key=lambda x: values[x])
    return NelderMeadResult(best, values[best], len(values))
