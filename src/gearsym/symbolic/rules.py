"""The value rules of a topology (format page, "What a file must satisfy") at any point.

:func:`gearsym.symbolic.topology.parse` and :func:`gearsym.symbolic.model.analyze` check them
at the parameter defaults; :func:`check_values` checks them again at the values a command
line sets, so ``--set`` cannot make an inertia negative, a ring/sun ratio zero or a mass
matrix singular.
"""

from __future__ import annotations

import sympy as sp

from ..errors import GearsymError
from .model import Analysis, positive_definite


def check_values(an: Analysis, values: dict[sp.Symbol, sp.Rational], where: str) -> None:
    """Raise a :class:`GearsymError` naming the key if a rule fails at ``values``;
    ``where`` says where the values came from (e.g. the ``--set`` items)."""
    top = an.topology

    def fail(key: str, expr: sp.Expr, value: sp.Expr, why: str) -> GearsymError:
        return GearsymError(f"{top.source} with {where}: key '{key}' = '{expr}' is {value} "
                            f"there; {why}")

    def at(expr: sp.Expr | int) -> sp.Expr:  # already SymPy (the parser built it), or an int
        return (expr if isinstance(expr, sp.Basic) else sp.Integer(expr)).xreplace(values)

    def positive(value: sp.Expr, zero_ok: bool) -> bool:
        return bool(value.is_extended_real and value.is_finite
                    and (value >= 0 if zero_ok else value > 0))

    if not positive(at(top.final_drive), False):
        raise fail("final_drive", top.final_drive, at(top.final_drive), "it must be positive.")
    for s in top.shafts:
        for what, expr in (("inertia", s.inertia), ("damping", s.damping)):
            if not positive(at(expr), True):
                raise fail(f"shafts.{s.name}.{what}", expr, at(expr),
                           f"{what} must not be negative.")
    for role, s in (("input", top.input), ("output", top.output)):
        if not positive(at(s.inertia), False):
            raise fail(f"shafts.{s.name}.inertia", s.inertia, at(s.inertia),
                       f"the C-form scales by the {role} shaft's inertia, so it must be "
                       "positive.")
    for p in top.planetary:
        for _, inertia, _ in p.pinions:
            if not positive(at(inertia), True):
                raise fail(f"planetary.{p.name}.planet_inertia", inertia, at(inertia),
                           "a planet's inertia must not be negative.")
        value = at(p.ratio)
        if not positive(value, False):
            raise fail(f"planetary.{p.name}.ratio", p.ratio, value,
                       "the ring/sun tooth ratio must be positive.")
        if p.type == "double-pinion" and value == 1:
            raise fail(f"planetary.{p.name}.ratio", p.ratio, value,
                       "a double-pinion set with ring/sun ratio 1 has no carrier coupling.")
    for m in top.meshes:
        value = at(m.ratio)
        if not (value.is_extended_real and value.is_finite) or value == 0:
            raise fail(f"mesh[{m.index}].ratio", m.ratio, value,
                       "a mesh ratio must be a non-zero number.")
    for g in an.gears:
        value = at(g.ratio)
        if not (value.is_extended_real and value.is_finite) or value == 0:
            raise fail(f"gears.{g.name}", g.ratio, value,
                       "the gear ratio must be a non-zero number (the kinematics are "
                       "singular there).")
    for name, sm in an.shifts.items():
        m = [[at(sm.mass_matrix[i, j]) for j in range(2)] for i in range(2)]
        if not all(x.is_extended_real and x.is_finite for row in m for x in row):
            raise GearsymError(f"{top.source} with {where}: keys 'gears.{sm.gear_a}' and "
                               f"'gears.{sm.gear_b}': the kinematics of shift {name} are "
                               "singular there (a closed form divides by zero, e.g. two sets "
                               "or gears with the same ratio).")
        if not positive_definite(m):
            raise GearsymError(f"{top.source} with {where}: key 'shafts': the reduced mass "
                               f"matrix of shift {name} is not positive definite there "
                               f"(M = {m}); give the shafts that move in this shift inertia.")
