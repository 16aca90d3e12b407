"""Fitting the set ratios of a candidate to the designer's targets (issue 17, item 3;
docs/synthesis.md, "Ratio targets").

A candidate's gears have ratios that are functions of its sets' ring/sun ratios ``beta``
(screen.ratios_of, the speed law of each set). The targets are ranges: the first gear's
ratio, the spread (first over last forward ratio), the reverse ratio's magnitude, a
progressive step sequence (each step ``r_i / r_(i+1)`` no larger than the one before it), and
the ring/sun range that real teeth can make (a box on ``beta``, default 1.5 to 4.5). The
gear order decided at the nominal point must hold at the fitted one (forward ratios positive
and strictly decreasing, the reverse negative).

Each target is a violation in log-ratio terms (0 when met). The fit evaluates them on a grid
of the ``beta`` box (one batched SVD); if some grid point meets every target, the most even one
(least variance of the log steps) is refined by SciPy's bounded Nelder-Mead on the unevenness
with the violation as an exact penalty; if none does, Nelder-Mead minimises the summed
violation (the order weighted most) from the least violating grid point.
A candidate whose least violation is above :data:`TOL` cannot meet the targets;
the target with the largest violation there is the reason given.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .screen import ratios_of

TOL = 1e-9               # a violation below this (log units) is met
GRID = 25                # grid points per set ratio before the local fit
ORDER_GAP = 1e-6         # consecutive forward ratios must differ by more (relative)
BIG = 1e3                # violation where a gear is lost (no single degree of freedom)
ORDER_WEIGHT = 1e3       # the order of the gears outweighs the ratio targets in the fit


@dataclass(frozen=True)
class Targets:
    """The ratio targets (``None``: no target)."""

    first: tuple[float, float] | None = None          # first-gear ratio range
    spread: tuple[float, float] | None = None         # r_1 / r_F range
    reverse: tuple[float, float] | None = None        # |r_R| range
    progressive: bool = False                         # steps non-increasing
    ring_sun: tuple[float, float] = (1.5, 4.5)        # the beta box

    @property
    def active(self) -> bool:
        return any(x is not None for x in (self.first, self.spread, self.reverse)) \
            or self.progressive

    def to_dict(self) -> dict:
        return {"first": self.first, "spread": self.spread, "reverse": self.reverse,
                "progressive": self.progressive, "ring_sun": self.ring_sun}


NAMES = ("order", "first", "spread", "reverse", "progressive")
WHY = {"order": "the gears cannot keep their order and signs inside the ring/sun range",
       "first": "the first-gear ratio cannot reach the wanted range",
       "spread": "the spread cannot reach the wanted range",
       "reverse": "the reverse ratio cannot reach the wanted range",
       "progressive": "the steps cannot be made progressive (each no larger than the last)"}


def _range_violation(x: np.ndarray, rng: tuple[float, float] | None) -> np.ndarray:
    if rng is None:
        return np.zeros_like(x)
    lo, hi = np.log(rng[0]), np.log(rng[1])
    return np.maximum(lo - x, 0.0) + np.maximum(x - hi, 0.0)


def violations(ratios: np.ndarray, forward: int, reverse: bool, t: Targets) -> np.ndarray:
    """Per point (rows of ``ratios``: forward gears then the reverse), the violation of each
    target of :data:`NAMES` (columns), in log units."""
    r = np.atleast_2d(ratios)
    fwd = r[:, :forward]
    bad = ~np.isfinite(r).all(axis=1) | (fwd <= 0).any(axis=1)
    if reverse:
        bad |= ~(r[:, forward] < 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        lf = np.log(np.where(fwd > 0, fwd, 1.0))
        steps = lf[:, :-1] - lf[:, 1:]                       # log r_i - log r_(i+1) > 0
        order = np.maximum(np.log1p(ORDER_GAP) - steps, 0.0).sum(axis=1)
        first = _range_violation(lf[:, 0], t.first)
        spread = _range_violation(lf[:, 0] - lf[:, -1], t.spread)
        if reverse and t.reverse is not None:
            rv = _range_violation(np.log(np.where(r[:, forward] < 0, -r[:, forward], 1.0)),
                                  t.reverse)
        else:
            rv = np.zeros(len(r))
        prog = np.maximum(steps[:, 1:] - steps[:, :-1], 0.0).sum(axis=1) if t.progressive \
            else np.zeros(len(r))
    v = np.stack([order, first, spread, rv, prog], axis=1)
    v[bad] = BIG
    return v


def unevenness(ratios: np.ndarray, forward: int) -> np.ndarray:
    """Variance of the log steps of the forward gears (0: a geometric progression)."""
    r = np.atleast_2d(ratios)[:, :forward]
    with np.errstate(invalid="ignore", divide="ignore"):
        lf = np.log(np.where(r > 0, r, 1.0))
    steps = lf[:, :-1] - lf[:, 1:]
    return steps.var(axis=1) if steps.shape[1] > 1 else np.zeros(len(r))


@dataclass
class Fit:
    """The fitted set ratios, the ratios there and whether the targets are met."""

    betas: tuple[float, ...]
    ratios: tuple[float, ...]
    met: bool
    violation: dict[str, float]
    reason: str | None             # a key of WHY when not met


def fit(layout, elements, gears: Sequence[Sequence[int]], forward: int, reverse: bool,
        t: Targets) -> Fit:
    """Fit the set ratios of one candidate to the targets ``t``: on a grid of the ring/sun
    box, the most even feasible point if there is one, else the least violating point
    refined by SciPy's Nelder-Mead (bounded) on the summed violation; then, feasible, the
    unevenness refined with the violation as an exact penalty. Met: every violation at most
    :data:`TOL`."""
    from scipy.optimize import minimize

    subsets = np.array([list(g) for g in gears], dtype=np.intp)
    n = len(layout.types)
    lo, hi = t.ring_sun
    axes = [np.linspace(lo, hi, GRID)] * n
    pts = np.stack([a.ravel() for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    bounds = [(lo, hi)] * n

    def at(x: np.ndarray) -> np.ndarray:
        return ratios_of(layout, elements, subsets, np.asarray(x, dtype=float)[None, :])[0]

    def total(r: np.ndarray) -> np.ndarray:
        # the order weighs most: the best point found keeps the gears (its reason is a target)
        v = violations(r, forward, reverse, t)
        return v.sum(axis=1) + ORDER_WEIGHT * v[:, 0]

    def even(r: np.ndarray) -> np.ndarray:
        return np.nan_to_num(unevenness(r, forward), nan=BIG)

    table = ratios_of(layout, elements, subsets, pts)
    v = total(table)
    feasible = v <= TOL
    if feasible.any():
        idx = np.flatnonzero(feasible)
        x = pts[idx[int(np.argmin(even(table[idx])))]]
    else:
        x0 = pts[int(np.argmin(v))]
        res = minimize(lambda z: float(total(at(z)[None])[0]), x0, method="Nelder-Mead",
                       bounds=bounds, options={"xatol": 1e-10, "fatol": 1e-12})
        x = res.x if res.fun < float(total(at(x0)[None])[0]) else x0
    if float(total(at(x)[None])[0]) <= TOL and forward > 2:
        res = minimize(lambda z: float(even(at(z)[None])[0] + BIG * total(at(z)[None])[0]),
                       x, method="Nelder-Mead", bounds=bounds,
                       options={"xatol": 1e-10, "fatol": 1e-14})
        if float(total(at(res.x)[None])[0]) <= TOL:
            x = res.x
    r = at(x)
    viol = violations(r[None], forward, reverse, t)[0]
    met = bool(viol.max() <= TOL)
    reason = None if met else NAMES[int(np.argmax(viol))]
    return Fit(tuple(float(b) for b in x), tuple(float(y) for y in r), met,
               dict(zip(NAMES, (float(y) for y in viol))), reason)


__all__ = ["Targets", "Fit", "fit", "violations", "unevenness", "NAMES", "WHY", "TOL"]
