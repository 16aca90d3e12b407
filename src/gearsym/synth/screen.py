"""The numeric screen: degrees of freedom and ratios of every gear from the speed constraints
(docs/topology-format.md, "Kinematics"), by linear algebra in NumPy, no SymPy.

The unknowns are the speeds of a layout's shafts (the housing's is 0). The rows are, per set,

    simple:         w_sun + beta w_ring - (1 + beta) w_carrier = 0
    double-pinion:  w_sun - beta w_ring - (1 - beta) w_carrier = 0

and per engaged element ``w_a - w_b = 0`` (clutch) or ``w_a = 0`` (brake). A gear leaves
``shafts - rank`` degrees of freedom; with one, the null vector ``w`` gives the ratio
``w_input / w_output``.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import combinations

import numpy as np

from .space import DOUBLE, Element, Layout

RANK_TOL = 1e-9      # relative to the largest singular value
CHUNK = 20000        # gear subsets per batched SVD (bounds the memory of a big layout)
MOVE_TOL = 1e-9      # a null-vector component below this (unit vector) is "still"


def set_rows(layout: Layout, betas: Sequence[float] | np.ndarray) -> np.ndarray:
    """One row per set over the shaft speeds (members on the housing drop out). With
    ``betas`` of shape (P, n), one such matrix per point: shape (P, n, shafts)."""
    B = np.asarray(betas, dtype=float)
    flat = B.ndim == 1
    B = B.reshape(-1, len(layout.types))
    rows = np.zeros((B.shape[0], len(layout.types), len(layout.shafts)))
    for i, kind in enumerate(layout.types):
        b = B[:, i]
        coef = (np.ones_like(b), -b, b - 1.0) if kind == DOUBLE else (np.ones_like(b), b, -1.0 - b)
        for m in range(3):
            s = layout.shaft_of((i, m))
            if s is not None:
                rows[:, i, s] += coef[m]
    return rows[0] if flat else rows


def element_rows(layout: Layout, elements: Sequence[Element]) -> np.ndarray:
    """One row per element: its slip ``w_a - w_b`` (``w_a`` for a brake)."""
    rows = np.zeros((len(elements), len(layout.shafts)))
    for k, (kind, a, b) in enumerate(elements):
        rows[k, a] = 1.0
        if kind == "C":
            rows[k, b] = -1.0
    return rows


def free_dof(layout: Layout, betas: Sequence[float]) -> int:
    """Degrees of freedom with nothing engaged, at ``betas``."""
    rows = set_rows(layout, betas)
    return len(layout.shafts) - int(np.linalg.matrix_rank(rows, tol=None))


def gear_table(layout: Layout, elements: Sequence[Element], size: int,
               betas: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Every ``size``-subset of ``elements`` that is a gear at ``betas``: one degree of
    freedom, input and output both moving. Returns the subsets (rows of element indices)
    and their ratios ``w_input / w_output``; batched over the subsets."""
    subsets = np.array(list(combinations(range(len(elements)), size)), dtype=np.intp)
    if subsets.size == 0:
        return subsets.reshape(0, size), np.zeros(0)
    ratios = [ratios_of(layout, elements, subsets[i:i + CHUNK], betas)
              for i in range(0, len(subsets), CHUNK)]
    return subsets, np.concatenate(ratios)


def ratios_of(layout: Layout, elements: Sequence[Element], subsets: np.ndarray,
              betas: Sequence[float] | np.ndarray) -> np.ndarray:
    """The ratio of each gear (a row of element indices) at ``betas``; NaN where the gear
    does not leave exactly one degree of freedom with input and output moving. With
    ``betas`` of shape (P, n), an array (P, gears), one row per point (one batched SVD)."""
    S = set_rows(layout, betas)
    flat = S.ndim == 2
    S = S.reshape(-1, *S.shape[-2:])
    P, n, s = S.shape
    N = len(subsets)
    E = element_rows(layout, elements)[subsets]                      # N, g, s
    A = np.concatenate([np.broadcast_to(S[:, None], (P, N, n, s)),
                        np.broadcast_to(E[None], (P, N, *E.shape[1:]))], axis=2)
    _, sv, vt = np.linalg.svd(A)                 # batched; vt[..., -1, :] spans the null space
    scale = np.maximum(sv[..., :1], 1.0)
    rank = (sv > RANK_TOL * scale).sum(axis=-1)
    w = vt[..., -1, :]
    wi, wo = w[..., layout.input], w[..., layout.output]
    ok = (rank == s - 1) & (np.abs(wi) > MOVE_TOL) & (np.abs(wo) > MOVE_TOL)
    out = np.full((P, N), np.nan)
    out[ok] = wi[ok] / wo[ok]
    return out[0] if flat else out


def _unit_input(layout: Layout, rows: np.ndarray) -> np.ndarray | None:
    """The speeds left by ``rows`` when they leave one degree of freedom that moves the
    input, scaled to ``w_input = 1``; None otherwise."""
    _, sv, vt = np.linalg.svd(rows)
    s = len(layout.shafts)
    rank = int((sv > RANK_TOL * max(sv[0], 1.0)).sum())
    w = vt[-1]
    if rank != s - 1 or abs(w[layout.input]) <= MOVE_TOL:
        return None
    return w / w[layout.input]


def one_way_brakes(layout: Layout, elements: Sequence[Element],
                   gears: Sequence[Sequence[int]], forward: int,
                   betas: Sequence[float]) -> list[int]:
    """The brakes of a candidate that may be one-way brakes (format page: ``shaft`` is its
    ``b``, the housing its ``a``, so its slip is ``-w_shaft``; it carries ``T >= 0`` stuck
    and freewheels at negative slip) with the input driven forward (``w_input > 0``):

    - in every gear that does not engage it, it freewheels: ``w_shaft > 0``;
    - every gear that engages it is a forward gear (``gears[:forward]``) in which it carries
      a driving torque in its locking direction: released with the output held, its slip
      rises with the input (``k > 0`` in ``slip = k (w_input - r w_output)``; by virtual
      power its static torque is ``T_m / k``), the premise of Theorem 1;
    - it is the off-going element of some upshift (engaged in gear i, not in i + 1).

    The first two exclude it from being the on-coming element of an upshift (there it would
    turn backwards in the gear before), so it is engaged in gears 1..i with i < forward."""
    S = set_rows(layout, betas)
    E = element_rows(layout, elements)
    held_out = np.zeros((1, len(layout.shafts)))
    held_out[0, layout.output] = 1.0
    free = {j: _unit_input(layout, np.vstack([S, E[list(g)]])) for j, g in enumerate(gears)}
    out = []
    for k, (kind, a, _) in enumerate(elements):
        if kind != "B":
            continue
        engaged = [j for j, g in enumerate(gears) if k in g]
        if not any(j < forward - 1 and j + 1 not in engaged for j in engaged) or \
                any(j >= forward for j in engaged):
            continue
        ok = True
        for j, g in enumerate(gears):
            if j in engaged:
                rest = [x for x in g if x != k]
                w = _unit_input(layout, np.vstack([S, E[rest], held_out]))
                ok = w is not None and -w[a] > MOVE_TOL
            else:
                w = free[j]
                ok = w is not None and w[a] > MOVE_TOL
            if not ok:
                break
        if ok:
            out.append(k)
    return out
