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
    return subsets, ratios_of(layout, elements, subsets, betas)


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
