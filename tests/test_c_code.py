"""The C99 sources in generated/c agree with the NumPy modules and the solver.

Every generated/c/*.c is compiled with the machine's C compiler under -std=c99 -Wall -Wextra
-Werror -pedantic -O2 and linked, all together, with a harness written here. The harness
reads requests from stdin (one a line) and prints the C results; they are compared with the
generated NumPy modules (constants of every shift), gearsym.theorem1.theorem1_batch and
theorem3_batch (Theorems 1 and 3) and scipy.special.lambertw, on a few hundred random inputs
of each kind.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _c_harness import (
    CC,
    CDIR,
    CFLAGS,
    HARNESS_IO,
    SHARED,
    SOURCES,
    compile_harness,
    rng_for,
    run_harness,
)
from scipy.special import lambertw

from gearsym import units
from gearsym.generated import ARCHITECTURES, cform
from gearsym.generated import vehicle as vehicle_load
from gearsym.numeric import adapters, theorem1, theorem3, types
from gearsym.numeric import check as dispatch
from gearsym.numeric.vehicle import load_vehicle
from gearsym.symbolic import theorems as symbolic_theorems


@functools.cache
def _lambert_functions() -> dict:
    """theorems.Sync.lambert's c0, c1, c2 lambdified once (a second each)."""
    sync = symbolic_theorems.theorems().sync
    args = (symbolic_theorems.F0, symbolic_theorems.F1, symbolic_theorems.F2,
            symbolic_theorems.K)
    return {n: sp.lambdify(args, sync.lambert[n], "numpy") for n in ("c0", "c1", "c2")}


def _lambert(coefficients: dict) -> dict:
    """Eq:thm3adapt's c0, c1, c2 (and k) from the generated regular coefficients f0, f1, f2,
    k, by the derivation's own relations (theorems.Sync.lambert, lambdified here)."""
    co = {key: np.asarray(coefficients[key], dtype=float) for key in ("f0", "f1", "f2", "k")}
    with np.errstate(all="ignore"):
        out = {n: f(co["f0"], co["f1"], co["f2"], co["k"])
               for n, f in _lambert_functions().items()}
    return {**out, "k": co["k"]}

RTOL = 1e-9
HELD_RTOL = 1e-6  # the held-torque inertia phase: two integrators
EDGE = 1e-9  # relative distance to a feasibility boundary within which flags may differ
FEASIBLE, INFEASIBLE, NO_VERDICT, NOT_APPLICABLE = 1, 0, -1, -2
PARAM_SETS, SCENARIOS = 6, 50  # per shift: 300 random scenarios for each theorem

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")

MODULES = {stem: importlib.import_module(f"gearsym.generated.{stem}")
           for stem in ARCHITECTURES.values()}


def test_every_builtin_has_c_sources():
    assert sorted(p.stem for p in SOURCES) == sorted([*MODULES, *SHARED])
    assert sorted(p.stem for p in CDIR.glob("*.h")) == sorted([*MODULES, *SHARED])


# ------------------------------------------------------------------ the harness
def _harness_arch(stem: str) -> str:
    mod = MODULES[stem]
    P = f"gearsym_{stem}"
    params = list(mod.PARAMETERS)
    n = len(params)
    enums = ", ".join(f"GEARSYM_{stem.upper()}_SHIFT_{s.replace(':', '_').upper()}"
                      for s in mod.SHIFTS)
    fill = "\n".join(f"    p.p_{name} = v[{i}];" for i, name in enumerate(params))
    put_c = "\n".join(f"        put(c.{k});" for k in cform.CONSTANTS)
    put_p = "\n".join(f"        put(p.p_{k});" for k in params)
    return f"""
static int run_{stem}(const char *op, int shift)
{{
    static const {P}_shift shifts[] = {{{enums}}};
    const int n_shifts = (int)(sizeof shifts / sizeof shifts[0]);
    {P}_params p;
    {P}_constants c;
    {P}_motor m;
    double v[{n} + 7], a, b;
    int rc;
    if (strcmp(op, "D") == 0) {{
        {P}_default_params(&p);
{put_p}
        return 1;
    }}
    if (strcmp(op, "W") == 0) {{
        if (!read_doubles(v, 2)) return 0;
        put(gearsym_lambert_w(v[0], (int)v[1]));
        return 1;
    }}
    if (!read_doubles(v, {n} + 7)) return 0;
{fill}
    m.P_max = v[{n}];
    m.T_max = v[{n} + 1];
    m.w_max = v[{n} + 2];
    rc = {P}_constants_of(shift >= 0 && shift < n_shifts ? shifts[shift]
                          : ({P}_shift)GEARSYM_{stem.upper()}_N_SHIFTS, &p, &c);
    if (strcmp(op, "K") == 0) {{
        printf("%d", rc);
        if (rc == 0) {{
{put_c}
        }}
    }} else if (strcmp(op, "1") == 0) {{
        printf("%d", gearsym_theorem1(&c, &m, v[{n} + 3], v[{n} + 4], v[{n} + 5], v[{n} + 6],
                                      &a, &b));
        put(a);
        put(b);
    }} else if (strcmp(op, "3") == 0) {{
        printf("%d", gearsym_theorem3(&c, &m, v[{n} + 3], v[{n} + 4], v[{n} + 5], &a));
        put(a);
    }} else if (strcmp(op, "S") == 0) {{
        long steps = GEARSYM_MAX_STEPS;
        printf("%d", gearsym_theorem3_max_sync_within(&c, &m, v[{n} + 3], v[{n} + 4], v[{n} + 5],
                                                      v[{n} + 6], &steps, &a));
        put(a);
    }} else if (strcmp(op, "A") == 0) {{
        put(gearsym_torque_available(&m, v[{n} + 3]));
    }} else {{
        return 0;
    }}
    return 1;
}}
"""


def harness_source(stems: list[str]) -> str:
    includes = "\n".join(f'#include "{s}.h"' for s in stems)
    runs = "\n".join(_harness_arch(s) for s in stems)
    dispatch = "\n".join(
        f'        {"else " if i else ""}if (strcmp(arch, "{s}") == 0) ok = run_{s}(op, shift);'
        for i, s in enumerate(stems))
    return f"""/* Test harness for gearsym's generated C: requests on stdin, results on stdout.
 * A line: OP ARCH SHIFT [numbers]; OP is K (constants), 1 (Theorem 1), 3 (Theorem 3),
 * S (Theorem 3 within a max_sync_time, in t_tr's place), A (torque available), W (Lambert
 * W: z branch) or D (default parameters). */
#include <stdio.h>
#include <string.h>

{includes}

{HARNESS_IO}{runs}
int main(void)
{{
    char op[8], arch[32];
    int shift;
    while (scanf("%7s %31s %d", op, arch, &shift) == 3) {{
        int ok = 0;
{dispatch}
        if (!ok) {{
            fprintf(stderr, "bad request: %s %s %d\\n", op, arch, shift);
            return 1;
        }}
        printf("\\n");
    }}
    return 0;
}}
"""


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    return compile_harness(harness_source(sorted(MODULES)), tmp_path_factory.mktemp("c_harness"))


# ------------------------------------------------------------------ compilation
@pytest.mark.parametrize("source", SOURCES, ids=[p.name for p in SOURCES])
def test_each_source_compiles_alone_without_warnings(source, tmp_path):
    r = subprocess.run([CC, *CFLAGS, "-c", str(source), "-o", str(tmp_path / "x.o")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""


@pytest.mark.parametrize("header", sorted(CDIR.glob("*.h")), ids=lambda p: p.name)
def test_each_header_is_self_contained_and_guarded(header, tmp_path):
    src = tmp_path / "inc.c"
    src.write_text(f'#include "{header.name}"\n#include "{header.name}"\n'
                   "int main(void) { return 0; }\n")
    r = subprocess.run([CC, *CFLAGS, "-I", str(CDIR), "-c", str(src), "-o",
                        str(tmp_path / "inc.o")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------ random inputs
def random_params(mod, rng) -> dict[str, float]:
    return {k: float(v) * float(rng.uniform(0.7, 1.4)) for k, v in mod.PARAMETERS.items()}


def random_motor(rng) -> types.Motor:
    return types.Motor(P_max=float(rng.uniform(80e3, 300e3)),
                        T_max=float(rng.uniform(200.0, 700.0)),
                        w_max=float(rng.uniform(500.0, 1100.0)))


def random_scenarios(sh: types.Shift, rng, n: int) -> dict[str, np.ndarray]:
    """Vehicle speeds and accelerations (one in ten exactly 0) turned into the solver's
    inputs: output-shaft speed and acceleration and the wheel load, for the paper's vehicle."""
    veh = load_vehicle(None)
    v = rng.uniform(0.5, 40.0, n)
    a = np.where(rng.uniform(size=n) < 0.1, 0.0, rng.uniform(-2.0, 3.0, n))
    T_o = vehicle_load.output_torque(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d,
                                     C_r=veh.C_r, rho=veh.rho, g=veh.g, alpha=veh.alpha,
                                     v=v, a_r=a)["T_o"]
    F = sh.consts["F"]
    return {"w_out0": F * v / veh.r_w, "a_out": F * a / veh.r_w, "T_o": T_o,
            "t_tr": rng.uniform(0.05, 0.5, n)}


def cases():
    """(module stem, shift index, shift name) of every built-in shift."""
    return [(stem, i, name) for stem, mod in sorted(MODULES.items())
            for i, name in enumerate(mod.SHIFTS)]


CASES = cases()
CASE_IDS = [f"{stem}-{name}" for stem, _, name in CASES]


def request(op: str, stem: str, index: int, params: dict, motor: types.Motor,
            *tail: float) -> list:
    mod = MODULES[stem]
    values = [params[k] for k in mod.PARAMETERS]
    tail = tuple(tail) + (0.0,) * (4 - len(tail))
    return [op, stem, index, *values, motor.P_max, motor.T_max, motor.w_max, *tail]


# ------------------------------------------------------------------ constants
@pytest.mark.parametrize("stem", sorted(MODULES))
def test_default_parameters_match_the_module(harness, stem):
    (got,) = run_harness(harness, [["D", stem, 0]])
    assert got == [float(v) for v in MODULES[stem].PARAMETERS.values()]


@pytest.mark.parametrize(("stem", "index", "name"), CASES, ids=CASE_IDS)
def test_constants_of_matches_the_numpy_module(harness, stem, index, name):
    mod = MODULES[stem]
    rng = rng_for("K", stem, name)
    sets = [dict(mod.PARAMETERS)] + [random_params(mod, rng) for _ in range(59)]
    motor = random_motor(rng)
    got = run_harness(harness, [request("K", stem, index, p, motor) for p in sets])
    fn = getattr(mod, mod.SHIFTS[name]["constants"])
    for params, row in zip(sets, got):
        assert row[0] == 0
        want = adapters.call(fn, params)
        assert list(want) == list(cform.CONSTANTS)
        np.testing.assert_allclose(row[1:], [want[k] for k in cform.CONSTANTS], rtol=RTOL,
                                   atol=1e-300, err_msg=f"{stem} {name} at {params}")


@pytest.mark.parametrize("stem", sorted(MODULES))
def test_constants_of_rejects_an_unknown_shift(harness, stem):
    mod = MODULES[stem]
    motor = random_motor(rng_for("bad", stem))
    got = run_harness(harness, [request("K", stem, len(mod.SHIFTS), mod.PARAMETERS, motor)])
    assert got == [[-1.0]]


@pytest.mark.parametrize("stem", sorted(MODULES))
def test_torque_available_matches_the_motor(harness, stem):
    rng = rng_for("A", stem)
    reqs, want = [], []
    for _ in range(100):
        motor = random_motor(rng)
        w = float(rng.choice([0.0, -1.0, motor.P_max / motor.T_max, rng.uniform(0, 1200)]))
        reqs.append(request("A", stem, 0, MODULES[stem].PARAMETERS, motor, w))
        want.append(motor.T_avail(w))
    got = [row[0] for row in run_harness(harness, reqs)]
    np.testing.assert_allclose(got, want, rtol=1e-15)


# ------------------------------------------------------------------ Theorem 1
def _theorem_inputs(stem: str, name: str, tag: str):
    """PARAM_SETS random parameter sets and motors (the first: the defaults and the paper's
    motor), each with SCENARIOS random scenarios."""
    mod = MODULES[stem]
    rng = rng_for(tag, stem, name)
    veh = load_vehicle(None)
    for k in range(PARAM_SETS):
        params = dict(mod.PARAMETERS) if k == 0 else random_params(mod, rng)
        motor = (types.Motor(veh.P_max, veh.T_max, veh.w_max) if k == 0
                 else random_motor(rng))
        sh = adapters.shift_of(mod, name, params)
        yield params, motor, sh, random_scenarios(sh, rng, SCENARIOS)


def _near(x, bound) -> np.ndarray:
    """Within EDGE (relative) of a boundary x = bound."""
    return np.abs(x - bound) <= EDGE * np.maximum(np.abs(bound), 1.0)


@pytest.mark.parametrize(("stem", "index", "name"), CASES, ids=CASE_IDS)
def test_theorem1_matches_theorem1_batch(harness, stem, index, name):
    verdicts, held = [], 0
    for params, motor, sh, sc in _theorem_inputs(stem, name, "T1"):
        premise = premise_theorem1(sh.consts)
        held += SCENARIOS * premise
        reqs = [request("1", stem, index, params, motor, sc["w_out0"][i], sc["a_out"][i],
                        sc["T_o"][i], sc["t_tr"][i]) for i in range(SCENARIOS)]
        got = np.array(run_harness(harness, reqs))
        rc, P_req, P_lim = got[:, 0].astype(int), got[:, 1], got[:, 2]
        b = theorem1.theorem1_batch(sh, motor, sc["w_out0"], sc["a_out"], sc["T_o"], sc["t_tr"])
        np.testing.assert_allclose(P_req, b["P_m"], rtol=RTOL, atol=1e-6)
        np.testing.assert_allclose(P_lim, b["P_limit"], rtol=RTOL, atol=1e-6)
        cond = adapters.conditions(sh)["power_peaks_at_release"]
        assert abs(cond) <= EDGE or (cond > 0) == premise, (stem, name, params, cond)
        want = np.where(b["feasible"], FEASIBLE, INFEASIBLE)
        assert b["applies"] == (sh.consts["k_A"] > 0 and cond > 0)
        if not b["applies"]:
            want[:] = NO_VERDICT
        edge = (_near(b["T_m"], motor.T_avail(b["w_in"])) | _near(b["w_in"], motor.w_max)
                | bool(abs(cond) <= EDGE))
        bad = np.flatnonzero((rc != want) & ~edge)
        assert bad.size == 0, (
            f"{stem} {name}: C rc {rc[bad[:5]]}, Python {want[bad[:5]]} at scenarios "
            f"{bad[:5]} (params {params}, {motor})")
        verdicts.extend(rc.tolist())
    _assert_decided(np.array(verdicts), held, both=True)


def premise_theorem1(c: dict) -> bool:
    """Theorem 1's sufficiency premise (section 4.2.1), by hand from the C-form: through the
    torque phase (input and output accelerations prescribed) the motor power is largest at
    T_A = 0 iff -sign(k_A) (C3 - C4 C7/C8)/(C1 - C4 C5/C8) < 0 (sign(k_A): the torque the
    off-going element transmits in its locking direction, docs/theorems.md)."""
    gain = (c["C3"] - c["C4"] * c["C7"] / c["C8"]) / (c["C1"] - c["C4"] * c["C5"] / c["C8"])
    return bool(-np.sign(c["k_A"]) * gain < 0)


def premise_theorem3(c: dict) -> bool:
    """Theorem 3's premises (section 4.2.3), by hand from the C-form: in the inertia phase the
    on-coming element is open and the off-going torque T_A holds the prescribed output
    acceleration (T_A eliminated with the output row). The input acceleration must then rise
    with the motor torque, (C1 - C3 C5/C7)/I_in > 0, and with the on-coming torque,
    sign(k_B) (C4 - C3 C8/C7)/I_in > 0, so that an early on-coming torque (its slip, and so
    its torque, of sign -k_B before synchronisation) only slows it."""
    with_motor = (c["C1"] - c["C3"] * c["C5"] / c["C7"]) / c["I_in"]
    with_on_coming = np.sign(c["k_B"]) * (c["C4"] - c["C3"] * c["C8"] / c["C7"]) / c["I_in"]
    return with_motor > 0 and with_on_coming > 0


def _assert_decided(rc: np.ndarray, held: int, both: bool) -> None:
    """Not a vacuous pass: where no parameter set meets the premise every code is NO_VERDICT;
    otherwise a fair share of the scenarios where it holds is decided (both ways if
    ``both``)."""
    if held == 0:
        assert np.all(rc == NO_VERDICT), sorted(set(rc.tolist()))
        return
    feasible, infeasible = int(np.sum(rc == FEASIBLE)), int(np.sum(rc == INFEASIBLE))
    assert feasible + infeasible >= 0.25 * held, (feasible, infeasible, held)
    if both:
        assert min(feasible, infeasible) >= 0.05 * held, (feasible, infeasible, held)


@pytest.mark.parametrize(("theorem", "premise"), [("T1", premise_theorem1),
                                                  ("T3", premise_theorem3)])
def test_random_inputs_mostly_meet_the_premises(theorem, premise):
    """The random parameter sets exercise decided verdicts on most built-in shifts (so the
    comparisons above are not mostly NO_VERDICT = NO_VERDICT). The premises are physical
    since issue 8.1 (directions of torque and slip, not the file's a/b): Theorem 1's holds on
    upshifts (|r_A| > |r_B|), Theorem 3's on downshifts, so each share is taken over those."""
    def kind(sh: types.Shift) -> str:
        return "T1" if abs(sh.consts["r_A"]) > abs(sh.consts["r_B"]) else "T3"

    cases = [[premise(sh.consts) for _, _, sh, _ in _theorem_inputs(stem, name, theorem)
              if kind(sh) == theorem] for stem, _, name in CASES]
    cases = [any(c) for c in cases if c]
    assert len(cases) >= 4 and sum(cases) >= 0.6 * len(cases), cases


def test_theorem1_paper_scenario_1_is_infeasible(harness):
    """dct-owc upshift at 65 km/h, 1.0 m/s^2: 303.4 kW needed against 200 kW (the paper)."""
    mod = MODULES["dct_owc"]
    veh = load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = adapters.shift_of(mod, "up", dict(mod.PARAMETERS))
    sc = adapters.scenario(sh, veh, motor, 65 * units.KMH, accel=1.0)
    index = list(mod.SHIFTS).index(sh.name)
    ((rc, P_req, P_lim),) = run_harness(harness, [
        request("1", "dct_owc", index, mod.PARAMETERS, motor, sc.w_out0, sc.a_out, sc.T_o,
                types.DEFAULT_TRANSFER_TIME)])
    v = dispatch.check(sh, sc, motor)
    assert (v.theorem, v.feasible) == ("1", False)
    assert rc == INFEASIBLE
    assert P_req == pytest.approx(v.values["required_power_W"], rel=RTOL)
    assert P_lim == pytest.approx(v.values["power_limit_W"], rel=RTOL)
    assert P_req == pytest.approx(303.4e3, abs=0.05e3)


# ------------------------------------------------------------------ Theorem 3
def _expected_theorem3(sh: types.Shift, motor: types.Motor, b: dict,
                       max_sync_time: float | None = None) -> np.ndarray:
    """The C result codes the Python batch implies (``b`` with ``max_sync_time``)."""
    cond = adapters.conditions(sh)
    k = np.asarray(b["coefficients"]["k"], dtype=float) * np.ones_like(b["t_s"])
    finite = np.isfinite(b["t_s"])
    with np.errstate(invalid="ignore"):  # the batch's one logic, held torque included
        want = np.where(b["drives"], NOT_APPLICABLE,
                        np.where(~finite, INFEASIBLE,
                                 np.where(b["w_peak"] > motor.w_max, INFEASIBLE, FEASIBLE)))
        # where the vertex law did not decide (b from friction_on_coming's shift)
        want = np.where(b["faster_possible"] & (want == INFEASIBLE), NO_VERDICT, want)
        if max_sync_time is not None:
            want = np.where((want == FEASIBLE) & (b["t_s"] > max_sync_time), INFEASIBLE, want)
    ok = cond["motor_drives_input_B_open"] > 0 and cond["early_on_coming_slows_input"] > 0
    return np.where(ok & (k >= 0), want, NO_VERDICT)


def friction_on_coming(sh: types.Shift) -> types.Shift:
    """The shift with its on-coming element a friction one: gearsym_theorem3 assumes it (the
    constants do not say), so an early on-coming torque (and the vertex law) is possible."""
    return dataclasses.replace(sh, on_kind="brake")


def _theorem3_edges(motor: types.Motor, b: dict) -> np.ndarray:
    """Scenarios within EDGE of a boundary: speed limit, torque-limited region, or the
    existence of a positive root (z at the branch point -1/e, or a root at t = 0)."""
    co = _lambert(b["coefficients"])
    with np.errstate(all="ignore"):
        q = co["c0"] / co["c1"]
        z = -(co["k"] * co["c2"] / co["c1"]) * np.exp(co["k"] * q)
        roots = [np.where(np.isfinite(z), lambertw(np.nan_to_num(z), br).real, np.nan)
                 / co["k"] - q for br in (0, -1)]
        edge = np.abs(z + math.exp(-1)) <= EDGE
        for t in roots:
            edge |= np.abs(t) <= EDGE * (1 + np.abs(q))
        w = b["w_sync"]
        edge |= np.isfinite(w) & (_near(w, motor.w_max) | _near(motor.T_max * w, motor.P_max))
        edge |= np.isfinite(b["w_peak"]) & _near(b["w_peak"], motor.w_max)
        edge |= np.abs(np.nan_to_num(b["t_s"]) - theorem3.HELD_HORIZON) < 1e-3
    return edge


def _log_abs_z(b: dict) -> np.ndarray:
    """log |z| of Eq:thm3adapt's Lambert W argument z = -(k c2/c1) exp(k c0/c1)."""
    co = _lambert(b["coefficients"])
    with np.errstate(all="ignore"):
        return (np.log(np.abs(co["k"] * co["c2"] / co["c1"])) + co["k"] * co["c0"] / co["c1"]
                ) * np.ones_like(b["t_s"])


# Below this log |z|, exp(k c0/c1) is subnormal or zero in double precision and both
# implementations lose the W_-1 root (test_theorem3_first_root_when_z_underflows_*). The
# C-vs-Python comparison leaves that regime to those tests.
UNDERFLOW = -700.0


def _theorem3_both(harness, stem: str, index: int, params: dict, motor: types.Motor,
                   sh: types.Shift, sc: dict, max_sync_time: float | None, where: str):
    """gearsym_theorem3 (or gearsym_theorem3_max_sync_within) on the scenarios ``sc`` against
    theorem3_batch: the same code off the edges, t_s = -1 where Python has no root or no
    verdict, the same t_s elsewhere. Returns (rc, t_s of the C, the batch, the codes it
    implies, the edges skipped, where both times were compared)."""
    n = len(sc["w_out0"])
    op, tail = ("3", ()) if max_sync_time is None else ("S", (max_sync_time,))
    reqs = [request(op, stem, index, params, motor, sc["w_out0"][i], sc["a_out"][i],
                    sc["T_o"][i], *tail) for i in range(n)]
    got = np.array(run_harness(harness, reqs))
    rc, t_c = got[:, 0].astype(int), got[:, 1]
    b = theorem3.theorem3_batch(friction_on_coming(sh), motor, sc["w_out0"], sc["a_out"],
                                sc["T_o"], max_sync_time)
    want = _expected_theorem3(sh, motor, b, max_sync_time)
    skip = _theorem3_edges(motor, b) | ((_log_abs_z(b) < UNDERFLOW) & (want != NO_VERDICT))
    if max_sync_time is not None:
        skip |= np.abs(np.nan_to_num(b["t_s"]) - max_sync_time) <= HELD_RTOL * max_sync_time
    bad = np.flatnonzero((rc != want) & ~skip)
    assert bad.size == 0, (
        f"{where}: C rc {rc[bad[:5]]}, Python {want[bad[:5]]} at scenarios "
        f"{bad[:5]}; t_s C {t_c[bad[:5]]}, Python {b['t_s'][bad[:5]]}")
    # No root, or no verdict: the C writes t_s = -1.
    none = (want == NO_VERDICT) | ~np.isfinite(b["t_s"])
    assert np.all(t_c[none & ~skip] == -1.0), where
    both = ~none & (rc != NO_VERDICT) & ~skip
    # t_s = W(z)/k - c0/c1: the absolute error scales with the larger of the two terms.
    with np.errstate(all="ignore"):
        lam = _lambert(b["coefficients"])
        q = np.abs(lam["c0"] / lam["c1"]) * np.ones(n)
    err = np.abs(t_c - b["t_s"]) / np.maximum(np.abs(b["t_s"]), np.nan_to_num(q))
    # integrated inertia phase (held torque, power limit, vertex law): two Dormand-Prince
    tol = np.where(np.broadcast_to(b["closed_form"], err.shape), RTOL, HELD_RTOL)
    worst = np.flatnonzero(both & ~(err <= tol))
    assert worst.size == 0, (f"{where}: t_s C {t_c[worst]}, Python "
                             f"{b['t_s'][worst]} (relative error {err[worst]})")
    return rc, t_c, b, want, skip, both


@pytest.mark.parametrize(("stem", "index", "name"), CASES, ids=CASE_IDS)
def test_theorem3_matches_theorem3_batch(harness, stem, index, name):
    compared, held, unproved = 0, 0, 0
    verdicts = []
    for params, motor, sh, sc in _theorem_inputs(stem, name, "T3"):
        premise = premise_theorem3(sh.consts)
        held += SCENARIOS * premise
        cond = adapters.conditions(sh)
        near = min(abs(cond["motor_drives_input_B_open"]),
                   abs(cond["early_on_coming_slows_input"])) <= EDGE
        assert near or premise == (cond["motor_drives_input_B_open"] > 0
                                   and cond["early_on_coming_slows_input"] > 0), (stem, name)
        rc, t_c, b, want, skip, both = _theorem3_both(
            harness, stem, index, params, motor, sh, sc, None, f"{stem} {name}")
        compared += int(both.sum())
        # synchronised over n_max where an early on-coming torque may do better: no t_s
        unproved += int(np.sum(b["held_at_zero"] & (want == NO_VERDICT) & ~skip))
        verdicts.extend(rc.tolist())
    _assert_decided(np.array(verdicts), held, both=False)
    if held:  # (beyond the torque-limited region the integrated phase runs at P_max/w, so
        # fewer of the random power-limited scenarios synchronise than at T_max)
        assert compared + unproved >= 0.8 * SCENARIOS, (
            f"only {compared} synchronisation times compared")


#: The dbt 2:1 maps (gearsym map dbt 2:1, 5-120 km/h x 24, --accel -2:3:26, --dtd 0:100:26)
MAP_KMH = np.linspace(5.0, 120.0, 24)
MAP_AXES = {"accel": np.linspace(-2.0, 3.0, 26), "dtd": np.linspace(0.0, 1.0, 26)}


@pytest.mark.parametrize("max_sync_time", [None, 1.0], ids=["no-limit", "1s"])
@pytest.mark.parametrize("axis", sorted(MAP_AXES))
def test_theorem3_matches_theorem3_batch_on_the_dbt_maps(harness, axis, max_sync_time):
    """On every cell of the dbt 2:1 maps (paper's motor and vehicle) the C verdict and t_s
    are theorem3_batch's, the cells the vertex law decides (the on-coming brake free to slip
    where the held law stops at the off-going zero torque and is too slow) included: many
    of them, both feasible and infeasible."""
    mod, veh = MODULES["dbt"], load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = adapters.shift_of(mod, "2:1", dict(mod.PARAMETERS))
    cells = [adapters.scenario(sh, veh, motor, kmh * units.KMH, **{axis: float(u)})
             for kmh in MAP_KMH for u in MAP_AXES[axis]]
    sc = {k: np.array([getattr(c, k) for c in cells]) for k in ("w_out0", "a_out", "T_o")}
    rc, _, b, want, skip, both = _theorem3_both(
        harness, "dbt", list(mod.SHIFTS).index("2:1"), dict(mod.PARAMETERS), motor, sh, sc,
        max_sync_time, f"dbt 2:1 {axis} map, max_sync_time {max_sync_time}")
    early = b["early"] & ~skip
    assert np.sum(early & both) >= 30, int(np.sum(early & both))
    assert np.sum(early & (rc == FEASIBLE)) >= 10 and np.sum(early & (rc == INFEASIBLE)) >= 10
    assert np.sum(skip) <= 0.02 * len(rc), int(np.sum(skip))


def first_root(c0: float, c1: float, c2: float, k: float, horizon: float = 100.0) -> float:
    """The first t > 0 with c0 + c1 t + c2 exp(-k t) = 0, by a scan and brentq (or nan)."""
    from scipy.optimize import brentq

    def f(t):
        return c0 + c1 * t + c2 * math.exp(-k * t)

    ts = np.linspace(0.0, horizon, 200001)
    vals = c0 + c1 * ts + c2 * np.exp(-k * ts)
    change = np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1]))
    if change.size == 0:
        return math.nan
    i = int(change[0])
    return brentq(f, ts[i], ts[i + 1], xtol=1e-15, rtol=1e-14)


# Power-on downshifts at small, non-zero accelerations: |k c0/c1| is then in the thousands,
# exp(k c0/c1) underflows, z comes out as 0 (or subnormal), and the W_-1 branch's root, the
# first synchronisation (about 0.1 s), is lost: the closed form returns the later W_0 root
# t ~ -c0/c1 (10^4 s, far above the speed limit), or, in C with a subnormal z, a wrong time.
SMALL_ACCEL = [("dct", 30.0, 0.01), ("dbt", 30.0, 0.01), ("dbt_owc", 45.0, 0.015)]


def _small_accel_case(stem: str, kmh: float, accel: float):
    mod = MODULES[stem]
    veh = load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = adapters.shift_of(mod, "down", dict(mod.PARAMETERS))
    sc = adapters.scenario(sh, veh, motor, kmh * units.KMH, accel=accel)
    b = theorem3.theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    co = {key: float(v) for key, v in _lambert(b["coefficients"]).items()}
    root = first_root(co["c0"], co["c1"], co["c2"], co["k"])
    assert 0 < root < 1.0, root
    return mod, motor, sh, sc, b, root


@pytest.mark.parametrize(("stem", "kmh", "accel"), SMALL_ACCEL)
def test_theorem3_first_root_when_z_underflows_python(stem, kmh, accel):
    """cform.sync_time (template cform.py.j2): the first root where exp(k c0/c1) underflows.

    Fails at gearsym 0.1.0: e.g. dbt, downshift at 30 km/h and 0.01 m/s^2 gives t_s =
    20466.6 s and "NOT feasible (above the speed limit)", where 0 and 0.05 m/s^2 both give
    about 0.1 s and feasible, and the true first root is 0.0966 s.
    """
    mod, motor, sh, sc, b, root = _small_accel_case(stem, kmh, accel)
    assert float(_log_abs_z(b)) < UNDERFLOW  # the regime this test is about
    assert float(b["t_s_closed_form"]) == pytest.approx(root, rel=1e-6)
    neighbours = [dispatch.check(sh, adapters.scenario(sh, load_vehicle(None), motor,
                                                   kmh * units.KMH, accel=a), motor)
                  for a in (0.0, 2 * accel + 0.05)]
    v = dispatch.check(sh, sc, motor)
    assert v.theorem == "3"
    assert v.feasible == neighbours[0].feasible == neighbours[1].feasible, v.reason


@pytest.mark.parametrize(("stem", "kmh", "accel"), SMALL_ACCEL)
def test_theorem3_first_root_when_z_underflows_c(harness, stem, kmh, accel):
    """gearsym_<arch>_theorem3 (template arch.c.j2): same regime, same first root.

    Fails at gearsym 0.1.0: z = sign * exp(log |z|) underflows to 0 or a subnormal, and
    gearsym_<arch>_lambert_w(z, -1) returns NAN (z = -0.0) or an inaccurate value.
    """
    mod, motor, sh, sc, b, root = _small_accel_case(stem, kmh, accel)
    index = list(mod.SHIFTS).index(sh.name)
    ((rc, t_s),) = run_harness(harness, [
        request("3", stem, index, mod.PARAMETERS, motor, sc.w_out0, sc.a_out, sc.T_o)])
    if bool(b["admissible"]):
        assert t_s == pytest.approx(root, rel=1e-6)
    else:  # the closed form's root would make the off-going brake drive: held torque
        assert t_s == pytest.approx(float(b["t_s"]), rel=HELD_RTOL)
    assert rc in (FEASIBLE, NOT_APPLICABLE)


def test_theorem3_paper_scenario_2_matches_the_solver(harness):
    """A power-on downshift of the dct at 18 km/h: the C and the solver's verdict agree."""
    mod = MODULES["dct"]
    veh = load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = adapters.shift_of(mod, "down", dict(mod.PARAMETERS))
    sc = adapters.scenario(sh, veh, motor, 18 * units.KMH, accel=1.0)
    index = list(mod.SHIFTS).index(sh.name)
    ((rc, t_s),) = run_harness(harness, [
        request("3", "dct", index, mod.PARAMETERS, motor, sc.w_out0, sc.a_out, sc.T_o)])
    v = theorem3.theorem3(sh, sc, motor)
    assert v.theorem == "3"
    assert rc == {True: FEASIBLE, False: INFEASIBLE, None: NOT_APPLICABLE}[v.feasible]
    if v.values["sync_time_s"] is not None:
        assert t_s == pytest.approx(v.values["sync_time_s"], rel=RTOL)
        assert t_s == pytest.approx(v.values["sync_time_brentq_s"], rel=1e-8)


# ------------------------------------------------------------------ Lambert W
def _lambert_inputs() -> list[tuple[float, int]]:
    rng = rng_for("W")
    e_inv = math.exp(-1)
    neg = np.concatenate([rng.uniform(-e_inv, 0.0, 100),
                          -e_inv + np.logspace(-10, math.log10(e_inv) - 1e-9, 60),
                          -np.logspace(-15, -1, 40)])
    tiny_neg = -np.logspace(-300, -16, 20)  # branch -1 only: W_0 has its own test
    pos = np.concatenate([rng.uniform(0.0, 10.0, 60), np.logspace(-15, 300, 100)])
    out = ([(float(z), br) for z in neg for br in (0, -1)] + [(float(z), -1) for z in tiny_neg]
           + [(float(z), 0) for z in pos])
    return out + [(-e_inv, 0), (-e_inv, -1), (0.0, 0), (1.0, 0), (math.e, 0)]


def _reference_w(z: float, branch: int) -> float:
    """scipy.special.lambertw, or mpmath at 40 digits where scipy's own residual shows it
    inaccurate: on branch -1 within about 1e-9 of the branch point -1/e, scipy 1.17 returns
    about -1 - 8e-10 where W is -1 - 2.3e-5 (its documentation warns of the branch point);
    -1 at the branch point itself."""
    if z == -math.exp(-1):  # scipy 1.17 gives nan at the branch point (scipy issue 24770)
        return -1.0
    ref = complex(lambertw(z, branch))
    assert abs(ref.imag) < 1e-7, (z, branch, ref)
    w = ref.real
    if z == 0 or abs(w * math.exp(w) - z) <= 1e-12 * abs(z):
        return w
    import mpmath

    assert abs(z + math.exp(-1)) < 1e-8, ("scipy inaccurate far from -1/e", z, branch, w)
    with mpmath.workdps(40):
        return float(mpmath.lambertw(mpmath.mpf(z), branch).real)


def test_lambert_w_matches_scipy(harness):
    inputs = _lambert_inputs()
    assert len(inputs) >= 500
    want = [_reference_w(z, br) for z, br in inputs]
    for stem in sorted(MODULES):
        got = [row[0] for row in run_harness(harness, [["W", stem, 0, z, br]
                                                       for z, br in inputs])]
        for (z, br), w, ref in zip(inputs, got, want):
            assert w == pytest.approx(ref, rel=RTOL, abs=1e-300), (stem, z, br)
            assert (w <= -1.0) if br == -1 else (w >= -1.0), (stem, z, br, w)
            if z != 0:
                assert w * math.exp(w) == pytest.approx(z, rel=1e-12, abs=1e-300), (z, br)


def test_lambert_w_outside_the_real_domain_is_nan(harness):
    inputs = [(-0.5, 0), (-0.5, -1), (-1.0, 0), (0.0, -1), (0.5, -1), (float("nan"), 0),
              (float("nan"), -1)]
    got = [row[0] for row in run_harness(harness, [["W", "dbt", 0, z, br]
                                                   for z, br in inputs])]
    assert all(math.isnan(w) for w in got), list(zip(inputs, got))


def test_lambert_w_principal_branch_is_relatively_accurate_near_zero(harness):
    """W_0(z) ~ z - z^2 for tiny |z|; the C must keep its relative accuracy there.

    Fails at gearsym 0.1.0: the Halley loop of gearsym_<arch>_lambert_w (template arch.c.j2)
    stops on an absolute step, |step| <= 1e-15 (1 + |w|), so the relative error passes 1e-9
    for |z| below about 1e-24 (4.5e-6 at 1e-27, 1.1e-2 at 1e-30) and the result is 0 below
    about 1e-32 (z = 1e-100, -1e-293). Harmless inside theorem3, where W/k is added to
    -c0/c1, but the function is public in the header.
    """
    zs = [float(s * z) for z in np.logspace(-300, -16, 30) for s in (1.0, -1.0)]
    got = [row[0] for row in run_harness(harness, [["W", "dbt", 0, z, 0] for z in zs])]
    wrong = [(z, w) for z, w in zip(zs, got)
             if w != pytest.approx(_reference_w(z, 0), rel=RTOL, abs=1e-300)]
    assert not wrong, f"{len(wrong)} of {len(zs)} inaccurate, e.g. {wrong[:3]}"


# ------------------------------------------------------------------ non-finite inputs
BAD_INPUT = -3


def test_non_finite_inputs_get_the_bad_input_code(harness):
    """theorem1 once said FEASIBLE for T_o = -inf and torque_available(NaN) gave T_max."""
    mod = MODULES["dct"]
    veh = load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    inf, nan = math.inf, math.nan
    bad = [(inf, 1.0, 100.0), (nan, 1.0, 100.0), (50.0, inf, 100.0), (50.0, -inf, 100.0),
           (50.0, nan, 100.0), (50.0, 1.0, -inf), (50.0, 1.0, inf), (50.0, 1.0, nan)]
    reqs = []
    for w, a, T in bad:
        reqs.append(request("1", "dct", 0, mod.PARAMETERS, motor, w, a, T, 0.2))
        reqs.append(request("3", "dct", 1, mod.PARAMETERS, motor, w, a, T))
    reqs.append(request("1", "dct", 0, mod.PARAMETERS, motor, 50.0, 1.0, 100.0, nan))
    got = run_harness(harness, reqs)
    assert [int(row[0]) for row in got] == [BAD_INPUT] * len(reqs)
    for row in got:
        assert all(math.isnan(x) for x in row[1:]) or row[1:] == [-1.0]
    nan_motor = types.Motor(nan, veh.T_max, veh.w_max)
    (row,) = run_harness(harness, [request("3", "dct", 1, mod.PARAMETERS, nan_motor, 50.0,
                                           1.0, 100.0)])
    assert int(row[0]) == BAD_INPUT
    (avail,), = run_harness(harness, [request("A", "dct", 0, mod.PARAMETERS, motor, nan)])
    assert math.isnan(avail)
    (w_inf,), (w_nan,) = run_harness(harness, [["W", "dct", 0, inf, 0],
                                               ["W", "dct", 0, nan, 0]])
    assert w_inf == inf and math.isnan(w_nan)


# ------------------------------------------------------------------ continuity at a_out -> 0
def _sync_root(sh: types.Shift, motor: types.Motor, sc) -> float:
    """First t > 0 with w_in(t) = r_B w_out(t) on the closed-form inertia phase at T_max
    (cform.sync_speed, not the c0, c1, c2 of sync_time), by a scan and brentq."""
    from scipy.optimize import brentq

    def f(t):
        w = adapters.call(cform.sync_speed, sh.consts, {
            "w_in0": sh.consts["r_A"] * sc.w_out0, "w_out0": sc.w_out0, "a_out": sc.a_out,
            "T_m": motor.T_max, "T_o": sc.T_o, "t": t})["w_in"]
        return w - sh.consts["r_B"] * (sc.w_out0 + sc.a_out * t)

    ts = np.linspace(1e-6, 5.0, 5001)
    vals = np.array([f(t) for t in ts])
    i = int(np.flatnonzero(np.sign(vals[1:]) != np.sign(vals[:-1]))[0])
    return brentq(f, ts[i], ts[i + 1], xtol=1e-15, rtol=1e-14)


@pytest.mark.parametrize("accel", [0.0, 1e-16, -1e-16, 1e-14, -1e-14, 1e-12, 1e-10, 1e-8,
                                   1e-6, 1e-4, -1e-4, 1e-2])
def test_theorem3_is_continuous_in_the_acceleration(harness, accel):
    """dct power-on downshift at 18 km/h: 0.0712 s at 0 m/s^2, and the same near it.

    Fails at gearsym 0.1.0: 1e-14 m/s^2 gave "never" (5.1e16 s, the wrong Lambert W branch)
    and 1e-12 gave 0.0625 s (12 % low, cancellation in W/k - c0/c1)."""
    mod = MODULES["dct"]
    veh = load_vehicle(None)
    motor = types.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = adapters.shift_of(mod, "down", dict(mod.PARAMETERS))
    sc = adapters.scenario(sh, veh, motor, 18 * units.KMH, accel=accel)
    root = _sync_root(sh, motor, sc)
    assert root == pytest.approx(0.0712, abs=1e-3)
    v = dispatch.check(sh, sc, motor)
    assert v.theorem == "3" and v.feasible is True
    assert v.values["sync_time_s"] == pytest.approx(root, rel=1e-9)
    index = list(mod.SHIFTS).index(sh.name)
    ((rc, t_s),) = run_harness(harness, [
        request("3", "dct", index, mod.PARAMETERS, motor, sc.w_out0, sc.a_out, sc.T_o)])
    assert rc == FEASIBLE
    assert t_s == pytest.approx(root, rel=1e-9)


def test_sync_time_matches_brentq_on_random_coefficients():
    """gearsym.runtime.lambert_time (guess + two Halley steps) against a scan and brentq, over
    coefficients spanning many decades, c1 down to 1e-12 of c0."""
    from gearsym.runtime import lambert_time

    rng = rng_for("sync")
    n = 400
    c0 = rng.normal(size=n) * 10 ** rng.uniform(-2, 2, n)
    c1 = rng.normal(size=n) * 10 ** rng.uniform(-12, 2, n)
    c2 = rng.normal(size=n) * 10 ** rng.uniform(-2, 2, n)
    k = 10 ** rng.uniform(-0.5, 1.5, n)
    got = lambert_time(c0, c1, c2, k)
    compared = 0
    for i in range(n):
        want = first_root(c0[i], c1[i], c2[i], k[i], horizon=50.0)
        if math.isnan(want):
            assert math.isnan(got[i]) or got[i] > 49.9, (c0[i], c1[i], c2[i], k[i], got[i])
            continue
        assert got[i] == pytest.approx(want, rel=1e-9, abs=1e-12), (c0[i], c1[i], c2[i], k[i])
        compared += 1
    assert compared > n // 5
