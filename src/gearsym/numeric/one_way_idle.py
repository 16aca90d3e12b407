"""One-way elements a shift engages in neither gear (issue 16): where one would lock.

Such an element must freewheel (slip < 0) in gear A, through the shift and in gear B
(Eq:torqueOWC: a positive slip cannot occur, it locks and carries instead, and the
transmission is not in the modelled state). Its slip is linear in (w_in, w_out): the shift's
generated constants carry it per unit output speed at gear-A speed (``one_way_A:E``), at
gear-B speed (``one_way_B:E``) and its input gain (``one_way_in:E``), from SymPy
(:mod:`gearsym.symbolic.one_way`). Theorems 1 and 3 and the braking shifts keep w_in between
the two gears' speeds (the n_max hold of Theorem 3 and of the braking downshift too: the
input waits below gear-B speed), so the two ends and the output's direction decide;
Theorem 2's speed phase raises the input above gear-A speed by Delta_M
(:func:`locks_above_gear_A`).
"""

from __future__ import annotations

import numpy as np

from .types import Shift


def idle_one_way(sh: Shift) -> tuple[str, ...]:
    """The one-way elements ``sh`` engages in neither gear, in the topology file's order."""
    return tuple(k.split(":", 1)[1] for k in sh.consts if k.startswith("one_way_A:"))


def turning(w_out0, a_out) -> np.ndarray:
    """The output's direction: ``w_out0``'s, at standstill ``a_out``'s (0: it stays)."""
    w0, a = np.asarray(w_out0, dtype=float), np.asarray(a_out, dtype=float)
    return np.where(w0 != 0, np.sign(w0), np.sign(a))


def idle_locks(sh: Shift, w_out0, a_out) -> dict[str, np.ndarray]:
    """Per idle one-way element, where it would lock at gear-A or gear-B speed (its slip
    there, ``one_way_X:E`` times the output's direction, > 0)."""
    d = turning(w_out0, a_out)
    c = sh.consts
    return {e: (c[f"one_way_A:{e}"] * d > 0) | (c[f"one_way_B:{e}"] * d > 0)
            for e in idle_one_way(sh)}


def locks_above_gear_A(sh: Shift, w_out, w_in) -> dict[str, np.ndarray]:
    """Per idle one-way element, where it would lock at input speed ``w_in`` and output
    speed ``w_out`` (Theorem 2's transfer start, the input Delta_M above gear-A speed): its
    slip ``one_way_in (w_in - r_A w_out) + one_way_A w_out`` > 0."""
    c = sh.consts
    w_out, w_in = np.asarray(w_out, dtype=float), np.asarray(w_in, dtype=float)
    with np.errstate(invalid="ignore"):
        return {e: c[f"one_way_in:{e}"] * (w_in - c["r_A"] * w_out)
                + c[f"one_way_A:{e}"] * w_out > 0 for e in idle_one_way(sh)}


def first_lock(locks: dict[str, np.ndarray], shape) -> tuple[np.ndarray, np.ndarray]:
    """(where any element locks, the first one's name there; "" elsewhere)."""
    name = np.full(shape, "", dtype=object)
    for e, x in reversed(list(locks.items())):
        name = np.where(np.broadcast_to(x, shape), e, name)
    return name != "", name
