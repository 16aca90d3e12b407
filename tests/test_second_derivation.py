"""Two derivations of the reduced models written independently of gearsym's engine.

1. The paper's own route for ``dbt`` (Eq:DBTEOM1-4 with tooth forces F1, F2 and radii, and
   the kinematic constraints Eq:DBTc1-2), solved with ``sympy.solve``.
2. A generic Lagrange-multiplier (KKT) derivation over any topology: full shaft inertia
   vector J, constraint matrix A rebuilt here from the topology dataclasses, and

       [J  A^T] [w'    ]   [tau]
       [A   0 ] [lambda] = [ 0 ].

Neither uses ``gearsym.kinematics`` nor the engine's derivation in ``gearsym.model``; only
the parsed topology (``gearsym.load``) and, for comparison, the engine's finished C-form.
"""

from __future__ import annotations

import functools
import random
from fractions import Fraction
from pathlib import Path

import pytest
import sympy as sp
from _analysis_cache import DOCS, analysis
from sympy.polys.matrices import DomainMatrix

import gearsym
from gearsym.symbolic.model import T_m, T_o, X, Y, element_torque, w_in, w_out


def zero(expr) -> bool:
    return sp.cancel(sp.together(expr)) == 0


def engine_rhs(sm):
    """Engine's C-form right-hand sides (I_in w_in', I_out w_out') with X, Y written out."""
    x, y = sm.xy()
    return tuple(e.xreplace({X: x, Y: y}) for e in sm.c_form())


# ============================================================================================
# 1. The paper's four-body derivation of dbt
# ============================================================================================

Ns1, Nr1, Ns2, Nr2 = sp.symbols("N_s1 N_r1 N_s2 N_r2", positive=True)
F1, F2 = sp.symbols("F_1 F_2")
a_in, a_out, a_r, a_s = sp.symbols("a_in a_out a_r a_s")  # accelerations
w_r, w_s = sp.symbols("w_r w_s")


@functools.cache
def paper_dbt(arch: str, T1: sp.Symbol, T2: sp.Symbol):
    """I_m w_in' and I_out w_out' from Eq:DBTEOM1-4 and Eq:DBTc1-2 (T1 on ring, T2 on sun)."""
    s = gearsym.load(arch).symbols
    I_m, I_out, I_r, I_s = s["I_m"], s["I_out"], s["I_r"], s["I_s"]
    c_m, c_o, I_F = s["c_m"], s["c_o"], s["I_F"]
    eom = [
        sp.Eq(I_r * a_r, T1 - Nr1 * F1 - Nr2 * F2),                                # DBTEOM1
        sp.Eq(I_m * a_in, -c_m * w_in + T_m + Nr1 * F1 + Ns1 * F1),
        sp.Eq(I_out * a_out, -c_o * w_out - T_o / I_F + Nr2 * F2 + Ns2 * F2),
        sp.Eq(I_s * a_s, T2 - Ns1 * F1 - Ns2 * F2),                                # DBTEOM4
    ]
    # Eq:DBTc1-2, differentiated in time (radii constant):
    constraints = [
        sp.Eq(Ns1 * a_s + Nr1 * a_r, (Ns1 + Nr1) * a_in),
        sp.Eq(Ns2 * a_s + Nr2 * a_r, (Ns2 + Nr2) * a_out),
    ]
    # beta = N_r / N_s, i.e. N_r = beta N_s (the radii must drop out of the result).
    radii = {Nr1: s["beta1"] * Ns1, Nr2: s["beta2"] * Ns2}
    eom = [e.subs(radii) for e in eom]
    constraints = [c.subs(radii) for c in constraints]
    ring_sun = sp.solve(constraints, [a_r, a_s], dict=True)
    assert len(ring_sun) == 1
    reduced = [e.subs(ring_sun[0]) for e in eom]
    sol = sp.solve(reduced, [F1, F2, a_in, a_out], dict=True)
    assert len(sol) == 1
    out = []
    for inertia, acc in ((I_m, a_in), (I_out, a_out)):
        e = sp.cancel(sp.together(inertia * sol[0][acc]))
        assert not e.has(Ns1, Ns2), "the radii did not cancel"
        out.append(e)
    return tuple(out)


@pytest.mark.parametrize("arch", ["dbt", "dbt-owc"])
def test_paper_four_body_dbt_matches_engine(arch):
    top = analysis(arch).topology
    sm = analysis(arch).shifts["1:2"]
    assert (sm.element_a, sm.element_b) == ("B1", "B2")
    # The format: +T on the element's shaft b; B1 is on the ring, B2 on the sun.
    assert top.element("B1").b == "ring" and top.element("B2").b == "sun"
    mine = paper_dbt(arch, sm.T_A, sm.T_B)
    theirs = engine_rhs(sm)
    for m, t in zip(mine, theirs, strict=True):
        # simplify() as the zero test for the paper's own architecture; cancel() (the exact
        # normal form of a rational function, and faster) for its one-way variant.
        assert (sp.simplify(m - t) == 0) if arch == "dbt" else zero(m - t)


def test_paper_four_body_dbt_downshift_matches_engine():
    sm = analysis("dbt").shifts["2:1"]
    # In 2:1, T_A is B2 (on the sun) and T_B is B1 (on the ring).
    mine = paper_dbt("dbt", T1=sm.T_B, T2=sm.T_A)
    for m, t in zip(mine, engine_rhs(sm), strict=True):
        assert zero(m - t)


def test_paper_four_body_dbt_tooth_forces_do_no_work():
    """Sanity of the transcription: F1, F2 drop out of the power balance on Eq:DBTc1-2."""
    w_m, w_o = sp.symbols("w_m w_o")
    power = (-(Nr1 * F1 + Nr2 * F2) * w_r + (Nr1 + Ns1) * F1 * w_m
             + (Nr2 + Ns2) * F2 * w_o - (Ns1 * F1 + Ns2 * F2) * w_s)
    speeds = sp.solve([Ns1 * w_s + Nr1 * w_r - (Ns1 + Nr1) * w_m,
                       Ns2 * w_s + Nr2 * w_r - (Ns2 + Nr2) * w_o], [w_r, w_s], dict=True)[0]
    assert zero(power.subs(speeds))


# ============================================================================================
# 2. Generic Lagrange-multiplier derivation over any topology
# ============================================================================================


def constraint_rows(top, locked):
    """Speed constraints as {shaft: coefficient} rows, from the format's Kinematics section.

    simple set:        w_sun + beta w_ring - (1 + beta) w_carrier = 0
    double-pinion set: w_sun - beta w_ring - (1 - beta) w_carrier = 0
    mesh:              w_a - ratio w_b = 0
    locked element:    w_a - w_b = 0   (a brake's a is the housing, speed 0)
    """
    rows = []
    for p in top.planetary:
        beta = p.ratio
        if p.type == "simple":
            rows.append({p.sun: 1, p.ring: beta, p.carrier: -(1 + beta)})
        elif p.type == "double-pinion":
            rows.append({p.sun: 1, p.ring: -beta, p.carrier: -(1 - beta)})
        else:  # pragma: no cover
            raise AssertionError(p.type)
    for m in top.meshes:
        rows.append({m.a: 1, m.b: -m.ratio})
    for name in locked:
        e = top.element(name)
        row = {e.b: -1}
        if e.a is not None:
            row[e.a] = 1
        rows.append(row)
    return rows


def my_shifts(top):
    """Single transitions, found from the gear table alone: ((A, B), only_A, only_B, common)."""
    table = dict(top.gears)
    out = {}
    for a, ea in table.items():
        for b, eb in table.items():
            off = [e for e in ea if e not in eb]
            on = [e for e in eb if e not in ea]
            if a != b and len(off) == 1 and len(on) == 1:
                out[f"{a}:{b}"] = (off[0], on[0], tuple(e for e in ea if e in eb))
    return out


def inverse(M: sp.Matrix) -> sp.Matrix:
    """Exact inverse over the field of M's entries (fraction-free enough to stay fast)."""
    return DomainMatrix.from_Matrix(M).to_field().inv().to_Matrix()


def lagrange(top, shift, values, state):
    """(I_in w_in', I_out w_out') of shift ``"A:B"`` by the KKT system.

    ``values`` maps parameter symbols to numbers (``{}``: stay symbolic); ``state`` maps
    w_in, w_out, T_m, T_o, T_A, T_B (SymPy symbols) to values or to themselves.
    """
    off, on, common = my_shifts(top)[shift]
    names = [sh.name for sh in top.shafts]
    index = {n: i for i, n in enumerate(names)}
    n = len(names)

    def sub(e):
        return sp.sympify(e).xreplace(values)

    rows = constraint_rows(top, common)
    A = sp.zeros(len(rows), n)
    for i, row in enumerate(rows):
        for shaft, coef in row.items():
            A[i, index[shaft]] += sub(coef)
    # Drop redundant constraints (keep the KKT matrix regular): independent rows of A.
    _, pivots = DomainMatrix.from_Matrix(A.T).to_field().rref()
    A = A.extract(list(pivots), list(range(n)))
    m = A.rows

    # Shaft speeds from my own null space: A w = 0 with w_in, w_out given. A shift has two
    # degrees of freedom, so the other n - 2 speeds are fixed by the m = n - 2 rows.
    inp, outp = top.input.name, top.output.name
    assert m == n - 2, (shift, m, n)
    others = [j for j, k in enumerate(names) if k not in (inp, outp)]
    ends = [index[inp], index[outp]]
    q = sp.Matrix([state[w_in], state[w_out]])
    omega = [None] * n
    omega[index[inp]], omega[index[outp]] = q
    if others:
        rest = -inverse(A.extract(list(range(m)), others)) * A.extract(list(range(m)), ends) * q
        for j, value in zip(others, rest, strict=True):
            omega[j] = sp.cancel(value)

    # Applied torques: motor, load through the final drive, damping, the two free elements.
    tau = [-sub(sh.damping) * omega[index[sh.name]] for sh in top.shafts]
    tau[index[inp]] += state[T_m]
    tau[index[outp]] += -state[T_o] / sub(top.final_drive)
    T_A, T_B = element_torque(off), element_torque(on)
    for name, torque in ((off, state[T_A]), (on, state[T_B])):
        e = top.element(name)
        tau[index[e.b]] += torque
        if e.a is not None:
            tau[index[e.a]] -= torque

    J = sp.diag(*[sub(sh.inertia) for sh in top.shafts])
    K = sp.BlockMatrix([[J, A.T], [A, sp.zeros(m, m)]]).as_explicit()
    Kinv = inverse(K)
    rhs = sp.Matrix(tau + [0] * m)
    acc = [sum((Kinv[i, j] * rhs[j] for j in range(n + m)), sp.Integer(0)) for i in ends]
    return (sp.cancel(sub(top.input.inertia) * acc[0]),
            sp.cancel(sub(top.output.inertia) * acc[1]))


def symbolic_state(sm):
    return {w_in: w_in, w_out: w_out, T_m: T_m, T_o: T_o, sm.T_A: sm.T_A, sm.T_B: sm.T_B}


@pytest.mark.parametrize("arch", ["dct", "dct-owc", "dbt", "dbt-owc"])
def test_lagrange_exact_builtins(arch):
    top = analysis(arch).topology
    shifts = analysis(arch).shifts
    assert set(shifts) == set(my_shifts(top))
    for name, sm in shifts.items():
        off, on, _ = my_shifts(top)[name]
        assert (sm.element_a, sm.element_b) == (off, on)
        mine = lagrange(top, name, {}, symbolic_state(sm))
        for m, t in zip(mine, engine_rhs(sm), strict=True):
            assert zero(m - t), (arch, name)


def random_point(top, rng):
    """Positive random rationals for every parameter (ratios kept away from degeneracy)."""
    point = {}
    for _name, sym in sorted(top.symbols.items()):
        point[sym] = sp.Rational(Fraction(rng.randint(1, 400), rng.randint(1, 97)))
    return point


@pytest.mark.parametrize("arch", [str(DOCS / f"{n}.toml") for n in
                                  ("simpson", "ravigneaux", "zf8hp")],
                         ids=lambda a: Path(a).stem)
def test_lagrange_at_random_points(arch):
    top = analysis(arch).topology
    shifts = analysis(arch).shifts
    assert set(shifts) == set(my_shifts(top))
    rng = random.Random(20240613)
    points = [top.defaults(), random_point(top, rng)]
    if len(shifts) > 20:  # zf8hp: 48 shifts; the random point alone keeps the test quick
        points = points[1:]
    for name, sm in shifts.items():
        off, on, _ = my_shifts(top)[name]
        assert (sm.element_a, sm.element_b) == (off, on)
        for point in points:
            state = {k: sp.Rational(rng.randint(-500, 500), rng.randint(1, 50))
                     for k in (w_in, w_out, T_m, T_o, sm.T_A, sm.T_B)}
            mine = lagrange(top, name, point, state)
            theirs = [e.xreplace(point).xreplace(state) for e in engine_rhs(sm)]
            for m, t in zip(mine, theirs, strict=True):
                assert sp.cancel(m - t) == 0, (arch, name, point)


def test_lagrange_dbt_symbolic_matches_paper_route():
    """The two derivations of this file agree with each other too (exact, symbolic)."""
    top = gearsym.load("dbt")
    T1, T2 = element_torque("B1"), element_torque("B2")
    state = {w_in: w_in, w_out: w_out, T_m: T_m, T_o: T_o, T1: T1, T2: T2}
    for a, b in zip(lagrange(top, "1:2", {}, state), paper_dbt("dbt", T1, T2),
                    strict=True):
        assert zero(a - b)
