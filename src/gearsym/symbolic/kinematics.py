"""Kinematics: speed constraints, degrees of freedom, gear ratios, shift coordinates.

All linear algebra is exact, over the field of rational functions of the topology's
parameters (SymPy's ``DomainMatrix``), so a zero is a true zero and results do not depend on
simplification heuristics.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.polys.constructor import construct_domain
from sympy.polys.matrices import DomainMatrix

from ..errors import GearsymError
from .canonical import canonical_fraction
from .topology import HOUSING, Topology


@dataclass(frozen=True)
class Constraint:
    """One linear speed constraint ``sum(coef * omega_shaft) = 0`` and where it came from."""

    origin: str
    coefficients: tuple[tuple[str, sp.Expr], ...]


def _row(origin: str, coefs) -> Constraint:
    """A constraint without the terms on the housing, whose speed is 0 (format v2)."""
    return Constraint(origin, tuple((s, c) for s, c in coefs if s is not HOUSING))


def constraints(top: Topology) -> list[Constraint]:
    """The kinematic constraints of the planetary sets and meshes (format page, Kinematics)."""
    rows = []
    for p in top.planetary:
        b = p.ratio
        if p.type == "simple":  # omega_s + b omega_r - (1 + b) omega_c = 0
            coefs = ((p.sun, sp.Integer(1)), (p.ring, b), (p.carrier, -(1 + b)))
        else:  # omega_s - b omega_r - (1 - b) omega_c = 0
            coefs = ((p.sun, sp.Integer(1)), (p.ring, -b), (p.carrier, -(1 - b)))
        rows.append(_row(f"planetary.{p.name}", coefs))
    for m in top.meshes:  # omega_a - ratio omega_b = 0
        rows.append(_row(f"mesh[{m.index}]", ((m.a, sp.Integer(1)), (m.b, -m.ratio))))
    return rows


def lock(top: Topology, element: str) -> Constraint:
    """Slip of a locked element is zero: ``omega_a - omega_b = 0`` (housing speed 0)."""
    e = top.element(element)
    return _row(f"elements.{element}", ((e.a, sp.Integer(1)), (e.b, sp.Integer(-1))))


class Field:
    """The exact field that all of a topology's expressions live in."""

    def __init__(self, top: Topology):
        exprs = [p.ratio for p in top.planetary] + [m.ratio for m in top.meshes]
        exprs += [s.inertia for s in top.shafts] + [s.damping for s in top.shafts]
        exprs += [top.final_drive] + [top.symbols[k] for k in sorted(top.symbols)]
        domain, _ = construct_domain(exprs, field=True)
        if not domain.is_FractionField:  # no parameters: every expression is a number
            domain = sp.QQ.frac_field()
        self.domain = domain
        self._defaults = top.defaults()

    def __call__(self, expr: sp.Expr):
        """An expression as an element of the field."""
        return self.domain.from_sympy(sp.Integer(expr) if isinstance(expr, int) else expr)

    def at_defaults(self, element, values: dict | None = None) -> sp.Rational | None:
        """The exact value of a field element at the topology's parameter defaults (or at
        ``values``, symbol -> number); ``None`` where its denominator vanishes."""
        values = self._defaults if values is None else values

        def value(poly) -> sp.Rational:
            point = [values.get(x, x) for x in poly.ring.symbols]
            total = sp.Integer(0)
            for monom, coeff in poly.terms():
                term = sp.Rational(coeff)
                for v, e in zip(point, monom):
                    if e:
                        term *= v**e
                total += term
            return total

        den = value(element.denom)
        return None if den == 0 else value(element.numer) / den

    def expr(self, element) -> sp.Expr:
        """The canonical closed form of a field element."""
        return canonical_fraction(element)


@dataclass(frozen=True)
class Nullspace:
    """Shaft speeds as linear combinations of the free speeds.

    ``basis[shaft]`` is the row of coefficients on ``free`` (domain elements).
    """

    free: tuple[str, ...]
    basis: dict[str, tuple]


def nullspace(top: Topology, field: Field, extra: list[Constraint]) -> Nullspace:
    """Solve the constraints (plus ``extra`` locks) for every speed in terms of free speeds.

    Columns are ordered with the output last and the input just before it, so that when the
    input and output speeds are independent they are the ones chosen free.
    """
    order = [s.name for s in top.shafts if s.role is None]
    order += [top.input.name, top.output.name]
    col = {name: j for j, name in enumerate(order)}
    rows = constraints(top) + list(extra)
    K = field.domain
    n = len(order)
    if rows:
        dense = [[K.zero] * n for _ in rows]
        for i, c in enumerate(rows):
            for shaft, coef in c.coefficients:
                dense[i][col[shaft]] += field(coef)
        R, pivots = DomainMatrix(dense, (len(rows), n), K).rref()
        R = R.to_list()
    else:
        R, pivots = [], ()
    free = [j for j in range(n) if j not in pivots]
    basis = {}
    for j in range(n):
        if j in free:
            basis[order[j]] = tuple(K.one if f == j else K.zero for f in free)
    for i, pj in enumerate(pivots):
        basis[order[pj]] = tuple(-R[i][f] for f in free)
    return Nullspace(tuple(order[j] for j in free), basis)


@dataclass(frozen=True)
class Gear:
    """A gear: its engaged elements and its ratio omega_in / omega_out (exact)."""

    name: str
    engaged: tuple[str, ...]
    ratio: sp.Expr


def _dof_message(top: Topology, what: str, ns: Nullspace, want: int) -> str:
    free = ", ".join(ns.free) or "none"
    return (f"{top.source}: {what} leaves {len(ns.free)} degree(s) of freedom, "
            f"{want} expected (independent speeds: {free}).")


def gear(top: Topology, field: Field, name: str) -> Gear:
    """Check a gear's single degree of freedom and derive its ratio."""
    engaged = top.gear(name)
    what = f"key 'gears.{name}' = {list(engaged)!r}: gear '{name}'"
    ns = nullspace(top, field, [lock(top, e) for e in engaged])
    if len(ns.free) != 1:
        raise GearsymError(_dof_message(top, what, ns, 1))
    w_in, w_out = ns.basis[top.input.name][0], ns.basis[top.output.name][0]
    for role, w in (("input", w_in), ("output", w_out)):
        if w == field.domain.zero:
            raise GearsymError(
                f"{top.source}: {what} holds the {role} shaft still; a gear must leave "
                "input and output both moving."
            )
    return Gear(name, engaged, field.expr(field.domain.quo(w_in, w_out)))


@dataclass(frozen=True)
class ShiftKinematics:
    """The two-degree-of-freedom kinematics of a single-transition shift A -> B.

    ``speed[shaft] = (s_in, s_out)``: omega_shaft = s_in * w_in + s_out * w_out.
    """

    gear_a: str
    gear_b: str
    common: tuple[str, ...]
    element_a: str
    element_b: str
    speed: dict[str, tuple]


def shift(top: Topology, field: Field, gear_a: str, gear_b: str) -> ShiftKinematics:
    """Check that A -> B is a single transition with input and output independent."""
    ea, eb = top.gear(gear_a), top.gear(gear_b)
    only_a = [e for e in ea if e not in eb]
    only_b = [e for e in eb if e not in ea]
    what = f"keys 'gears.{gear_a}' and 'gears.{gear_b}': shift {gear_a}:{gear_b}"
    if len(only_a) != 1 or len(only_b) != 1:
        raise GearsymError(
            f"{top.source}: {what} is not a single transition: gear '{gear_a}' engages "
            f"{list(ea)!r} and gear '{gear_b}' engages {list(eb)!r}; exactly one element must "
            f"go off (here {only_a!r}) and one come on (here {only_b!r})."
        )
    common = tuple(e for e in ea if e in eb)
    ns = nullspace(top, field, [lock(top, e) for e in common])
    if ns.free != (top.input.name, top.output.name):
        if len(ns.free) != 2:
            raise GearsymError(_dof_message(
                top, f"{what} (common elements {list(common)!r} locked)", ns, 2))
        raise GearsymError(
            f"{top.source}: {what} (common elements {list(common)!r} locked) has two degrees "
            f"of freedom, but the input and output speeds are not independent "
            f"(independent speeds: {', '.join(ns.free)})."
        )
    return ShiftKinematics(gear_a, gear_b, common, only_a[0], only_b[0], ns.basis)


def single_transitions(top: Topology) -> list[tuple[str, str]]:
    """Every ordered pair of gears that differ by one element off and one on."""
    pairs = []
    for a, ea in top.gears:
        for b, eb in top.gears:
            if a != b and len(set(ea) - set(eb)) == 1 and len(set(eb) - set(ea)) == 1:
                pairs.append((a, b))
    return pairs


