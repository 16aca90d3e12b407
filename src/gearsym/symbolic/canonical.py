"""Canonical closed forms: one fraction, factored where that shortens it, printed the same
on every run and every hash seed."""

from __future__ import annotations

import sympy as sp

_MEMO: dict = {}


def _canonical_poly(poly) -> sp.Expr:
    key = (poly.ring, frozenset(poly.items()))
    if key not in _MEMO:
        if len(_MEMO) > 100_000:
            _MEMO.clear()
        _MEMO[key] = _canonical_uncached(poly)
    return _MEMO[key]


def _canonical_uncached(poly) -> sp.Expr:
    if not poly.ring.ngens:  # a topology without parameters: a number
        return poly.as_expr()
    coeff, factors = poly.factor_list()
    if len(factors) <= 1 and factors and factors[0][1] == 1 or not factors:
        return poly.as_expr()
    expanded = poly.as_expr()
    factored = sp.Mul(poly.ring.domain.to_sympy(coeff), *(f.as_expr() ** k for f, k in factors))
    return expanded if len(str(expanded)) < len(str(factored)) else factored


def canonical_fraction(element) -> sp.Expr:
    """The closed form of a rational-function field element (``FracElement``).

    Numerator and denominator are each kept expanded or factored, whichever is shorter
    (factored on a tie).
    Both are normal forms of polynomial algebra, so the result never depends on heuristics
    or on hash order.
    """
    return _canonical_poly(element.numer) / _canonical_poly(element.denom)
