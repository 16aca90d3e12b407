"""gearsym: fundamental limits to no-jerk gearshifts, derived symbolically from topology files.

Notebook API::

    import gearsym
    top = gearsym.load("dbt")                 # a built-in name or a path to a .toml file
    gearsym.ratios(top)                       # {"1": (beta2 + 1)/(beta1 + 1), ...}
    shift = gearsym.shift_model(top, "1:2")   # reduced two-degree-of-freedom model
    shift.coefficients["C3"]                  # closed form, a SymPy expression
    shift.mass_matrix, shift.forcing()        # mass-matrix form M q' = f
    gearsym.evaluate(shift.coefficients["C3"], top, {"I_r": 0})
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from .builtins import BUILTINS
from .errors import GearsymError
from .symbolic.model import Analysis, ShiftModel, analyze
from .symbolic.topology import Topology, load, parse

__all__ = ["BUILTINS", "Analysis", "GearsymError", "ShiftModel", "Topology", "analyze",
           "evaluate", "load", "parse", "ratios", "shift_model"]
__version__ = "0.1.0"

# The numeric API (no SymPy): check, map, boundary, sweep (see README, "Python API").
from .api import boundary, check, map, sweep  # noqa: E402, A004

__all__ += ["boundary", "check", "map", "sweep"]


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
