"""The feasibility boundary in C (gearsym_boundary.{h,c}, issue 10 item 4) and the generated
vehicle load in C (gearsym_vehicle.{h,c}).

Every generated/c/*.c is compiled with a harness written here (tests/_c_harness.py). The C
boundary, ``gearsym_max_accel``/``min_accel`` and ``gearsym_max_dtd``/``min_dtd``, is compared
with what Python computes independently: ``gearsym.boundary`` (numeric/boundary.py: the same
roots and scan, over the batched verdict, on fine and coarse grids) and ``gearsym.check``
itself on either side of the C value
(feasible just inside, not feasible just outside), for the dct-owc's 1:2 upshift (Theorem 1,
closed form) and the dct's and dbt's 2:1 downshifts (Theorem 3, bracketed root), at several
speeds, on both axes, with the default and with ``--set``-style parameters. The C verdict
(``gearsym_shift_verdict``) is compared with the map's cells, the demand conversions with
``adapters.scenario`` and the C vehicle load with generated/vehicle.py. Random topology 0 of
tests/topogen.py, derived here by ``gearsym derive``, whose one-way clutch E6 locks gear 2:
the C verdict and ``gearsym_shift_blocked_by`` against its map cell by cell (and the
dbt-owc's), the lock against its kinematics solved by hand (test_certify.one_way_slip), its
searches against ``gearsym.boundary``. Check's two no-verdict gates on random topologies 4
(1:2, 2:1: a one-way element slips where the construction needs it to carry) and 11 (R2:R1:
the input turns backwards): the C verdict against the map cell by cell, the gate against the
kinematics by hand, the searches against ``gearsym.boundary``.
"""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib
from _c_harness import CC, HARNESS_IO, compile_harness, rng_for, run_harness

import gearsym
from gearsym.generated import ARCHITECTURES
from gearsym.generated import vehicle as vehicle_load
from gearsym.numeric import check as dispatch
from gearsym.numeric.adapters import scenario
from gearsym.numeric.setup import setup, split_overrides
from gearsym.units import KMH, PERCENT

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")

MODULES = {stem: importlib.import_module(f"gearsym.generated.{stem}")
           for stem in ARCHITECTURES.values()}
VEHICLE = ("m", "r_w", "A_f", "C_d", "C_r", "rho", "g", "alpha")  # gearsym_vehicle's fields
FEASIBLE, NO_VERDICT = 1, -1
FOUND, NONE, AT_END = 1, 0, 2
C_TOL = 1e-5       # the C search's tol (m/s^2, or a demand fraction)
PY_TOL = 1e-3      # gearsym.boundary's (m/s^2 or percent)
STEP = 1e-4        # how far inside / outside the C value check is asked


# ------------------------------------------------------------------ the harness
def _arch(stem: str, mod) -> str:
    P = f"gearsym_{stem}"
    n = len(mod.PARAMETERS)
    enums = ", ".join(f"GEARSYM_{stem.upper()}_SHIFT_{s.replace(':', '_').upper()}"
                      for s in mod.SHIFTS)
    fill = "\n".join(f"    p.p_{name} = v[{i}];" for i, name in enumerate(mod.PARAMETERS))
    return f"""
static int constants_{stem}(int shift, gearsym_constants *c)
{{
    static const {P}_shift shifts[] = {{{enums}}};
    {P}_params p;
    double v[{n}];
    if (!read_doubles(v, {n})) return 0;
{fill}
    return {P}_constants_of(shifts[shift], &p, c) == 0;
}}
"""


def harness_source(modules: dict = MODULES) -> str:
    """The harness over the architectures ``modules`` (stem: generated NumPy module)."""
    stems = sorted(modules)
    includes = "\n".join(f'#include "{s}.h"' for s in stems)
    dispatch = "\n".join(
        f'    {"else " if i else ""}if (strcmp(arch, "{s}") == 0) ok = constants_{s}(shift, c);'
        for i, s in enumerate(stems))
    one_way = "\n".join(
        f'    if (strcmp(arch, "{s}") == 0) return gearsym_{s}_one_way_of(shift);'
        for s in stems)
    return f"""/* Requests: V vehicle(8) v a_r | W ARCH SHIFT (<arch>_one_way_of) |
 * OP ARCH SHIFT params... motor(3) vehicle(8) theorem
 * one_way t_tr max_sync v x [y z]; OP: S verdict at (v, a), B its blocked_by, G demand
 * conversions at (v, a)
 * and (v, dtd = y), M/N max/min accel on [x, y] to tol z, D/E max/min demand likewise. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "gearsym_boundary.h"
{includes}

{HARNESS_IO}
static void read_vehicle(gearsym_vehicle *veh, const double *v)
{{
{chr(10).join(f"    veh->{k} = v[{i}];" for i, k in enumerate(VEHICLE))}
}}
{"".join(_arch(s, modules[s]) for s in stems)}
static int constants(const char *arch, int shift, gearsym_constants *c)
{{
    int ok = 0;
{dispatch}
    return ok;
}}

static int one_way_of(const char *arch, int shift)
{{
{one_way}
    return -9;
}}

int main(void)
{{
    char op[8], arch[32];
    while (scanf("%7s", op) == 1) {{
        gearsym_vehicle veh;
        gearsym_constants c;
        gearsym_motor m;
        gearsym_shift_case s;
        double v[18], out[3], x;
        int shift;
        if (strcmp(op, "V") == 0) {{
            if (!read_doubles(v, 10)) return 1;
            read_vehicle(&veh, v);
            put(gearsym_vehicle_road_load(&veh, v[8]));
            gearsym_vehicle_road_load_polynomial(&veh, out);
            put(out[0]);
            put(out[1]);
            put(out[2]);
            put(gearsym_vehicle_output_torque(&veh, v[8], v[9]));
            gearsym_vehicle_output_torque_affine(&veh, v[8], out);
            put(out[0]);
            put(out[1]);
            printf("\\n");
            continue;
        }}
        if (strcmp(op, "W") == 0) {{
            if (scanf("%31s %d", arch, &shift) != 2) return 1;
            printf("%d\\n", one_way_of(arch, shift));
            continue;
        }}
        if (scanf("%31s %d", arch, &shift) != 2 || !constants(arch, shift, &c)) return 1;
        if (!read_doubles(v, 18)) return 1;
        m.P_max = v[0];
        m.T_max = v[1];
        m.w_max = v[2];
        read_vehicle(&veh, v + 3);
        s.c = &c;
        s.motor = &m;
        s.veh = &veh;
        s.theorem = (int)v[11];
        s.one_way = (int)v[12];
        s.t_tr = v[13];
        s.max_sync_time = v[14];
        if (strcmp(op, "S") == 0) {{
            printf("%d", gearsym_shift_verdict(&s, v[15], v[16]));
        }} else if (strcmp(op, "B") == 0) {{
            printf("%d", gearsym_shift_blocked_by(&s, v[15], v[16]));
        }} else if (strcmp(op, "G") == 0) {{
            put(gearsym_demand_of_accel(&c, &m, &veh, v[15], v[16]));
            put(gearsym_accel_of_demand(&c, &m, &veh, v[15], v[17]));
        }} else if (strcmp(op, "M") == 0 || strcmp(op, "N") == 0) {{
            double tol;
            if (!read_doubles(&tol, 1)) return 1;
            printf("%d", (op[0] == 'M' ? gearsym_max_accel : gearsym_min_accel)(
                             &s, v[15], v[16], v[17], tol, &x));
            put(x);
        }} else if (strcmp(op, "D") == 0 || strcmp(op, "E") == 0) {{
            double tol;
            if (!read_doubles(&tol, 1)) return 1;
            printf("%d", (op[0] == 'D' ? gearsym_max_dtd : gearsym_min_dtd)(
                             &s, v[15], v[16], v[17], tol, &x));
            put(x);
        }} else {{
            return 1;
        }}
        printf("\\n");
    }}
    return 0;
}}
"""


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    return compile_harness(harness_source(), tmp_path_factory.mktemp("c_boundary"))


# ------------------------------------------------------------------ cases
ARCH = {"dct-owc": "dct_owc", "dct": "dct", "dbt": "dbt"}
CASES = [("dct-owc", "1:2", (20.0, 45.0, 65.0, 90.0)),   # Theorem 1
         ("dct", "2:1", (8.0, 18.0, 30.0, 45.0)),        # Theorem 3
         ("dbt", "2:1", (8.0, 18.0, 30.0, 45.0))]        # Theorem 3, held torque
PARAMS = [{}, {"P_max": 150e3, "m": 8000.0}, {"T_max": 380.0, "m": 5000.0}]
ACCEL, DTD = (-2.5, 3.0, 111), (-100.0, 100.0, 201)  # gearsym.boundary's grids


class Case:
    """One shift of one vehicle, from Python's own setup: what the C is given."""

    def __init__(self, arch: str, shift: str, params: dict, stem: str | None = None,
                 mod=None):
        """``arch`` a built-in, or a ``gearsym derive`` folder with its ``stem`` and module."""
        self.arch, self.shift, self.params = arch, shift, params
        self.stem = stem or ARCH[arch]
        self.mod = mod = mod or MODULES[self.stem]
        s = setup(arch, shift, 30.0, accel=0.0, params=params)
        self.sh, self.veh, self.motor = s.shift, s.vehicle, s.motor
        self.topo, _ = split_overrides(params, mod.PARAMETERS)
        self.index = list(mod.SHIFTS).index(self.sh.name)
        self.theorem = 1 if self.sh.upshift else 3  # check's dispatch (theorem_for)
        assert not self.sh.upshift or self.sh.off_one_way
        self.one_way = (1 if self.sh.off_kind.startswith("one-way") else 0) | (
            2 if self.sh.on_kind.startswith("one-way") else 0)

    def request(self, op: str, *tail: float, max_sync: float = math.inf) -> list:
        m, veh = self.motor, self.veh
        return [op, self.stem, self.index, *(self.topo[k] for k in self.mod.PARAMETERS),
                m.P_max, m.T_max, m.w_max, *(getattr(veh, k) for k in VEHICLE),
                self.theorem, self.one_way, 0.2, max_sync, *tail]

    def check(self, kmh: float, accel: float | None = None, dtd: float | None = None):
        return gearsym.check(self.arch, self.shift, speed_kmh=kmh, accel=accel, dtd=dtd,
                             params=self.params or None).feasible


CASE_PARAMS = [(a, s, k, p) for a, s, k in CASES for p in PARAMS]
CASE_IDS = [f"{a}-{s}-{'-'.join(p) or 'default'}" for a, s, _, p in CASE_PARAMS]


# ------------------------------------------------------------------ the boundary
def c_boundaries(harness, case: Case, axis: str, speeds) -> dict:
    """{(side, km/h): (rc, value)} of the C search on the axis's whole range, value in m/s^2
    or percent (as gearsym.boundary)."""
    lo, hi, _ = ACCEL if axis == "accel" else DTD
    scale = 1.0 if axis == "accel" else PERCENT  # the C's demand is a fraction
    ops = {"max": "M", "min": "N"} if axis == "accel" else {"max": "D", "min": "E"}
    keys = [(side, kmh) for side in ("max", "min") for kmh in speeds]
    got = run_harness(harness, [case.request(ops[side], kmh * KMH, lo * scale, hi * scale,
                                             C_TOL) for side, kmh in keys])
    return {k: (int(rc), x / scale) for k, (rc, x) in zip(keys, got)}


@pytest.mark.parametrize("axis", ["accel", "dtd"])
@pytest.mark.parametrize(("arch", "shift", "speeds", "params"), CASE_PARAMS, ids=CASE_IDS)
def test_boundary_is_checks_boundary(harness, arch, shift, speeds, params, axis):
    """Bisection on check, point by point: check is feasible STEP inside the C value, not
    feasible STEP (plus the C tol) outside it, nor anywhere further out up to the range's end
    (so the value is the extreme one); at the range's end where the C says the limit lies
    beyond; nowhere in the range where the C says nothing is feasible."""
    case = Case(arch, shift, params)
    lo, hi, _ = ACCEL if axis == "accel" else DTD
    unit = 1.0 if axis == "accel" else 1 / PERCENT  # STEP and C_TOL in the axis's unit
    found = 0
    for (side, kmh), (rc, value) in c_boundaries(harness, case, axis, speeds).items():
        sign, end = (1, hi) if side == "max" else (-1, lo)
        where = f"{arch} {shift} {params} {axis} {side} at {kmh} km/h: C {rc} {value}"

        def feasible(u, kmh=kmh):
            return case.check(kmh, **{axis: float(u)}) is True

        if rc == NONE:
            assert math.isnan(value), where
            assert not any(feasible(u) for u in np.linspace(lo, hi, 9)), where
            continue
        if rc == AT_END:
            assert value == end and feasible(end), where
            continue
        assert rc == FOUND, where
        found += 1
        step, tol = STEP * unit, C_TOL * unit
        assert feasible(value - sign * step), where
        outside = value + sign * (step + tol)
        assert not any(feasible(u) for u in np.linspace(outside, end, 6)), where
    assert found >= 2, f"{arch} {shift} {params} {axis}: few boundaries inside the range"


# gearsym.boundary splits the range at the same roots and scans as the C does, so it agrees
# on the map's fine grid and on a coarse one alike (the dct's Theorem 3 is feasible just above
# 0 %, between grid values); the dbt, whose batched held-torque verdicts are slow, on the
# coarse grid only.
COARSE = {"accel": (-2.5, 3.0, 12), "dtd": (-100.0, 100.0, 11)}  # the same ends, 0.5 / 20


MATCH = [(*c, g) for c, i in zip(CASE_PARAMS, CASE_IDS) for g in ("fine", "coarse")
         if c[0] != "dbt" or g == "coarse"]  # the dbt on the coarse grid only (its cost)
MATCH_IDS = [f"{i}-{g}" for c, i in zip(CASE_PARAMS, CASE_IDS) for g in ("fine", "coarse")
             if c[0] != "dbt" or g == "coarse"]


@pytest.mark.parametrize("axis", ["accel", "dtd"])
@pytest.mark.parametrize(("arch", "shift", "speeds", "params", "grid"), MATCH, ids=MATCH_IDS)
def test_boundary_matches_gearsym_boundary(harness, arch, shift, speeds, params, axis, grid):
    rng = COARSE[axis] if grid == "coarse" else ACCEL if axis == "accel" else DTD
    assert_boundary_matches(harness, Case(arch, shift, params), speeds, axis, rng)


def assert_boundary_matches(harness, case: Case, speeds, axis: str, rng) -> None:
    """The C search on the axis's whole range equals gearsym.boundary on the grid ``rng``
    (the same ends) within the two tolerances, side by side and speed by speed."""
    arch, shift, params = case.arch, case.shift, case.params
    py = gearsym.boundary(arch, shift, speed_kmh=list(speeds), params=params or None,
                          tol=PY_TOL, **{axis: rng})
    key = "accel_{}_mps2" if axis == "accel" else "dtd_{}_percent"
    unit = 1.0 if axis == "accel" else 1 / PERCENT
    for (side, kmh), (rc, value) in c_boundaries(harness, case, axis, speeds).items():
        i = list(speeds).index(kmh)
        want = py[key.format(side)][i]
        where = f"{arch} {shift} {params} {axis} {side} at {kmh} km/h: C {rc} {value}, " \
                f"Python {want}"
        if rc == NONE:
            assert math.isnan(want), where
            continue
        assert value == pytest.approx(want, abs=PY_TOL + C_TOL * unit + 1e-9), where
        assert (rc == AT_END) == bool(py[f"{side}_at_range_end"][i]), where


def test_narrow_band_of_docs_envelope_in_c_and_python(harness):
    """docs/envelope.md: dct-owc 1:2 at 74 km/h with P_max = 100 kW is feasible only from
    about -0.234 to 0.086 m/s^2 (the edges by hand in test_boundary.band_edges: the one-way
    clutch's zero torque, the Eq:Pttr root); on the -2.5:3 m/s^2 range the C and
    gearsym.boundary on an 11-value grid (no feasible cell) give the same two edges, the
    hand ones, and check agrees on either side."""
    from test_boundary import BAND, band_edges

    arch, shift, kmh, params = BAND
    case = Case(arch, shift, params)
    want = band_edges(kmh, params["P_max"])
    py = gearsym.boundary(arch, shift, speed_kmh=[kmh], accel=(-2.5, 3.0, 11), params=params,
                          tol=PY_TOL)
    got = run_harness(harness, [case.request(op, kmh * KMH, -2.5, 3.0, C_TOL)
                                for op in ("N", "M")])
    for (rc, x), side, edge in zip(got, ("min", "max"), want):
        assert rc == FOUND, side
        assert x == pytest.approx(py[f"accel_{side}_mps2"][0], abs=PY_TOL + C_TOL), side
        assert x == pytest.approx(edge, abs=C_TOL), side
    (_, lo), (_, hi) = got
    assert hi - lo < 0.55  # the 11-value grid's step
    for a, ok in ((lo + 0.01, True), (hi - 0.01, True), (lo - 0.01, False), (hi + 0.01, False)):
        assert (case.check(kmh, accel=a) is True) == ok, a


def test_theorem1_boundary_is_the_closed_form_root(harness):
    """dct-owc 1:2 at 65 km/h: the largest acceleration is where the torque phase needs
    exactly P_max (Eq:Pttr; the paper's 1.0 m/s^2 needs 303.4 kW against 200 kW), to
    rounding: no tol enters the closed form."""
    case = Case("dct-owc", "1:2", {})
    ((rc, a),) = run_harness(harness, [case.request("M", 65 * KMH, 0.0, 3.0, 1e-1)])
    assert rc == FOUND
    v = gearsym.check("dct-owc", "1:2", speed_kmh=65.0, accel=a)
    assert v.theorem == "1"
    assert v.values["required_power_W"] == pytest.approx(v.values["power_limit_W"], rel=1e-9)
    assert case.check(65.0, accel=a * (1 - 1e-7)) is True
    assert case.check(65.0, accel=a * (1 + 1e-7)) is False


def test_boundary_range_ends_and_bad_input(harness):
    case = Case("dct", "2:1", {})
    v = 18 * KMH
    got = run_harness(harness, [case.request("M", v, 0.1, 0.1, C_TOL),
                                case.request("M", v, 1.0, 0.5, C_TOL),
                                case.request("M", v, 0.0, 1.0, 0.0),
                                case.request("M", math.nan, 0.0, 1.0, C_TOL),
                                case.request("D", v, 0.2, 0.1, C_TOL)])
    assert got[0][0] in (AT_END, NONE) and (got[0][1] == 0.1) == (got[0][0] == AT_END)
    assert (got[0][0] == AT_END) == (case.check(18.0, accel=0.1) is True)
    for rc, x in got[1:]:
        assert rc == -3 and math.isnan(x)


# ------------------------------------------------------------------ the verdict
@pytest.mark.parametrize(("arch", "shift", "speeds", "params"), CASE_PARAMS, ids=CASE_IDS)
def test_verdict_is_checks(harness, arch, shift, speeds, params):
    """gearsym_shift_verdict against check's verdict (numeric/check.py) at random points;
    where they differ, the point is within 1e-6 m/s^2 of a change of check's verdict."""
    case = Case(arch, shift, params)
    rng = rng_for("verdict", arch, shift, *params)
    kmh = rng.uniform(1.0, 120.0, 100)
    a = rng.uniform(-3.0, 3.5, 100)
    got = run_harness(harness, [case.request("S", k * KMH, x, 0.0) for k, x in zip(kmh, a)])

    def feasible(k, x):
        sc = scenario(case.sh, case.veh, case.motor, k * KMH, accel=x)
        return dispatch.check(case.sh, sc, case.motor, 0.2).feasible is True

    want = [feasible(k, x) for k, x in zip(kmh, a)]
    for k, x, (rc,), w in zip(kmh, a, got, want):
        if (rc == FEASIBLE) != w:
            assert feasible(k, x - 1e-6) != feasible(k, x + 1e-6), (k, x, rc, w)
    assert 0.02 < np.mean(want) < 0.98, np.mean(want)  # both verdicts exercised


@pytest.mark.parametrize("n", [16, pytest.param(60, marks=pytest.mark.full)])
def test_verdict_with_a_max_sync_time_is_checks_where_the_vertex_law_decides(harness, n):
    """dbt 2:1 with max_sync_time 1 s: gearsym_shift_verdict against check's at n random
    points (the first 16 of the 60 in make test: check's scalar vertex law is slow), many of
    them decided by the vertex law (the held law stops at T_A = 0 and synchronises too late
    or not at all), both ways."""
    case = Case("dbt", "2:1", {})
    rng = rng_for("verdict-max-sync", "dbt", "2:1")
    kmh, dtd = rng.uniform(5.0, 120.0, 60)[:n], rng.uniform(0.02, 1.0, 60)[:n]  # powered
    scs = [scenario(case.sh, case.veh, case.motor, k * KMH, dtd=d) for k, d in zip(kmh, dtd)]
    got = run_harness(harness, [case.request("S", k * KMH, sc.a, 0.0, max_sync=1.0)
                                for k, sc in zip(kmh, scs)])
    vertex = []
    for k, sc, (rc,) in zip(kmh, scs, got):
        v = dispatch.check(case.sh, sc, case.motor, 0.2, max_sync_time=1.0)
        assert (rc == FEASIBLE) == (v.feasible is True), (k, sc.a, rc, v.feasible, v.reason)
        if "vertex law" in str(v.values.get("inertia_phase")):
            vertex.append(v.feasible)
    assert len(vertex) >= n / 2 and 3 <= sum(vertex) <= len(vertex) - 3, vertex


@pytest.mark.parametrize(("arch", "shift", "speeds", "params"), CASE_PARAMS[::3],
                         ids=CASE_IDS[::3])
def test_demand_conversions_match_the_scenario(harness, arch, shift, speeds, params):
    """gearsym_demand_of_accel / accel_of_demand against adapters.scenario (Definition 1,
    stuck_A) on random speeds, accelerations and demands."""
    case = Case(arch, shift, params)
    rng = rng_for("demand", arch)
    v = rng.uniform(0.5, 35.0, 100)
    a = rng.uniform(-3.0, 3.0, 100)
    d = rng.uniform(-1.0, 1.0, 100)
    got = np.array(run_harness(harness, [case.request("G", *x) for x in zip(v, a, d)]))
    by_accel = scenario(case.sh, case.veh, case.motor, v, accel=a)
    by_demand = scenario(case.sh, case.veh, case.motor, v, dtd=d)
    np.testing.assert_allclose(got[:, 0], by_accel.dtd, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], by_demand.a, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ a gear a one-way element locks
BLOCKED_NONE, LOCKS_IN_A, LOCKS_IN_B, BLOCKED_SPEED, BLOCKED_DEMAND = 0, 1, 2, 3, 4
LOCK = "one-way element locks in a gear"


@pytest.fixture(scope="module")
def random0(tmp_path_factory):
    """Random topology 0 of tests/topogen.py (gear 1 its one-way clutch E6, gear 2 the brake
    E3), derived by ``gearsym derive`` into a folder: (folder, its text's data, module). Its
    one-way clutch E2, engaged in no gear, would lock in both (test_certify.
    random0_without_idle_lock): made a friction clutch, which changes no C-form, so that
    E6 alone decides."""
    from test_certify import random0_without_idle_lock

    from gearsym.numeric.loader import load_module

    tmp = tmp_path_factory.mktemp("random0")
    text = random0_without_idle_lock()
    (tmp / "random0.toml").write_text(text)
    r = subprocess.run([sys.executable, "-m", "gearsym", "derive", str(tmp / "random0.toml"),
                        "--out", str(tmp / "out")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return str(tmp / "out"), tomllib.loads(text), load_module(str(tmp / "out"))


@pytest.fixture(scope="module")
def lock_harness(random0, tmp_path_factory):
    """The harness over the built-ins and random topology 0's derived C."""
    folder, _, mod = random0
    return compile_harness(harness_source({**MODULES, "random_0": mod}),
                           tmp_path_factory.mktemp("c_lock"),
                           extra=(Path(folder) / "c" / "random_0.c",))


def lock_case(random0, shift: str, m1: float) -> Case:
    folder, _, mod = random0
    return Case(folder, shift, {"m1": m1}, stem="random_0", mod=mod)


def assert_cells_are_the_maps(case: Case, cells, verdict: np.ndarray, feasible) -> None:
    """The C verdicts at the map's (km/h, m/s^2) cells are its feasible (1, 0, and no verdict
    for nan), but at a cell on a boundary (check differs either side of it), on 95 % at
    least."""
    want = np.where(np.isnan(feasible), NO_VERDICT, feasible)
    c_says = np.where(np.isin(verdict, (FEASIBLE, 0)), verdict, NO_VERDICT)
    for (k, a), c, w in zip(cells, c_says.ravel(), want.ravel()):
        if c != w:
            assert case.check(k, accel=a - 1e-6) != case.check(k, accel=a + 1e-6), (k, a, c, w)
    assert np.mean(c_says == want) > 0.95


#: Random topology 0 where E6 would lock in gear 2 (m1 = 3.2: 1:2 Theorem 1, 2:1 Theorem 3)
#: and where it overruns (m1 = 2.8: 1:2 is then a downshift, Theorem 3; 2:1 is Theorem 2, which
#: the C does not cover); the dbt-owc's one-way brake, which never locks, as the control.
LOCK_CASES = [("random0", "1:2", 3.2), ("random0", "2:1", 3.2), ("random0", "1:2", 2.8),
              ("dbt-owc", "1:2", None), ("dbt-owc", "2:1", None)]


@pytest.mark.parametrize(("arch", "shift", "m1"), LOCK_CASES)
def test_c_verdicts_are_the_maps_cell_by_cell(lock_harness, random0, arch, shift, m1):
    """On a 6 x 6 map (--accel), gearsym_shift_verdict is the map's feasible cell by cell
    (1, 0, and no verdict for nan), and gearsym_shift_blocked_by names the map's binding: a
    lock exactly where the map says "one-way element locks in a gear", the demand where it
    says "demand over 100 %", the motor speed only where it says "motor speed"."""
    case = lock_case(random0, shift, m1) if m1 else Case(arch, shift, {}, stem="dbt_owc")
    speeds = "3:33:6" if m1 else "10:100:6"
    m = gearsym.map(case.arch, shift, speed_kmh=speeds, accel="-2:3:6", boundary=False,
                    figures=False, params=case.params or None)
    cells = [(k, a) for k in m.speed_kmh for a in m.values]
    got = run_harness(lock_harness, [case.request(op, k * KMH, a, 0.0)
                                     for k, a in cells for op in ("S", "B")])
    verdict = np.array([int(r[0]) for r in got[::2]]).reshape(m.feasible.shape)
    blocked = np.array([int(r[0]) for r in got[1::2]]).reshape(m.feasible.shape)
    assert_cells_are_the_maps(case, cells, verdict, m.feasible)
    binding = m["binding"]
    np.testing.assert_array_equal(np.isin(blocked, (LOCKS_IN_A, LOCKS_IN_B)), binding == LOCK)
    np.testing.assert_array_equal(blocked == BLOCKED_DEMAND, binding == "demand over 100 %")
    assert np.all(binding[blocked == BLOCKED_SPEED] == "motor speed")
    assert np.all(verdict[blocked != BLOCKED_NONE] == 0)
    assert np.all(binding == LOCK) == (m1 == 3.2)  # every cell, or none
    if m1 != 3.2:
        assert np.any(verdict == FEASIBLE)



@pytest.mark.parametrize(("shift", "m1"), [("1:2", 3.2), ("2:1", 3.2), ("1:2", 2.8)])
def test_c_blocks_the_gear_the_hand_kinematics_lock(lock_harness, random0, shift, m1):
    """E6's slip in gear 2 by hand (test_certify.one_way_slip: Willis's equations of the
    file's planetary sets and its mesh, at an output speed of 1 rad/s, linear in it): the C
    blocks the shift where it is > 0 along the output's direction (v's, at standstill a's),
    in gear B for the 1:2 (E6 off-going), in gear A for the 2:1 (E6 on-coming), and
    gearsym_shift_verdict is then infeasible; elsewhere nothing blocks it."""
    from test_certify import one_way_slip

    _, data, _ = random0
    topo = {**data, "parameters": {**data["parameters"], "m1": m1}}
    slip = one_way_slip(topo, "E6", "2")
    assert abs(slip) > 1e-3
    case = lock_case(random0, shift, m1)
    gear = LOCKS_IN_B if shift == "1:2" else LOCKS_IN_A
    points = [(0.0, 0.5), (0.0, -0.5), (2.0, -1.0), (15.0, 0.5), (30.0, 1.5)]
    got = run_harness(lock_harness, [case.request(op, k * KMH, a, 0.0)
                                     for k, a in points for op in ("B", "S")])
    for (k, a), (blocked,), (verdict,) in zip(points, got[::2], got[1::2]):
        direction = 1.0 if k > 0 else math.copysign(1.0, a)
        locks = slip * direction > 0
        assert blocked == (gear if locks else BLOCKED_NONE), (k, a, slip)
        if locks:
            assert verdict == 0, (k, a)
        v = gearsym.check(case.arch, shift, speed_kmh=k, accel=a, params=case.params)
        assert (v.values.get("blocked_by") == LOCK) == locks, (k, a)


def test_c_boundary_of_a_locking_gear_is_none_and_matches_python(lock_harness, random0):
    """Random topology 0 at m1 = 3.2: no acceleration nor demand is feasible at any speed
    (the C and gearsym.boundary: none; at standstill the lock holds for a > 0 only, the
    output then turning forward); at m1 = 2.8 (the 1:2 a Theorem 3 downshift) the C equals
    gearsym.boundary on the coarse grids (not at 27 km/h: there the largest demand is a
    near-tangent synchronisation, 77.679 % in the C and in held_torque_sync's solve_ivp,
    where the map's batched integration stops finding it at 77.670 %)."""
    speeds = (0.0, 9.0, 27.0)
    for shift in ("1:2", "2:1"):
        case = lock_case(random0, shift, 3.2)
        for axis in ("accel", "dtd"):
            assert all(rc == NONE for rc, _ in c_boundaries(lock_harness, case, axis,
                                                             speeds).values()), (shift, axis)
            assert_boundary_matches(lock_harness, case, speeds, axis, COARSE[axis])
    case = lock_case(random0, "1:2", 2.8)
    for axis in ("accel", "dtd"):
        assert_boundary_matches(lock_harness, case, (3.0, 15.0), axis, COARSE[axis])


def test_standstill_lock_edge_is_zero_in_c_and_python(harness):
    """dbt-owc 1:2 at standstill: by hand, in gear 2 (sun held) Willis's equation of P2,
    0 - w_out = -beta2 (w_ring - w_out), gives w_ring = (1 + beta2)/beta2 w_out, so the
    one-way brake B1 on the ring slips by -w_ring < 0 as the output turns forward: it
    overruns for a > 0 and locks gear 2 for a < 0 (the output turning backwards). The
    smallest feasible acceleration is that edge, a = 0 exactly, in the C
    (GEARSYM_BOUNDARY_FOUND) and in gearsym.boundary, and check agrees either side."""
    beta2 = 4.0  # the file's default
    assert -(1 + beta2) / beta2 < 0  # B1's slip in gear 2 at w_out = 1 rad/s
    case = Case("dbt-owc", "1:2", {}, stem="dbt_owc")
    got = run_harness(harness, [case.request("N", 0.0, -2.5, 3.0, C_TOL),
                                case.request("B", 0.0, -0.5, 0.0),
                                case.request("B", 0.0, 0.5, 0.0)])
    assert got[0] == [FOUND, 0.0]
    assert [int(r[0]) for r in got[1:]] == [LOCKS_IN_B, BLOCKED_NONE]
    py = gearsym.boundary("dbt-owc", "1:2", speed_kmh=[0.0], accel=COARSE["accel"], tol=PY_TOL)
    assert py["accel_min_mps2"][0] == 0.0
    assert case.check(0.0, accel=1e-3) is True and case.check(0.0, accel=-1e-3) is False


def file_one_way(topo: dict, shift: str) -> int:
    """A shift's ``one_way`` from its topology file (read with tomllib): the element engaged
    in gear A only (off-going, 1) and in gear B only (on-coming, 2) where its kind is a
    one-way clutch or brake."""
    a, b = (set(topo["gears"][g]) for g in shift.split(":"))
    (off,), (on,) = a - b, b - a
    kind = {e: topo["elements"][e]["kind"] for e in (off, on)}
    return int(kind[off].startswith("one-way")) | 2 * int(kind[on].startswith("one-way"))


def test_one_way_of_is_the_files(lock_harness, random0):
    """<arch>_one_way_of (the generated C) fills the shift case's one_way as the topology
    file says, for every shift of the built-ins and of random topology 0; -1 for an unknown
    shift."""
    from importlib import resources

    _, data, mod = random0
    files = {stem: tomllib.loads(resources.files("gearsym.builtin").joinpath(
        f"{name}.toml").read_text()) for name, stem in ARCHITECTURES.items()}
    files["random_0"] = data
    mods = {**MODULES, "random_0": mod}
    reqs = [["W", stem, i] for stem in files for i in range(len(mods[stem].SHIFTS))]
    got = run_harness(lock_harness, [*reqs, ["W", "dbt_owc", 2], ["W", "dct", -1]])
    want = [file_one_way(files[stem], list(mods[stem].SHIFTS)[i]) for _, stem, i in reqs]
    assert [int(r[0]) for r in got] == [*want, -1, -1]
    assert {1, 2} <= set(want)  # both roles exercised


# ------------------------------------------------------------------ the vehicle load
def test_vehicle_c_matches_generated_vehicle_py(harness):
    rng = rng_for("vehicle")
    rows = []
    for _ in range(200):
        veh = {"m": rng.uniform(800, 40e3), "r_w": rng.uniform(0.2, 0.6),
               "A_f": rng.uniform(1.5, 10.0), "C_d": rng.uniform(0.2, 1.0),
               "C_r": rng.uniform(0.0, 0.02), "rho": rng.uniform(1.0, 1.3),
               "g": rng.uniform(9.7, 9.9), "alpha": rng.uniform(-0.2, 0.2)}
        rows.append((veh, rng.uniform(0.0, 45.0), rng.uniform(-4.0, 4.0)))
    got = np.array(run_harness(harness, [["V", *(veh[k] for k in VEHICLE), v, a]
                                         for veh, v, a in rows]))
    for (veh, v, a), row in zip(rows, got):
        T_v = vehicle_load.road_load(**veh, v=v)["T_v"]
        poly = vehicle_load.road_load_polynomial(**veh)
        T_o = vehicle_load.output_torque(**veh, v=v, a_r=a)["T_o"]
        T_o0 = vehicle_load.output_torque(**veh, v=v, a_r=0.0)["T_o"]
        want = [T_v, poly["T_v0"], poly["T_v1"], poly["T_v2"], T_o, T_o0,
                vehicle_load.output_torque(**veh, v=v, a_r=1.0)["T_o"] - T_o0]
        np.testing.assert_allclose(row, want, rtol=1e-12, atol=1e-9)


# ------------------------------------------------------------------ check's two no-verdict gates
IDLE_4 = 'E2 = { kind = "one-way-brake", shaft = "s5" }'


@pytest.fixture(scope="module")
def gated(tmp_path_factory):
    """Random topologies 4 and 11 of tests/topogen.py, derived by ``gearsym derive``, and a
    harness over their C: ({seed: (folder, the file's data, module)}, harness). Topology 4's
    one-way brake E2, engaged in no gear, would lock every gear with the vehicle moving
    forward: made a friction brake, which changes no C-form, so that the theorems are
    reached."""
    from topogen import generate

    from gearsym.numeric.loader import load_module

    tmp = tmp_path_factory.mktemp("gates")
    out = {}
    for seed in (4, 11):
        text = generate(seed).text.replace(IDLE_4, IDLE_4.replace("one-way-brake", "brake"))
        (tmp / f"random{seed}.toml").write_text(text)
        folder = tmp / f"out{seed}"
        r = subprocess.run([sys.executable, "-m", "gearsym", "derive",
                            str(tmp / f"random{seed}.toml"), "--out", str(folder)],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        out[seed] = (str(folder), tomllib.loads(text), load_module(str(folder)))
    exe = compile_harness(harness_source({f"random_{k}": m for k, (_, _, m) in out.items()}),
                          tmp, extra=tuple(Path(f) / "c" / f"random_{k}.c"
                                           for k, (f, _, _) in out.items()))
    return out, exe


#: (seed, shift, the gate by hand): topology 4's 1:2 (Theorem 1) hands the torque to the
#: one-way E1 while it slips, its 2:1 (Theorem 3) holds the output through the one-way E1
#: while it slips; 11's R2:R1 turns the input backwards with the vehicle moving forward,
#: braking cells included.
GATE_CASES = [(4, "1:2", "friction"), (4, "2:1", "friction"), (11, "R2:R1", "backwards")]


@pytest.mark.parametrize(("seed", "shift", "gate"), GATE_CASES)
def test_c_gives_no_verdict_where_check_does(gated, seed, shift, gate):
    """gearsym_shift_verdict on a 4 x 7 map (--dtd, standstill included; the C asked at each
    cell's acceleration) is the map's feasible cell by cell, no verdict wherever the map's
    binding is "premise"; and "premise" is where the gate holds by hand, braking cells
    excepted for the one-way gate, but where an override or gear B decides first. The gate
    by hand: the element the construction makes carry torque while slipping is one-way in
    the file (and slips at gear-A speed: Willis's equations, test_certify.one_way_slip), or
    the input's speed in gear A (test_certify.gear_speeds, output at 1 rad/s) is negative,
    so that with the output turning forward (v > 0, or a > 0 at standstill) it turns
    backwards; with the output turning backwards (a < 0 at standstill) a forward gear's
    input turns backwards."""
    from test_certify import gear_speeds, one_way_slip

    from gearsym.numeric.one_way_idle import idle_locks

    files, exe = gated
    folder, topo, mod = files[seed]
    a, b = shift.split(":")
    case = Case(folder, shift, {}, stem=f"random_{seed}", mod=mod)
    assert not any(x.any() for x in idle_locks(case.sh, np.array([1.0, -1.0]),
                                               np.zeros(2)).values())
    m = gearsym.map(folder, shift, speed_kmh="0:45:4", dtd="-80:100:7", boundary=False,
                    figures=False)
    accel = np.asarray(m["accel_mps2"])
    cells = [(k, x) for k, row in zip(m.speed_kmh, accel) for x in row]
    got = run_harness(exe, [case.request("S", k * KMH, x, 0.0) for k, x in cells])
    verdict = np.array([int(r[0]) for r in got]).reshape(m.feasible.shape)
    binding = np.asarray(m["binding"])
    premise = binding == "premise"
    assert np.all(verdict[premise] == NO_VERDICT)
    assert_cells_are_the_maps(case, cells, verdict, m.feasible)
    # the gate by hand
    carrier = {"1:2": topo["gears"][b], "2:1": topo["gears"][a]}.get(shift, [None])[0]
    one_way = carrier is not None and topo["elements"][carrier]["kind"].startswith("one-way")
    assert one_way == (gate == "friction")
    if one_way:  # it freewheels with the input at gear 1's speed: it carries nothing there
        assert one_way_slip(topo, carrier, "1") < -1e-3
    w_in = gear_speeds(topo, a)["input"]
    assert (w_in < 0) == (gate == "backwards")
    direction = np.where(m.speed_kmh[:, None] > 0, 1.0, np.sign(accel))
    driving = np.asarray(m["theorem"]) != "regen"
    gated_here = (one_way & driving) | (w_in * direction < 0)
    decided = np.isin(binding, ("demand over 100 %", "motor speed", LOCK,
                                "gear B cannot carry the demand"))
    np.testing.assert_array_equal(premise, gated_here & ~decided)
    assert premise.any()
    if gate == "backwards":
        assert np.any(premise & (np.asarray(m["theorem"]) == "regen"))


@pytest.mark.parametrize(("seed", "shift"), [(4, "1:2"), (4, "2:1"), (11, "R2:R1")])
def test_c_boundary_of_a_gated_shift_matches_python(gated, seed, shift):
    """The C searches treat a cell without a verdict as gearsym.boundary does (not
    feasible): on both axes, at standstill and moving, they equal gearsym.boundary on the
    coarse grids."""
    files, exe = gated
    folder, _, mod = files[seed]
    case = Case(folder, shift, {}, stem=f"random_{seed}", mod=mod)
    for axis in ("accel", "dtd"):
        assert_boundary_matches(exe, case, (0.0, 20.0, 40.0), axis, COARSE[axis])
