"""The notebook API's closed forms: gear ratios, shift models and their values at a topology's
defaults (re-exported lazily by :mod:`gearsym`)."""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from ..errors import GearsymError
from .model import ShiftModel, analyze
from .topology import Topology, load


def _topology(top: Topology | str) -> Topology:
    return load(top) if isinstance(top, str) else top


def ratios(top: Topology | str) -> dict[str, sp.Expr]:
    """Gear name to ratio omega_in / omega_out (closed form, without the final drive)."""
    return {g.name: g.ratio for g in analyze(_topology(top)).gears}


def shift_model(top: Topology | str, shift: str | None = None) -> ShiftModel:
    """The reduced model of shift ``"A:B"`` (default: the first two gears of the file)."""
    return analyze(_topology(top)).shift(shift)


def evaluate(expr: sp.Expr, top: Topology | str,
             overrides: Mapping[str, float] | None = None) -> float:
    """Evaluate a closed form at the topology's defaults, with ``overrides`` by name."""
    top = _topology(top)
    values = top.defaults()
    for name, value in (overrides or {}).items():
        if name not in top.symbols:
            raise GearsymError(f"unknown parameter '{name}' (known: "
                               f"{', '.join(sorted(top.symbols))}).")
        values[top.symbols[name]] = sp.Rational(str(value))
    return float(expr.xreplace(values))
