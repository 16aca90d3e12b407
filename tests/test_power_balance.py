"""Power balance of every reduced shift model, from the full shaft speeds.

For every single-transition shift of every built-in and every ``docs/topologies`` file, at
the parameter defaults and at a seeded random positive parameter point, with
hypothesis-drawn speeds and torques (exact rationals):

* the reduced power ``q^T f`` (``f = sm.forcing()``) equals the power of all torques applied
  to the shafts, computed shaft by shaft from ``omega = S q`` (``sm.speed``): motor on the
  input, load ``-T_o / final_drive`` on the output, ``-T`` on ``a`` and ``+T`` on ``b`` of the
  two slipping elements, viscous damping on every shaft;
* the reaction torques (locked common elements, tooth forces of the planetary sets and
  meshes, with arbitrary multipliers) do no power on ``omega = S q``;
* the kinetic-energy rate ``sum_i J_i omega_i omega_i'``, with ``omega' = S q'`` and ``q'``
  from the C-form, equals that power.

Everything is exact, so the comparisons are equalities.
"""

from __future__ import annotations

import functools
import random
from pathlib import Path

import pytest
import sympy as sp
from _analysis_cache import analysis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gearsym
from gearsym.symbolic.model import T_m, T_o, X, Y, w_in, w_out

DOCS = Path(__file__).resolve().parent.parent / "docs" / "topologies"
ARCHS = [*gearsym.BUILTINS, *sorted(str(p) for p in DOCS.glob("*.toml"))]


def test_every_docs_topology_is_covered():
    names = {Path(a).stem for a in ARCHS}
    assert {"dct", "dct-owc", "dbt", "dbt-owc", "simpson", "ravigneaux", "zf8hp"} <= names


def constraint_rows(top):
    """Planetary and mesh speed constraints (format page, Kinematics) as {shaft: coef}."""
    rows = []
    for p in top.planetary:
        b = p.ratio
        if p.type == "simple":  # w_s + b w_r = (1 + b) w_c
            rows.append({p.sun: 1, p.ring: b, p.carrier: -(1 + b)})
        else:  # double-pinion: w_s - b w_r = (1 - b) w_c
            rows.append({p.sun: 1, p.ring: -b, p.carrier: -(1 - b)})
    for m in top.meshes:  # w_a = ratio w_b
        rows.append({m.a: 1, m.b: -m.ratio})
    return rows


def random_point(top, seed):
    rng = random.Random(seed)
    return {sym: sp.Rational(rng.randint(1, 300), rng.randint(1, 60))
            for _, sym in sorted(top.symbols.items())}


@functools.cache
def prepared(arch):
    """Per shift and parameter point: everything evaluated except the state."""
    shared = analysis(arch)
    top = shared.topology
    assert shared.shifts, arch
    cases = []
    for point in (top.defaults(), random_point(top, sum(map(ord, top.name)))):
        def ev(e, point=point):
            return sp.sympify(e).xreplace(point)

        F = ev(top.final_drive)
        rows = [{k: ev(v) for k, v in row.items()} for row in constraint_rows(top)]
        for name, sm in shared.shifts.items():
            x, y = sm.xy()
            accel_rhs = [ev(e.xreplace({X: x, Y: y})) for e in sm.c_form()]
            cases.append({
                "name": name,
                "sm": sm,
                "S": {k: (ev(a), ev(b)) for k, (a, b) in sm.speed.items()},
                "f": [ev(e) for e in sm.forcing()],
                "q_dot": [accel_rhs[0] / ev(top.input.inertia),
                          accel_rhs[1] / ev(top.output.inertia)],
                "J": {s.name: ev(s.inertia) for s in top.shafts},
                "c": {s.name: ev(s.damping) for s in top.shafts},
                "F": F,
                "rows": rows,
            })
    return top, shared, cases


values = st.fractions(min_value=-400, max_value=400, max_denominator=60).map(sp.Rational)


@pytest.mark.parametrize("arch", ARCHS, ids=lambda a: Path(a).stem)
@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(state=st.lists(values, min_size=6, max_size=6),
       reactions=st.lists(values, min_size=12, max_size=12))
def test_power_balance(arch, state, reactions):
    top, _, cases = prepared(arch)
    inp, outp = top.input.name, top.output.name
    for case in cases:
        sm = case["sm"]
        S = case["S"]
        assert set(S) == {s.name for s in top.shafts}, case["name"]
        wi, wo, tm, to, ta, tb = state
        subs = {w_in: wi, w_out: wo, T_m: tm, T_o: to, sm.T_A: ta, sm.T_B: tb}
        omega = {k: a * wi + b * wo for k, (a, b) in S.items()}
        assert (omega[inp], omega[outp]) == (wi, wo)

        # Power of the applied torques, shaft by shaft.
        torque = {k: -case["c"][k] * omega[k] for k in omega}
        torque[inp] += tm
        torque[outp] += -to / case["F"]
        for element, T in ((sm.element_a, ta), (sm.element_b, tb)):
            e = top.element(element)
            torque[e.b] += T
            if e.a is not None:
                torque[e.a] -= T
        applied = sum(torque[k] * omega[k] for k in omega)

        reduced = sum(fi.xreplace(subs) * qi for fi, qi in zip(case["f"], (wi, wo),
                                                               strict=True))
        assert reduced == applied, (arch, case["name"], reduced, applied)

        # Reactions do no power: locked common elements and the gear-tooth constraints.
        reaction = 0
        for element, R in zip(sm.common, reactions, strict=False):
            e = top.element(element)
            reaction += R * (omega[e.b] - (omega[e.a] if e.a is not None else 0))
        for row, lam in zip(case["rows"], reactions[len(sm.common):], strict=False):
            reaction += lam * sum(coef * omega[k] for k, coef in row.items())
        assert reaction == 0, (arch, case["name"])

        # Kinetic-energy rate from the C-form accelerations.
        q_dot = [e.xreplace(subs) for e in case["q_dot"]]
        omega_dot = {k: a * q_dot[0] + b * q_dot[1] for k, (a, b) in S.items()}
        ke_rate = sum(case["J"][k] * omega[k] * omega_dot[k] for k in omega)
        assert ke_rate == applied, (arch, case["name"], ke_rate, applied)


@pytest.mark.parametrize("arch", ARCHS, ids=lambda a: Path(a).stem)
def test_element_and_damping_matrices_from_shafts(arch):
    """B and D of every shift, rebuilt from S: B columns are S_b - S_a, D = sum c_i s_i s_i^T."""
    top, shared, _ = prepared(arch)
    for sm in shared.shifts.values():
        for col, element in enumerate((sm.element_a, sm.element_b)):
            e = top.element(element)
            sb = sm.speed[e.b]
            sa = sm.speed[e.a] if e.a is not None else (0, 0)
            for i in range(2):
                assert sp.cancel(sm.element_matrix[i, col] - (sb[i] - sa[i])) == 0
        for i in range(2):
            for j in range(2):
                d = sum(s.damping * sm.speed[s.name][i] * sm.speed[s.name][j]
                        for s in top.shafts)
                m = sum(s.inertia * sm.speed[s.name][i] * sm.speed[s.name][j]
                        for s in top.shafts)
                assert sp.cancel(sm.damping_matrix[i, j] - d) == 0
                assert sp.cancel(sm.mass_matrix[i, j] - m) == 0
