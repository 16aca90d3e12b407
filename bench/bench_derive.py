"""Benchmark: derive every shift's closed forms of a gearset with four planetary sets and five
shift elements (docs/topologies/zf8hp.toml: 8 shafts, 9 gears, 48 single-transition shifts).

gearsym's engine (exact fraction-field linear algebra, polynomial factoring) against a naive
baseline measured in the same run: the textbook SymPy route (Matrix.nullspace on expressions,
Matrix.inv, simplify on each coefficient) on a few of the same shifts.

    python bench/bench_derive.py [--naive-shifts N]

Run on one core: taskset -c 0 python bench/bench_derive.py
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import sympy as sp

from gearsym import load
from gearsym.symbolic import kinematics
from gearsym.symbolic.canonical import _MEMO
from gearsym.symbolic.model import analyze

TOPOLOGY = Path(__file__).resolve().parent.parent / "docs" / "topologies" / "zf8hp.toml"


def naive_shift(top, gear_a: str, gear_b: str) -> dict[str, sp.Expr]:
    """C1..C8 the textbook way, with SymPy expressions throughout."""
    names = [s.name for s in top.shafts]
    rows = kinematics.constraints(top)
    ea, eb = top.gear(gear_a), top.gear(gear_b)
    rows += [kinematics.lock(top, e) for e in ea if e in eb]
    A = sp.zeros(len(rows), len(names))
    for i, c in enumerate(rows):
        for shaft, coef in c.coefficients:
            A[i, names.index(shaft)] += coef
    N = sp.Matrix.hstack(*A.nullspace())
    i_in, i_out = names.index(top.input.name), names.index(top.output.name)
    S = (N * sp.Matrix([[N[i_in, 0], N[i_in, 1]], [N[i_out, 0], N[i_out, 1]]]).inv())
    S = S.applyfunc(sp.simplify)
    J = sp.diag(*[s.inertia for s in top.shafts])
    M = (S.T * J * S).applyfunc(sp.simplify)

    def column(name):
        e = top.element(name)
        col = S[names.index(e.b), :]
        if e.a is not None:
            col = col - S[names.index(e.a), :]
        return col.T

    B = sp.Matrix.hstack(column(next(e for e in ea if e not in eb)),
                         column(next(e for e in eb if e not in ea)))
    Minv = M.inv()
    G = sp.Matrix.hstack(Minv, Minv * B)
    scale = [top.input.inertia, top.output.inertia]
    return {f"C{4 * i + j + 1}": sp.simplify(scale[i] * G[i, j]) for i in range(2)
            for j in range(4)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--naive-shifts", type=int, default=2)
    args = parser.parse_args()
    top = load(str(TOPOLOGY))

    _MEMO.clear()
    t0 = time.perf_counter()
    an = analyze(top)
    t_engine = time.perf_counter() - t0
    n = len(an.shifts)
    print(f"{top.name}: {len(top.planetary)} planetary sets, {len(top.elements)} elements, "
          f"{len(top.shafts)} shafts, {len(an.gears)} gears, {n} shifts")
    print(f"gearsym, every gear and shift:   {t_engine:8.2f} s  "
          f"({1e3 * t_engine / n:.0f} ms/shift)")

    names = list(an.shifts)[: args.naive_shifts]
    t0 = time.perf_counter()
    for name in names:
        a, b = name.split(":")
        naive = naive_shift(top, a, b)
        ours = an.shifts[name].coefficients
        for k in ours:  # the baseline must agree, or the comparison means nothing
            assert sp.simplify(naive[k] - ours[k]) == 0, (name, k)
    t_naive = (time.perf_counter() - t0) / len(names)
    print(f"naive SymPy, per shift ({len(names)} shifts): {t_naive:8.2f} s")
    print(f"speed-up per shift: {t_naive / (t_engine / n):.0f}x; naive all {n} shifts would "
          f"take about {t_naive * n:.0f} s")


if __name__ == "__main__":
    main()
