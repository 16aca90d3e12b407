"""Reduced equations of motion of every gear and shift, derived from the topology.

Shafts are rigid bodies, planetary sets and meshes ideal speed constraints whose tooth forces
do no work, shift elements act by the format's sign convention (``-T`` on ``a``, ``+T`` on
``b``). The projection on the free speeds q = (w_in, w_out) (Jourdain's principle: the
constraint forces do no virtual power) gives the mass-matrix form

    M q' = -D q + [T_m, -T_o / final_drive]^T + B [T_A, T_B]^T,

kept apart as in ``sympy.physics.mechanics``, and from it the paper's C-form
(Eq:DBTcom1, Eq:DBTcom2):

    I_in  w_in'  = C1 X + C2 Y + C3 T_A + C4 T_B
    I_out w_out' = C5 X + C6 Y + C7 T_A + C8 T_B.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..errors import GearsymError
from . import kinematics
from .topology import HOUSING, Topology

w_in, w_out, T_m, T_o, X, Y, t = sp.symbols("w_in w_out T_m T_o X Y t", real=True)


class ElementTorque(sp.Symbol):
    """An element's torque ``T_<element>``: a class apart, so that an element named ``m`` or
    ``o`` is never the motor torque ``T_m`` or the load ``T_o`` (parameters are apart too,
    :class:`~gearsym.symbolic.topology.Parameter`). Sorts and prints as a plain Symbol."""

    @classmethod
    def class_key(cls):  # noqa: D102
        return sp.Symbol.class_key()


def element_torque(element: str) -> sp.Symbol:
    """The torque symbol of a shift element (the format's sign convention: -T on a, +T on b)."""
    return ElementTorque(f"T_{element}", real=True)


COEFFICIENTS = tuple(f"C{i}" for i in range(1, 9))


@dataclass(frozen=True)
class ShiftModel:
    """The reduced two-degree-of-freedom model of the shift ``gear_a -> gear_b``.

    ``mass_matrix`` M, ``damping_matrix`` D and ``element_matrix`` B (columns: T_A, T_B)
    are 2x2 SymPy matrices in the topology's parameter symbols; ``coefficients`` maps
    C1..C8 to closed forms. ``X = T_m - (D q)[0]`` and ``Y = -T_o/final_drive - (D q)[1]``;
    when only the input and output shafts are damped these are the paper's
    ``-c_in w_in + T_m`` and ``-c_out w_out - T_o/final_drive``.
    """

    topology: Topology
    gear_a: str
    gear_b: str
    element_a: str
    element_b: str
    common: tuple[str, ...]
    speed: dict[str, tuple[sp.Expr, sp.Expr]]
    mass_matrix: sp.Matrix
    damping_matrix: sp.Matrix
    element_matrix: sp.Matrix
    coefficients: dict[str, sp.Expr]

    @property
    def name(self) -> str:
        return f"{self.gear_a}:{self.gear_b}"

    @property
    def T_A(self) -> sp.Symbol:
        return element_torque(self.element_a)

    @property
    def T_B(self) -> sp.Symbol:
        return element_torque(self.element_b)

    @property
    def q(self) -> sp.Matrix:
        return sp.Matrix([w_in, w_out])

    def forcing(self) -> sp.Matrix:
        """Right-hand side f of ``M q' = f`` in w_in, w_out, T_m, T_o, T_A, T_B."""
        F = self.topology.final_drive
        external = sp.Matrix([T_m, -T_o / F])
        return -self.damping_matrix * self.q + external + self.element_matrix * sp.Matrix(
            [self.T_A, self.T_B])

    def c_form(self) -> tuple[sp.Expr, sp.Expr]:
        """Right-hand sides of the C-form (``I_in w_in'`` and ``I_out w_out'``) in X, Y, T."""
        C = self.coefficients
        return (C["C1"] * X + C["C2"] * Y + C["C3"] * self.T_A + C["C4"] * self.T_B,
                C["C5"] * X + C["C6"] * Y + C["C7"] * self.T_A + C["C8"] * self.T_B)

    def xy(self) -> tuple[sp.Expr, sp.Expr]:
        """X and Y in the speeds and external torques."""
        Dq = self.damping_matrix * self.q
        return (T_m - Dq[0], -T_o / self.topology.final_drive - Dq[1])


class _Common:
    """The shift's shaft speeds over one common denominator ``q`` (polynomial numerators),
    so that M, D, B and the C-form coefficients are sums and products of polynomials with
    one cancellation each, not one per operation (the results are the same field elements:
    a cancelled fraction is a normal form)."""

    def __init__(self, field: kinematics.Field, speed: dict[str, tuple]) -> None:
        ring = field.domain.field.ring
        self._field, self._ring = field.domain.field, ring
        q = ring.one
        for v in speed.values():
            for x in v:
                q = q.lcm(x.denom)
        self.q = q
        self._speed = {k: tuple(x.numer * q.exquo(x.denom) for x in v)
                       for k, v in speed.items()}

    def speed(self, shaft) -> tuple:
        """The numerators of a shaft's speed coefficients over ``q`` (the housing: zero)."""
        zero = self._ring.zero
        return (zero, zero) if shaft is HOUSING else self._speed[shaft]

    def gram(self, terms) -> tuple[list[list], object]:
        """``sum w s s^T / q^2`` over the terms ``(w, s)`` (``w`` a field element, ``s`` the
        numerators of a 2-vector over ``q``), as a polynomial 2x2 matrix over one
        denominator."""
        lcm = self._ring.one
        for w, _ in terms:
            lcm = lcm.lcm(w.denom)
        acc = [[self._ring.zero] * 2 for _ in range(2)]
        for w, s in terms:
            k = w.numer * lcm.exquo(w.denom)
            for i in range(2):
                for j in range(2):
                    acc[i][j] += k * s[i] * s[j]
        return acc, lcm * self.q**2

    def fraction(self, numer, denom):
        """The field element ``numer / denom`` (cancelled)."""
        return self._field.new(numer, denom)


def _matrix(field: kinematics.Field, rows) -> sp.Matrix:
    return sp.Matrix([[(field.expr(x)) for x in row] for row in rows])


def shift_model(top: Topology, gear_a: str, gear_b: str,
                field: kinematics.Field | None = None) -> ShiftModel:
    """Derive the reduced model of the single-transition shift ``gear_a -> gear_b``."""
    field = field or kinematics.Field(top)
    kin = kinematics.shift(top, field, gear_a, gear_b)
    zero = field.domain.zero
    common = _Common(field, kin.speed)
    m_terms = [(field(s.inertia), common.speed(s.name)) for s in top.shafts if s.inertia != 0]
    d_terms = [(field(s.damping), common.speed(s.name)) for s in top.shafts if s.damping != 0]
    # Planets: their spin about their own axes is a rigid combination of the set's carrier
    # and sun speeds (Planetary.pinions, Willis), so their kinetic energy I_p omega_p^2 / 2
    # adds I_p s_p s_p^T to M like a shaft's (the constraint forces do no work).
    for ps in top.planetary:
        sc, ss = common.speed(ps.carrier), common.speed(ps.sun)
        for _, inertia, gain in ps.pinions:
            g = field(gain)  # s_p = (g_d s_c + g_n (s_s - s_c)) / g_d, over the common q
            s_p = [g.denom * sc[i] + g.numer * (ss[i] - sc[i]) for i in range(2)]
            m_terms.append((field(inertia) * common.fraction(g.numer.ring.one, g.denom**2),
                            s_p))
    # M = Mn / Md and D likewise (numerators polynomial 2x2 matrices), B = Bn / q
    Mn, Md = common.gram(m_terms)
    Dn, Dd = common.gram(d_terms)
    M = [[common.fraction(Mn[i][j], Md) for j in range(2)] for i in range(2)]
    D = [[common.fraction(Dn[i][j], Dd) for j in range(2)] for i in range(2)]

    def column(element: str):
        e = top.element(element)
        sa, sb = common.speed(e.a), common.speed(e.b)
        return [sb[0] - sa[0], sb[1] - sa[1]]

    ca, cb = column(kin.element_a), column(kin.element_b)
    Bn = [[ca[0], cb[0]], [ca[1], cb[1]]]
    B = [[common.fraction(x, common.q) for x in row] for row in Bn]

    det = Mn[0][0] * Mn[1][1] - Mn[0][1] * Mn[1][0]  # det M = det / Md^2
    at_defaults = [[field.at_defaults(x) for x in row] for row in M]
    if any(x is None for row in at_defaults for x in row):
        raise GearsymError(
            f"{top.source}: keys 'gears.{gear_a}' and 'gears.{gear_b}': the kinematics of "
            f"shift {gear_a}:{gear_b} are singular at the parameter defaults (a closed form "
            "divides by zero there, e.g. two sets or gears with the same ratio); change the "
            "defaults."
        )
    if not det or not positive_definite(at_defaults):
        raise GearsymError(
            f"{top.source}: key 'shafts': the reduced mass matrix of shift {gear_a}:{gear_b} "
            f"is not positive definite at the parameter defaults (M = "
            f"{_matrix(field, M).tolist()}); give the shafts that move in this shift inertia."
        )
    I_in, I_out = field(top.input.inertia), field(top.output.inertia)
    if I_in == zero or I_out == zero or 0 in (field.at_defaults(I_in), field.at_defaults(I_out)):
        raise GearsymError(
            f"{top.source}: key 'shafts': the C-form scales by the input and output shafts' "
            "own inertias, so both must be non-zero at the parameter defaults (give the "
            "massless one an inertia, or use the mass-matrix form)."
        )
    # M^-1 = adj(Mn) Md / det, M^-1 B = adj(Mn) Bn Md / (q det): each coefficient is one
    # fraction, cancelled once (the field's normal form, whatever route reaches it)
    adj = [[Mn[1][1], -Mn[0][1]], [-Mn[1][0], Mn[0][0]]]
    adjB = [[adj[i][0] * Bn[0][j] + adj[i][1] * Bn[1][j] for j in range(2)] for i in range(2)]
    raw = []
    for i, inertia in ((0, I_in), (1, I_out)):
        num, den = inertia.numer * Md, inertia.denom * det
        raw += [common.fraction(num * adj[i][0], den), common.fraction(num * adj[i][1], den),
                common.fraction(num * adjB[i][0], den * common.q),
                common.fraction(num * adjB[i][1], den * common.q)]
    coefficients = {name: (field.expr(v)) for name, v in zip(COEFFICIENTS, raw)}
    speed = {k: ((field.expr(v[0])), (field.expr(v[1])))
             for k, v in kin.speed.items()}
    return ShiftModel(top, gear_a, gear_b, kin.element_a, kin.element_b, kin.common, speed,
                      _matrix(field, M), _matrix(field, D), _matrix(field, B), coefficients)


def positive_definite(m) -> bool:
    """Whether the symmetric 2x2 matrix ``m`` (exact numbers, nested lists) is positive
    definite."""
    return bool(m[0][0] > 0 and m[0][0] * m[1][1] - m[0][1] * m[1][0] > 0)


@dataclass(frozen=True)
class Analysis:
    """Everything derived from one topology: gears with ratios and every shift's model."""

    topology: Topology
    gears: tuple[kinematics.Gear, ...]
    shifts: dict[str, ShiftModel]

    def shift(self, name: str | None = None) -> ShiftModel:
        """A shift by name ``"A:B"``; default: the first two gears of the file."""
        if name is None:
            if len(self.gears) < 2:
                raise GearsymError(f"{self.topology.source}: has fewer than two gears, so no "
                                   "shift.")
            name = f"{self.gears[0].name}:{self.gears[1].name}"
        if name not in self.shifts:
            a, sep, b = name.partition(":")
            if not sep:
                raise GearsymError(f"--shift {name!r}: expected A:B, two gear names.")
            # Raises the precise reason (unknown gear, not single transition, ...).
            return shift_model(self.topology, a, b)
        return self.shifts[name]


def analyze(top: Topology) -> Analysis:
    """Check every gear and every single-transition shift, and derive them all."""
    field = kinematics.Field(top)
    gears = tuple(kinematics.gear(top, field, g) for g, _ in top.gears)
    shifts = {f"{a}:{b}": shift_model(top, a, b, field)
              for a, b in kinematics.single_transitions(top)}
    return Analysis(top, gears, shifts)
