"""gearsym: fundamental limits to no-jerk gearshifts, derived symbolically from topology files.

Notebook API::

    import gearsym
    top = gearsym.load("dbt")                 # a built-in name or a path to a .toml file
    gearsym.ratios(top)                       # {"1": (beta2 + 1)/(beta1 + 1), ...}
    shift = gearsym.shift_model(top, "1:2")   # reduced two-degree-of-freedom model
    shift.coefficients["C3"]                  # closed form, a SymPy expression
    shift.mass_matrix, shift.forcing()        # mass-matrix form M q' = f
    gearsym.evaluate(shift.coefficients["C3"], top, {"I_r": 0})
    gearsym.substitute(shift.coefficients["C3"], top, {"I_r": 0, "I_s": 0})  # symbolic
    top.symbols["I_r"]                        # the (real-valued) SymPy symbol of a parameter

``import gearsym`` loads no SymPy: the names below are imported on first use, so the numeric
path (built-in and cached models) starts without the symbolic layer.
"""

from __future__ import annotations

import importlib

from .builtins import BUILTINS
from .errors import GearsymError

__version__ = "0.1.0"

#: Public name -> the module that defines it, imported on first access (one line a name).
_LAZY = {
    "Analysis": "gearsym.symbolic.model",
    "ShiftModel": "gearsym.symbolic.model",
    "analyze": "gearsym.symbolic.model",
    "Topology": "gearsym.symbolic.topology",
    "load": "gearsym.symbolic.topology",
    "parse": "gearsym.symbolic.topology",
    "evaluate": "gearsym.symbolic.notebook",
    "ratios": "gearsym.symbolic.notebook",
    "shift_model": "gearsym.symbolic.notebook",
    "substitute": "gearsym.symbolic.subs",
    # The numeric API (no SymPy): check, map, boundary, sweep, trajectory (README).
    "check": "gearsym.api",
    "map": "gearsym.api",
    "boundary": "gearsym.api",
    "sweep": "gearsym.api",
    "trajectory": "gearsym.api",
}

__all__ = ["BUILTINS", "GearsymError", *sorted(_LAZY)]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'gearsym' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
