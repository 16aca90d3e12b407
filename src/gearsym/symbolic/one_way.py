"""The one-way elements a shift engages in neither of its gears (issue 16): their slips.

In the shift A -> B the common elements are locked and the motion has two degrees of
freedom (w_in, w_out); every other element's slip ``omega_a - omega_b`` is a linear form
``s_in w_in + s_out w_out`` of them (:func:`gearsym.symbolic.kinematics.shift`). A one-way
element engaged in neither gear must freewheel, slip < 0, all through the shift
(Eq:torqueOWC: slip > 0 cannot occur; it would lock and carry instead). At gear-X speed,
w_in = r_X w_out, its slip is ``(s_in r_X + s_out) w_out``; a construction that keeps w_in
between the two gears' speeds keeps it between those two values.
"""

from __future__ import annotations

import sympy as sp

from .model import ShiftModel


def idle_one_way(sm: ShiftModel) -> tuple[str, ...]:
    """The one-way elements engaged in neither gear of the shift, in the file's order."""
    top = sm.topology
    engaged = {*top.gear(sm.gear_a), *top.gear(sm.gear_b)}
    return tuple(e.name for e in top.elements if e.one_way and e.name not in engaged)


def idle_one_way_slips(sm: ShiftModel, r_A: sp.Expr, r_B: sp.Expr) -> dict[str, sp.Expr]:
    """Per idle one-way element E (:func:`idle_one_way`) its slip per unit output speed in
    gear A (``one_way_A:E``, at w_in = r_A w_out) and in gear B (``one_way_B:E``), and its gain
    in the input speed (``one_way_in:E`` = d slip / d w_in), in closed form; empty where the
    shift has none. The slip anywhere in the shift: ``one_way_in (w_in - r_A w_out) +
    one_way_A w_out``."""
    top = sm.topology
    zero = (sp.Integer(0), sp.Integer(0))
    out: dict[str, sp.Expr] = {}
    for name in idle_one_way(sm):
        e = top.element(name)
        sa, sb = (sm.speed.get(x, zero) if x is not None else zero for x in (e.a, e.b))
        s_in, s_out = sa[0] - sb[0], sa[1] - sb[1]  # slip = omega_a - omega_b
        out[f"one_way_A:{name}"] = sp.factor(s_in * r_A + s_out)
        out[f"one_way_B:{name}"] = sp.factor(s_in * r_B + s_out)
        out[f"one_way_in:{name}"] = sp.factor(s_in)
    return out
