"""A small bounded Nelder-Mead minimiser (derivative-free; no scipy).

The search runs in the unit cube: each parameter is scaled to [0, 1] over its bounds, so one step
size suits every parameter, and every trial point is clipped onto the box (so the objective is never
asked about a point outside the bounds). The objective takes a *batch* of points and returns their
values, so that the points the method needs together (the initial simplex, a shrink) can be evaluated
in parallel. Results are cached: a point met twice is evaluated once, and the budget counts distinct
evaluations. Pure code: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

Point = tuple[float, ...]
BatchObjective = Callable[[list[Point]], list[float]]

# Standard coefficients: reflection, expansion, contraction, shrink.
_ALPHA, _GAMMA, _RHO, _SIGMA = 1.0, 2.0, 0.5, 0.5


@dataclass(frozen=True)
class OptimResult:
    """The best point found, its value, how many distinct points were evaluated and why it stopped."""

    x: Point
    fx: float
    evaluations: int
    converged: bool
    history: tuple[tuple[Point, float], ...]
    """Every distinct evaluated point and its value, in evaluation order."""


class _Budget(Exception):
    pass


class _Evaluator:
    """Maps unit-cube points to the user's box, caches values and enforces the budget."""

    def __init__(self, f: BatchObjective, lower: Sequence[float], upper: Sequence[float], budget: int,
                 digits: int) -> None:
        self.f, self.lower, self.upper, self.budget, self.digits = f, lower, upper, budget, digits
        self.cache: dict[Point, float] = {}
        self.history: list[tuple[Point, float]] = []

    def to_box(self, u: Point) -> Point:
        return tuple(round(lo + ui * (hi - lo), self.digits) if hi > lo else lo
                     for ui, lo, hi in zip(u, self.lower, self.upper, strict=True))

    def values(self, us: list[Point]) -> list[float]:
        xs = [self.to_box(u) for u in us]
        new = list(dict.fromkeys(x for x in xs if x not in self.cache))
        if len(self.cache) + len(new) > self.budget:
            new = new[: self.budget - len(self.cache)]
            if new:
                self._evaluate(new)
            raise _Budget
        if new:
            self._evaluate(new)
        return [self.cache[x] for x in xs]

    def _evaluate(self, xs: list[Point]) -> None:
        values = self.f(xs)
        if len(values) != len(xs):
            raise ValueError(f"the objective returned {len(values)} values for {len(xs)} points")
        for x, v in zip(xs, values, strict=True):
            v = float(v) if math.isfinite(v) else math.inf  # NaN would break the ordering
            self.cache[x] = v
            self.history.append((x, v))


def _clip(u: Sequence[float]) -> Point:
    return tuple(min(1.0, max(0.0, v)) for v in u)


def _lerp(a: Point, b: Point, t: float) -> Point:
    """a + t (b - a), clipped onto the unit cube."""
    return _clip([ai + t * (bi - ai) for ai, bi in zip(a, b, strict=True)])


def nelder_mead(f: BatchObjective, x0: Sequence[float], lower: Sequence[float], upper: Sequence[float], *,
                budget: int = 50, initial_step: float = 0.2, xtol: float = 1e-3, ftol: float = 1e-9,
                digits: int = 6) -> OptimResult:
    """Minimise `f` over the box [lower, upper] starting from `x0` (clipped onto the box).

    `initial_step` is the simplex edge as a fraction of each range; the search stops when the simplex
    is smaller than `xtol` (fraction of the ranges) and its values differ by less than `ftol`
    (relative), or when `budget` distinct points have been evaluated. Points are rounded to `digits`
    decimals, which makes the cache effective and the results reproducible as text.
    """
    n = len(x0)
    if not (n == len(lower) == len(upper)) or n == 0:
        raise ValueError("x0, lower and upper must have the same, non-zero length")
    if any(not (lo <= hi) for lo, hi in zip(lower, upper, strict=True)):
        raise ValueError(f"every lower bound must be <= its upper bound (got {list(lower)}, {list(upper)})")
    if budget < n + 1:
        raise ValueError(f"the budget must allow the initial simplex: at least {n + 1} evaluations "
                         f"(got {budget})")
    ev = _Evaluator(f, list(lower), list(upper), budget, digits)
    u0 = _clip([(x - lo) / (hi - lo) if hi > lo else 0.0 for x, lo, hi in zip(x0, lower, upper, strict=True)])
    simplex = [u0]
    for i in range(n):
        # Step inwards when a step outwards would leave the box.
        step = initial_step if u0[i] + initial_step <= 1.0 else -initial_step
        simplex.append(tuple(u + (step if j == i else 0.0) for j, u in enumerate(u0)))
    converged = False
    try:
        values = ev.values(simplex)
        # Cached points cost no budget: bound the iterations too, in case clipping makes the search cycle.
        for _ in range(100 * budget):
            order = sorted(range(n + 1), key=lambda k: values[k])
            simplex, values = [simplex[k] for k in order], [values[k] for k in order]
            size = max(max(abs(a - b) for a, b in zip(v, simplex[0], strict=True)) for v in simplex[1:])
            spread = values[-1] - values[0]
            if size <= xtol and (spread <= ftol * max(1.0, abs(values[0])) or not math.isfinite(spread)):
                converged = True
                break
            centroid = tuple(sum(v[j] for v in simplex[:-1]) / n for j in range(n))
            worst = simplex[-1]
            reflected = _lerp(centroid, worst, -_ALPHA)
            (fr,) = ev.values([reflected])
            if fr < values[0]:
                expanded = _lerp(centroid, worst, -_GAMMA)
                (fe,) = ev.values([expanded])
                simplex[-1], values[-1] = (expanded, fe) if fe < fr else (reflected, fr)
                continue
            if fr < values[-2]:
                simplex[-1], values[-1] = reflected, fr
                continue
            # Contract: outside (towards the reflection) if it beat the worst, else inside.
            target, ft = (reflected, fr) if fr < values[-1] else (worst, values[-1])
            contracted = _lerp(centroid, target, _RHO)
            (fc,) = ev.values([contracted])
            if fc < ft:
                simplex[-1], values[-1] = contracted, fc
                continue
            best = simplex[0]
            simplex = [best] + [_lerp(best, v, _SIGMA) for v in simplex[1:]]
            values = [values[0], *ev.values(simplex[1:])]
    except _Budget:
        pass
    best_x, best_f = min(ev.history, key=lambda item: item[1])
    return OptimResult(best_x, best_f, len(ev.history), converged, tuple(ev.history))
