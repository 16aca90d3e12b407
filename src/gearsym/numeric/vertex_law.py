"""Theorem 3's inertia phase with the on-coming element free to slip (docs/theorem3.md,
"Early on-coming torque on coupled models"): at a state (t, w_in) the admissible actuations
(T_m, T_A, T_B) with the output on Definition 1's trajectory (the output equation of
Eq:DBTcom1-2), |T_m| <= T_avail(w_in), T_A zero or of its slip's sign (sign(k_A) T_A >= 0,
it never drives) and T_B zero or of its slip's sign (-sign(k_B) T_B >= 0) form a polygon.
The input's rate w_in' is affine in them, so its largest value is at a vertex, which SymPy
gives in closed form (``cform.inertia_vertices``): the vertex law."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..generated import cform
from .adapters import affine, conditions
from .types import Motor, Shift

#: The vertices, in the order ties are broken (the first wins: the open on-coming element of
#: Theorem 3's own law where it is as good): (name, the motor torque's bound +1/-1, or 0 for
#: the motor free and both elements at zero).
VERTICES = (("open", 1), ("early", 1), ("held", 0), ("open", -1), ("early", -1))
_STATE = ("w_in", "w_out", "dw_out", "T_m", "T_o")
#: Relative slack of the admissibility tests (the vertices are exact to rounding)
TOL = 1e-9


@dataclass(frozen=True)
class Vertex:
    """One vertex's affine forms: the free torque and w_in', each (offset, gains over
    :data:`_STATE`)."""

    free: str  # "T_A", "T_B" or "T_m"
    torque: tuple[float, np.ndarray]
    rate: tuple[float, np.ndarray]


def _vertex(sh: Shift, name: str) -> Vertex:
    free = {"open": "T_A", "early": "T_B", "held": "T_m"}[name]
    return Vertex(free, affine(cform.inertia_vertices, sh.consts, f"{free}_{name}", _STATE),
                  affine(cform.inertia_vertices, sh.consts, f"dw_in_{name}", _STATE))


def _eval(form: tuple[float, np.ndarray], xs: tuple) -> np.ndarray:
    out = form[0] + 0.0 * xs[0]
    for g, x in zip(form[1], xs):
        if g:
            out = out + g * x
    return out


def tie_up_rate(sh: Shift) -> float | None:
    """The change of w_in' along the direction in which the polygon is unbounded, if it is:
    at a fixed motor torque both elements take more torque of their slip's sign while the
    output equation holds (a tie-up: (dT_A, dT_B) = (s_A, -s_A C7/C8)), per unit of the
    off-going torque, times I_in. The law is bounded where it is <= 0 (or None: no tie-up), and the
    polygon's lowest w_in' is then -inf where it is < 0. C7, C8 != 0."""
    c = sh.consts
    sA, sB = np.sign(c["k_A"]), np.sign(c["k_B"])
    if sA * sB * c["C7"] / c["C8"] < 0:  # -s_B dT_B < 0: the on-coming element would drive
        return None
    return float(sA * (c["C3"] - c["C4"] * c["C7"] / c["C8"]))


def applies(sh: Shift) -> bool:
    """Whether the vertex law is Theorem 3's on this shift: an early on-coming torque may
    speed the held input (``early_on_coming_slows_held_input`` fails), the on-coming element
    is a friction one (a slipping one-way element carries no torque, Eq:torqueOWC), the
    motor moves the output and both element torques do (C5, C7, C8 != 0: every vertex
    exists) and the polygon's w_in' is bounded (no tie-up speeds the input)."""
    c = sh.consts
    if sh.on_kind.startswith("one-way") or 0.0 in (c["C5"], c["C7"], c["C8"]):
        return False
    rate = tie_up_rate(sh)
    return (not conditions(sh)["early_on_coming_slows_held_input"] > 0
            and (rate is None or rate <= 0))


@dataclass(frozen=True)
class VertexLaw:
    """The vertex law of one shift (:func:`vertex_law`)."""

    sign_A: float
    sign_B: float
    vertices: tuple[Vertex, ...]
    unbounded_below: bool  # a tie-up slows the input without bound: any hold is reachable

    def evaluate(self, motor: Motor, w, w_out, a_out, T_o) -> dict:
        """The vertices at the states (arrays): ``T_m``, ``T_A``, ``T_B``, ``dw_in`` (rows in
        :data:`VERTICES` order), ``ok`` (admissible), ``best`` (the row of the largest
        admissible w_in'), ``lowest`` (the smallest admissible w_in', -inf where a tie-up
        reaches any), ``any`` (the polygon is not empty)."""
        T_av = np.asarray(motor.T_avail(w), dtype=float) + 0.0 * w
        rows = {k: [] for k in ("T_m", "T_A", "T_B", "dw_in")}
        for (_, bound), v in zip(VERTICES, self.vertices):
            T_m = T_av * bound if bound else None
            if T_m is None:  # held: both elements at zero, the motor torque free
                xs = (w, w_out, a_out, 0.0 * w, T_o)
                T_m = _eval(v.torque, xs)
            else:
                xs = (w, w_out, a_out, T_m, T_o)
            tq = {"T_m": T_m, "T_A": 0.0 * w, "T_B": 0.0 * w}
            if v.free != "T_m":
                tq[v.free] = _eval(v.torque, xs)
            for k in ("T_m", "T_A", "T_B"):
                rows[k].append(tq[k])
            rows["dw_in"].append(_eval(v.rate, xs))
        out = {k: np.array(x) for k, x in rows.items()}
        scale = 1.0 + np.abs(out["T_m"]) + T_av
        with np.errstate(invalid="ignore"):
            ok = (np.isfinite(out["dw_in"]) & (self.sign_A * out["T_A"] >= -TOL * scale)
                  & (-self.sign_B * out["T_B"] >= -TOL * scale)
                  & (np.abs(out["T_m"]) <= T_av * (1 + TOL) + TOL))
        rate = np.where(ok, out["dw_in"], -np.inf)
        out["ok"], out["best"] = ok, np.argmax(rate, axis=0)
        out["any"] = ok.any(axis=0)
        low = np.where(ok, out["dw_in"], np.inf).min(axis=0)
        out["lowest"] = np.where(self.unbounded_below, -np.inf, low)
        return out


def vertex_law(sh: Shift) -> VertexLaw:
    """The vertex law's forms for one shift, from SymPy's closed forms."""
    c = sh.consts
    return VertexLaw(float(np.sign(c["k_A"])), float(np.sign(c["k_B"])),
                     tuple(_vertex(sh, name) for name, _ in VERTICES),
                     (tie_up_rate(sh) or 0.0) < 0)


def pick(ev: dict, row: np.ndarray, key: str) -> np.ndarray:
    """``ev[key]`` at the vertex ``row`` of every state."""
    return np.take_along_axis(ev[key], row[None, :], axis=0)[0]
