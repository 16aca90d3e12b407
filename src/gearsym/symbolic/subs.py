"""Symbolic substitution by parameter name (``gearsym coeffs --subs I_r=0``).

A topology's symbols are real-valued, so ``expr.subs({"I_r": 0})`` (which makes a plain
``Symbol("I_r")``) silently matches nothing; these functions look names up in
``top.symbols``. Right-hand sides given as text go through the same whitelist as topology
files (:func:`.expr.parse_expression`), never ``sympify``. The substituted closed form is
cancelled and put back in canonical form (:mod:`.canonical`), so ``I_r = I_s = 0`` in dbt
prints the paper's Eq:DBT_simp1-2 coefficients.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import sympy as sp
from sympy.polys.constructor import construct_domain

from ..errors import GearsymError, did_you_mean
from .canonical import canonical_fraction
from .expr import exact_number, parse_expression
from .model import ShiftModel
from .topology import Topology

Value = sp.Expr | int | float | str


def substitutions(top: Topology, subs: Mapping[str, Value],
                  context: str = "substitution") -> dict[sp.Symbol, sp.Expr]:
    """Parameter name -> value (number, SymPy expression or expression text) as a symbol map."""
    out: dict[sp.Symbol, sp.Expr] = {}
    for name, value in subs.items():
        if name not in top.symbols:
            raise GearsymError(
                f"{context} {name!r}: unknown parameter for {top.source}"
                f"{did_you_mean(name, list(top.symbols))}; known: {', '.join(top.symbols)}.")
        try:  # SymPy refuses inf and nan with TypeError: a literal like 1e999
            if isinstance(value, str):
                value = parse_expression(value, top.symbols, f"{context} {name}={value!r}")
            elif isinstance(value, (int, float)) and not isinstance(value, bool):
                value = exact_number(value, f"{context} {name}={value!r}")
        except TypeError:
            raise GearsymError(f"{context} {name}={value!r}: a number in it is not "
                               "finite.") from None
        if not isinstance(value, sp.Expr):
            raise GearsymError(f"{context} {name}: {value!r} is not a number or expression.")
        out[top.symbols[name]] = value
    return out


def parse_subs(items: Sequence[str], top: Topology) -> dict[sp.Symbol, sp.Expr]:
    """``--subs NAME=EXPR`` items (the expression in the topology's parameters)."""
    pairs: dict[str, str] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not text.strip():
            raise GearsymError(f"--subs {item!r}: expected NAME=EXPRESSION.")
        pairs[name.strip()] = text.strip()
    return substitutions(top, pairs, "--subs")


def canonical(expr: sp.Expr) -> sp.Expr:
    """The canonical closed form (one cancelled fraction) of a rational expression."""
    expr = sp.cancel(sp.together(expr))
    if not expr.free_symbols:
        return sp.nsimplify(expr) if not expr.is_Rational else expr
    domain, (element,) = construct_domain([expr], field=True)
    return canonical_fraction(element)


def apply(expr: sp.Expr, mapping: Mapping[sp.Symbol, sp.Expr]) -> sp.Expr:
    """``expr`` with ``mapping`` substituted at once, cancelled; an error where the
    denominator vanishes (a limit, not a substitution)."""
    if not mapping or not isinstance(expr, sp.Basic):
        return expr
    num, den = sp.fraction(sp.together(expr))
    if sp.cancel(den.xreplace(mapping)) == 0:
        shown = ", ".join(f"{k}={v}" for k, v in mapping.items())
        raise GearsymError(f"substituting {shown} makes the denominator of {expr} zero; "
                           "that is a limit, not a substitution.")
    return canonical(num.xreplace(mapping) / den.xreplace(mapping))


def substitute(expr: sp.Expr, top: Topology | str, subs: Mapping[str, Value]) -> sp.Expr:
    """``expr`` with parameters replaced by name, e.g. ``{"I_r": 0, "beta2": "2*beta1"}``,
    then cancelled (canonical form).

    >>> import gearsym
    >>> top = gearsym.load("dbt")
    >>> C3 = gearsym.shift_model(top, "1:2").coefficients["C3"]
    >>> gearsym.substitute(C3, top, {"I_r": 0, "I_s": 0})
    (beta1 + 1)/(beta1 - beta2)
    """
    from .topology import load

    top = load(top) if isinstance(top, str) else top
    return apply(expr, substitutions(top, subs))


def substitute_model(sm: ShiftModel, mapping: Mapping[sp.Symbol, sp.Expr]) -> ShiftModel:
    """The shift model with ``mapping`` substituted in every closed form (before the
    canonical form is taken again)."""
    if not mapping:
        return sm

    def mat(m: sp.Matrix) -> sp.Matrix:
        return m.applyfunc(lambda x: apply(x, mapping))

    top = sm.topology
    if top.final_drive.free_symbols & set(mapping):
        top = dataclasses.replace(top, final_drive=apply(top.final_drive, mapping))
    return dataclasses.replace(
        sm, topology=top,
        speed={k: (apply(a, mapping), apply(b, mapping)) for k, (a, b) in sm.speed.items()},
        mass_matrix=mat(sm.mass_matrix), damping_matrix=mat(sm.damping_matrix),
        element_matrix=mat(sm.element_matrix),
        coefficients={k: apply(v, mapping) for k, v in sm.coefficients.items()})
