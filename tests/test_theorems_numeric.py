"""The theorem closed forms and the solver's verdicts against independent numerics.

Every oracle here is computed in this file, never taken from the solver's or the generated
code's output:

- the *direct model*: M, D, B of ``ShiftModel`` and the final drive, lambdified at the
  topology defaults, with the motion ``M q' = -D q + [T_m, -T_o/F] + B [T_A, T_B]`` solved
  numerically (2x2 linear systems with NumPy, integration with ``solve_ivp``); the gear
  ratios come from B's columns (the slip of a locked element vanishes);
- the paper's equations transcribed by hand from
  ``/work/shared/paper/no-jerk-gearshift-limitations.tex``: Definition 1, Eq:forces, Eq:dct1,
  Eq:dct2, Eq:Pttr, Eq:thm3, Eq:Th2Tm;
- the paper's claims (Tables 3 and 4, section 3.2) through ``gearsym check --format json``.
"""

from __future__ import annotations

import functools
import json
import math
import subprocess
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from _analysis_cache import analysis
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gearsym.generated import cform
from gearsym.numeric import adapters, loader, theorem1, theorem2, theorem3, types
from gearsym.numeric.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "topologies"
GEARSYM = [sys.executable, "-m", "gearsym"]  # the installed package of this interpreter
KMH = 1 / 3.6
VEH = load_vehicle()
MOTOR = types.Motor(VEH.P_max, VEH.T_max, VEH.w_max)
T_TR = 0.2  # s, the contract's default transfer time

SHIFTS = [("dct", "1:2"), ("dct", "2:1"), ("dbt", "1:2"), ("dbt", "2:1"),
          (str(DOCS / "simpson.toml"), "1:2"), (str(DOCS / "simpson.toml"), "2:3"),
          (str(DOCS / "simpson.toml"), "3:1"),
          (str(DOCS / "zf8hp.toml"), "1:2"), (str(DOCS / "zf8hp.toml"), "4:5"),
          (str(DOCS / "zf8hp.toml"), "8:7")]


# ------------------------------------------------------------------ independent oracles
def wheel_load(v: float, a: float) -> float:
    """T_o = I_v a_r / r_w + T_v with I_v = m r_w^2 (Definition 1, Eq:forces)."""
    mg = VEH.m * VEH.g
    T_v = VEH.r_w * (0.5 * VEH.rho * VEH.A_f * VEH.C_d * v**2 + mg * VEH.C_r * math.cos(
        VEH.alpha) + mg * math.sin(VEH.alpha))
    return VEH.m * VEH.r_w * a + T_v


def t_avail(w: float) -> float:
    return min(VEH.T_max, VEH.P_max / w) if w > 0 else VEH.T_max


@dataclass(frozen=True)
class Direct:
    """The reduced model M q' = -D q + [T_m, -T_o/F] + B [T_A, T_B], numerically."""

    M: np.ndarray
    D: np.ndarray
    B: np.ndarray
    F: float

    def ratio(self, col: int) -> float:
        """Input / output speed with element ``col`` locked: its slip B[:, col] . q = 0."""
        return float(-self.B[1, col] / self.B[0, col])

    @property
    def r_A(self) -> float:
        return self.ratio(0)

    @property
    def r_B(self) -> float:
        return self.ratio(1)

    def stuck(self, col: int, w_out, dw_out, T_o):
        """Only element ``col`` locked (the other open): (T_m, T_col)."""
        r = self.ratio(col)
        q, qd = np.array([r * w_out, w_out]), np.array([r * dw_out, dw_out])
        A = np.array([[1.0, self.B[0, col]], [0.0, self.B[1, col]]])
        b = self.M @ qd + self.D @ q + np.array([0.0, T_o / self.F])
        T_m, T_e = np.linalg.solve(A, b)
        return float(T_m), float(T_e)

    def free(self, unknown: int, T_known, w_in, w_out, dw_out, T_m, T_o):
        """Input free, output on its trajectory, the other element carrying ``T_known``:
        (w_in', T_unknown)."""
        known = 1 - unknown
        q = np.array([w_in, w_out])
        A = np.array([[self.M[0, 0], -self.B[0, unknown]], [self.M[1, 0], -self.B[1, unknown]]])
        b = (-self.D @ q + np.array([T_m, -T_o / self.F]) + self.B[:, known] * T_known
             - self.M[:, 1] * dw_out)
        dw_in, T_e = np.linalg.solve(A, b)
        return float(dw_in), float(T_e)

    def open_B(self, w_in, w_out, dw_out, T_m, T_o):
        return self.free(0, 0.0, w_in, w_out, dw_out, T_m, T_o)

    def transfer(self, w_in, w_out, dw_out, T_m, T_o, T_A):
        return self.free(1, T_A, w_in, w_out, dw_out, T_m, T_o)


@functools.cache
def direct(arch: str, shift: str, overrides: tuple = ()) -> Direct:
    sm = analysis(arch).shift(shift)
    top = sm.topology
    values = {s: float(v) for s, v in top.defaults().items()}
    for name, value in overrides:
        values[top.symbols[name]] = value
    symbols = list(values)
    exprs = [sm.mass_matrix, sm.damping_matrix, sm.element_matrix, sp.sympify(top.final_drive)]
    free = set().union(*(e.free_symbols for e in exprs))
    assert free <= set(symbols), free - set(symbols)
    M, D, B, F = sp.lambdify(symbols, exprs, "numpy")(*values.values())
    return Direct(np.array(M, dtype=float), np.array(D, dtype=float),
                  np.array(B, dtype=float), float(F))


@functools.cache
def module(arch: str):
    if arch in ("dct", "dct-owc", "dbt", "dbt-owc"):
        return loader.load_module(arch)
    return loader.derive_module(arch)


def constants(arch: str, shift: str, overrides: tuple = ()) -> dict:
    mod = module(arch)
    params = dict(mod.PARAMETERS) | dict(overrides)
    return adapters.call(getattr(mod, mod.SHIFTS[shift]["constants"]), params)


def shift_and_scenario(arch: str, shift: str, kmh: float, a: float, overrides: tuple = ()):
    mod = module(arch)
    sh = adapters.shift_of(mod, shift, dict(mod.PARAMETERS) | dict(overrides))
    return sh, adapters.scenario(sh, VEH, MOTOR, kmh * KMH, a)


@functools.cache
def cli(*args: str) -> dict:
    proc = subprocess.run([*GEARSYM, "check", *args, "--format", "json"],
                          capture_output=True, text=True, check=False, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


# ------------------------------------------------------------------ 1. closed forms vs model
PERTURBED = {"dct": (("I_m", 0.41), ("I_out", 0.07), ("c_m", 0.05), ("c_o", 0.011),
                     ("i1", 9.5), ("i2", 4.25)),
             "dbt": (("I_m", 0.22), ("I_out", 0.09), ("I_r", 0.05), ("I_s", 0.012),
                     ("c_m", 0.035), ("c_o", 0.017), ("beta1", 1.7), ("beta2", 3.3),
                     ("I_F", 5.9))}
CASES = [(a, s, ()) for a, s in SHIFTS] + [(a, s, PERTURBED[a]) for a, s in SHIFTS
                                           if a in PERTURBED]


@pytest.mark.parametrize(("arch", "shift", "overrides"), CASES,
                         ids=[f"{Path(a).stem}-{s}{'-perturbed' if o else ''}"
                              for a, s, o in CASES])
def test_closed_forms_match_the_direct_model(arch, shift, overrides):
    dm = direct(arch, shift, overrides)
    c = constants(arch, shift, overrides)
    assert c["F"] == pytest.approx(dm.F, rel=1e-12)
    assert c["r_A"] == pytest.approx(dm.r_A, rel=1e-12)
    assert c["r_B"] == pytest.approx(dm.r_B, rel=1e-12)

    rng = np.random.default_rng(zlib.crc32(f"{Path(arch).stem}{shift}{overrides}".encode()))
    for _ in range(15):
        w_out, dw_out = rng.uniform(-50, 250), rng.uniform(-60, 60)
        T_o, T_m = rng.uniform(-4000, 4000), rng.uniform(-500, 500)
        w_in, T_A = rng.uniform(-200, 900), rng.uniform(-800, 800)
        state = {"w_out": w_out, "dw_out": dw_out, "T_o": T_o}

        def close(got, want, scale):
            assert got == pytest.approx(want, rel=1e-8, abs=1e-9 * scale)

        T_m_A, T_A_A = dm.stuck(0, w_out, dw_out, T_o)
        got = adapters.call(cform.stuck_A, c, state)
        close(got["T_m"], T_m_A, 1e3)
        close(got["T_A"], T_A_A, 1e3)

        T_m_B, T_B_B = dm.stuck(1, w_out, dw_out, T_o)
        got = adapters.call(cform.stuck_B, c, state)
        close(got["T_m"], T_m_B, 1e3)
        close(got["T_B"], T_B_B, 1e3)

        # Theorem 1: gear-A speed, off-going released (T_A = 0), on-coming carrying.
        r = dm.r_A
        A = np.array([[1.0, dm.B[0, 1]], [0.0, dm.B[1, 1]]])
        q, qd = np.array([r * w_out, w_out]), np.array([r * dw_out, dw_out])
        T_m1, T_B1 = np.linalg.solve(A, dm.M @ qd + dm.D @ q + np.array([0.0, T_o / dm.F]))
        got = adapters.call(cform.theorem1, c, state)
        close(got["T_m"], T_m1, 1e3)
        close(got["T_B"], T_B1, 1e3)
        close(got["P_m"], T_m1 * r * w_out, 1e6)

        full = state | {"w_in": w_in, "T_m": T_m}
        dw_in, T_A_open = dm.open_B(w_in, w_out, dw_out, T_m, T_o)
        got = adapters.call(cform.open_B, c, full)
        close(got["dw_in"], dw_in, 1e4)
        close(got["T_A"], T_A_open, 1e3)

        dw_in, T_B_tr = dm.transfer(w_in, w_out, dw_out, T_m, T_o, T_A)
        got = adapters.call(cform.transfer, c, full | {"T_A": T_A})
        close(got["dw_in"], dw_in, 1e4)
        close(got["T_B"], T_B_tr, 1e3)


# ------------------------------------------------------------------ 2. Theorem 3 vs solve_ivp
def integrate_inertia(dm: Direct, w_out0, a_out, T_o, T_m, horizon):
    """Inertia phase of a downshift: T_B = 0, T_m constant, T_A keeps w_out = w_out0 + a_out t;
    terminal event at w_in = r_B w_out."""

    def rhs(t, y):
        return [dm.open_B(y[0], w_out0 + a_out * t, a_out, T_m, T_o)[0]]

    def sync(t, y):
        return y[0] - dm.r_B * (w_out0 + a_out * t)

    sync.terminal = True
    return solve_ivp(rhs, (0.0, horizon), [dm.r_A * w_out0], method="DOP853", events=sync,
                     rtol=1e-12, atol=1e-10, dense_output=True)


#: (arch, accelerations that synchronise, accelerations that never do) at 18 km/h.
THM3 = [("dct", (0.3, 0.8, 1.0, 1.2), (1.25, 1.6)), ("dbt", (0.3, 0.8, 1.0, 1.15), (1.2, 1.6))]


@pytest.mark.parametrize(("arch", "syncing", "never"), THM3, ids=[t[0] for t in THM3])
def test_theorem3_closed_form_matches_integration(arch, syncing, never):
    dm = direct(arch, "2:1")
    c = constants(arch, "2:1")
    v = 18 * KMH
    for a in syncing + never:
        w_out0, a_out, T_o = dm.F * v / VEH.r_w, dm.F * a / VEH.r_w, wheel_load(v, a)
        state = {"w_in0": dm.r_A * w_out0, "w_out0": w_out0, "a_out": a_out,
                 "T_m": VEH.T_max, "T_o": T_o}
        co = adapters.call(cform.sync_coefficients, c, state)
        t_closed = cform.sync_time(co["f0"], co["f1"], co["f2"], co["k"])
        sh, sc = shift_and_scenario(arch, "2:1", 18, a)
        assert sc.T_o == pytest.approx(T_o, rel=1e-12)
        verdict = theorem3.theorem3(sh, sc, MOTOR)
        horizon = 300.0 if a in never else 60.0
        sol = integrate_inertia(dm, w_out0, a_out, T_o, VEH.T_max, horizon)
        if a in never:
            assert sol.status == 0 and len(sol.t_events[0]) == 0, (a, sol.t_events)
            assert math.isnan(t_closed), (a, t_closed)
            assert verdict.values["sync_time_s"] is None and verdict.feasible is False
            continue
        assert len(sol.t_events[0]) == 1, (a, sol.message)
        t_s = float(sol.t_events[0][0])
        assert t_closed == pytest.approx(t_s, rel=1e-6), a
        closed = verdict.values.get("sync_time_closed_form_s", verdict.values["sync_time_s"])
        assert closed == pytest.approx(t_s, rel=1e-6), a
        # The closed-form trajectory w_in(t) (Eq:thm3tpm generalised) along the way.
        for tt in np.linspace(0.0, t_s, 7):
            got = adapters.call(cform.sync_speed, c, state | {"t": tt})["w_in"]
            assert got == pytest.approx(sol.sol(tt)[0], rel=1e-8, abs=1e-8), (a, tt)


# ------------------------------------------------------------------ 3. the paper's equations
def eq_pttr(p: dict, w_out, dw_out, T_o):
    """Eq:Pttr, transcribed: P_m(t_tr) for the dual-clutch transmission."""
    i1, i2 = p["i1"], p["i2"]
    return i1 * w_out * ((i1 * p["I_m"] + p["I_out"] / i2) * dw_out
                         + (i1 * p["c_m"] + p["c_o"] / i2) * w_out + T_o / i2)


@pytest.mark.parametrize("arch", ["dct", "dct-owc"])
def test_theorem1_is_eq_pttr(arch):
    mod = module(arch)
    rng = np.random.default_rng(7)
    for _ in range(20):
        p = dict(mod.PARAMETERS)
        p.update(I_m=rng.uniform(0.05, 1), I_out=rng.uniform(0.01, 0.5),
                 c_m=rng.uniform(0, 0.1), c_o=rng.uniform(0, 0.1), i2=rng.uniform(2, 8))
        p["i1"] = p["i2"] * rng.uniform(1.2, 3)
        c = adapters.call(mod.constants_1_2, p)
        w_out, dw_out, T_o = rng.uniform(0, 150), rng.uniform(-20, 20), rng.uniform(0, 4000)
        got = adapters.call(cform.theorem1, c, {"w_out": w_out, "dw_out": dw_out, "T_o": T_o})
        assert got["P_m"] == pytest.approx(eq_pttr(p, w_out, dw_out, T_o), rel=1e-10)

    # Through the solver, scenario 1: w_out(t_tr) = (v_i + a_r t_tr)/r_w.
    v, a = 65 * KMH, 1.0
    sh, sc = shift_and_scenario(arch, "1:2", 65, a)
    verdict = theorem1.theorem1(sh, sc, MOTOR, T_TR)
    want = eq_pttr(mod.PARAMETERS, (v + a * T_TR) / VEH.r_w, a / VEH.r_w, wheel_load(v, a))
    assert verdict.values["required_power_W"] == pytest.approx(want, rel=1e-10)


def eq_thm3(t, p, v, a, T_2):
    """Eq:thm3, transcribed (T_2 the constant off-going torque of the inertia phase)."""
    e = math.exp(-p["c_m"] / p["I_m"] * t)
    return (-p["i1"] * (v + a * t) / VEH.r_w + e * p["i2"] * v / VEH.r_w
            + (VEH.T_max - T_2) / p["c_m"] * (1 - e))


def eq_thm3_root(p, v, a):
    """First positive root of Eq:thm3, T_2 from Eq:dct2 with T_1 = 0 at t = 0."""
    T_2 = (p["I_out"] * a / VEH.r_w + p["c_o"] * v / VEH.r_w + wheel_load(v, a)) / p["i2"]
    grid = np.linspace(0.0, 30.0, 30001)
    f = np.array([eq_thm3(t, p, v, a, T_2) for t in grid])
    k = int(np.argmax(f > 0))
    assert f[0] < 0 < f[k]
    return brentq(eq_thm3, grid[k - 1], grid[k], args=(p, v, a, T_2), xtol=1e-14, rtol=1e-14)


@pytest.mark.parametrize("arch", ["dct", "dct-owc"])
@pytest.mark.parametrize("a", [0.5, 1.0, 1.2])
def test_theorem3_is_eq_thm3(arch, a):
    v = 18 * KMH
    for c_o, rel in ((0.0, 1e-9), (None, 1e-2)):
        overrides = () if c_o is None else (("c_o", c_o),)
        p = dict(module(arch).PARAMETERS) | dict(overrides)
        want = eq_thm3_root(p, v, a)
        sh, sc = shift_and_scenario(arch, "down", 18, a, overrides)
        assert sh.name == "2:1"
        got = theorem3.theorem3(sh, sc, MOTOR).values["sync_time_s"]
        assert got == pytest.approx(want, rel=rel), (c_o, got, want)


# ------------------------------------------------------------------ 4. the paper's claims
def dct_demand(kmh: float, a: float, gear_ratio: float) -> float:
    """DTD in gear A from Eq:dct1-2 (stuck clutch, the other open): T_m / T_avail."""
    p = module("dct").PARAMETERS
    v = kmh * KMH
    w_out, dw_out = v / VEH.r_w, a / VEH.r_w
    T_clutch = (p["I_out"] * dw_out + p["c_o"] * w_out + wheel_load(v, a)) / gear_ratio
    T_m = p["I_m"] * gear_ratio * dw_out + p["c_m"] * gear_ratio * w_out + T_clutch
    return T_m / t_avail(gear_ratio * w_out)


def test_scenario1_one_way_clutch_is_infeasible_by_theorem1():
    out = cli("dct-owc", "--shift", "up", "--speed", "65", "--accel", "1.0")
    assert (out["theorem"], out["feasible"], out["shift"]) == ("1", False, "1:2")
    assert out["required_power_W"] > 200e3
    assert out["power_limit_W"] == pytest.approx(VEH.P_max, rel=1e-9)
    p = module("dct").PARAMETERS
    v, a = 65 * KMH, 1.0
    want = eq_pttr(p, (v + a * T_TR) / VEH.r_w, a / VEH.r_w, wheel_load(v, a))
    assert out["required_power_W"] == pytest.approx(want, rel=1e-9)


def test_scenario1_dual_clutch_is_feasible_by_theorem2():
    out = cli("dct", "--shift", "up", "--speed", "65", "--accel", "1.0")
    assert (out["theorem"], out["feasible"], out["shift"]) == ("2", True, "1:2")
    assert out.get("transfer_time_s", T_TR) == T_TR
    assert 0 <= out["delta_m_required_rad_s"] <= out["delta_m_max_rad_s"]
    assert out["delta_s_rad_s"] >= 0


@pytest.mark.parametrize("arch", ["dct", "dct-owc"])
def test_scenario2_synchronises(arch):
    out = cli(arch, "--shift", "down", "--speed", "18", "--accel", "1.0")
    assert (out["theorem"], out["feasible"], out["shift"]) == ("3", True, "2:1")
    dm = direct("dct", "2:1")
    v, a = 18 * KMH, 1.0
    sol = integrate_inertia(dm, v / VEH.r_w, a / VEH.r_w, wheel_load(v, a), VEH.T_max, 60.0)
    assert out["sync_time_s"] == pytest.approx(float(sol.t_events[0][0]), rel=1e-6)


@pytest.mark.parametrize(("arch", "feasible"), [("dct-owc", False), ("dct", True)])
def test_scenario3_regenerative_downshift(arch, feasible):
    out = cli(arch, "--shift", "down", "--speed", "45", "--accel", "-1.5")
    assert (out["theorem"], out["feasible"], out["shift"]) == ("regen", feasible, "2:1")


@pytest.mark.parametrize(("shift", "kmh", "gear_ratio"), [("up", 65, 12.0), ("down", 18, 6.0)])
def test_driver_torque_demand_is_80_percent(shift, kmh, gear_ratio):
    dtd = 100 * dct_demand(kmh, 1.0, gear_ratio)
    assert abs(dtd - 80) <= 1.5, dtd
    out = cli("dct", "--shift", shift, "--speed", str(kmh), "--accel", "1.0")
    assert out["scenario"]["dtd_percent"] == pytest.approx(dtd, rel=1e-9)
    # The inverse: --dtd 80 gives an acceleration at which the demand is 80 %, near 1 m/s^2.
    back = cli("dct", "--shift", shift, "--speed", str(kmh), "--dtd", "80")["scenario"]
    assert abs(back["accel_mps2"] - 1.0) < 0.03
    assert 100 * dct_demand(kmh, back["accel_mps2"], gear_ratio) == pytest.approx(80, rel=1e-9)


# ------------------------------------------------------------------ 5-6. Theorem 2
#: An upshift case: (architecture, km/h, m/s^2). Scenario 1 of the paper on dct and dbt.
DCT1, DBT1 = ("dct", 65.0, 1.0), ("dbt", 65.0, 1.0)


@dataclass(frozen=True)
class Upshift:
    """Shift 1:2 of one architecture in one scenario, with the motor law of Theorem 2."""

    dm: Direct
    w_out0: float
    a_out: float
    T_o: float
    T_m0: float
    ramp: float  # N m/s; inf where the motor torque does not enter the output equation

    def w_out(self, t):
        return self.w_out0 + self.a_out * t

    def delta(self, t, w):
        return w - self.dm.r_A * self.w_out(t)

    def law(self, t, w):
        """Eq:Th2Tm, T_m = P_max / w_in (the cases here are power-limited); for a planetary
        set ramped from T_m(0) within the clutch torque-rate limit (section 4.2.2)."""
        if math.isinf(self.ramp):
            return VEH.P_max / w
        return min(self.T_m0 + self.ramp * t, VEH.P_max / w)


@functools.cache
def upshift(case) -> Upshift:
    arch, kmh, a = case
    dm = direct(arch, "1:2")
    v = kmh * KMH
    w_out0, a_out, T_o = dm.F * v / VEH.r_w, dm.F * a / VEH.r_w, wheel_load(v, a)
    T_m0 = dm.stuck(0, w_out0, a_out, T_o)[0]
    w0 = dm.r_A * w_out0
    assert VEH.P_max / w0 < VEH.T_max and w0 < VEH.w_max  # power-limited, below the limit
    # How the off-going torque follows the motor torque in the speed phase (T_B = 0).
    gain = (dm.open_B(w0, w_out0, a_out, 1.0, T_o)[1] - dm.open_B(w0, w_out0, a_out, 0.0,
                                                                   T_o)[1])
    ramp = math.inf if abs(gain) < 1e-12 else VEH.dTdt_max / abs(gain)
    return Upshift(dm, w_out0, a_out, T_o, T_m0, ramp)


def speed_phase(case, torque, t_end=None, target=None, stop_at_limits=False):
    """T_B = 0, T_m = torque(t, w_in), T_A from the output equation, from gear-A speed.
    Ends at t_end, at Delta_M = target, or (stop_at_limits) at the speed limit or a stall
    (d Delta_M / dt = 0). Returns (t, w_in, Delta_M) at the end."""
    u = upshift(case)

    def dw(t, w):
        return u.dm.open_B(w, u.w_out(t), u.a_out, torque(t, w), u.T_o)[0]

    def rhs(t, y):
        return [dw(t, y[0])]

    events = []
    if target is not None:
        def reach(t, y):
            return u.delta(t, y[0]) - target
        reach.terminal, reach.direction = True, 1
        events.append(reach)
    if stop_at_limits:
        def limit(t, y):
            return y[0] - VEH.w_max

        def stall(t, y):
            return dw(t, y[0]) - u.dm.r_A * u.a_out if t > 1e-6 else 1.0
        limit.terminal, limit.direction = True, 1
        stall.terminal, stall.direction = True, -1
        events += [limit, stall]
    sol = solve_ivp(rhs, (0.0, t_end or 30.0), [u.dm.r_A * u.w_out0], method="DOP853",
                    events=events or None, rtol=1e-11, atol=1e-9, max_step=0.01)
    t1, w1 = float(sol.t[-1]), float(sol.y[0, -1])
    return t1, w1, u.delta(t1, w1)


def delta_s(case, delta_m: float, t_tr: float = T_TR) -> float:
    """Speed phase to Delta_M, then T_A ramped linearly to 0 over t_tr (the motor law
    continuing, held at the speed limit): Delta_S at the end of the transfer."""
    u = upshift(case)
    if delta_m > 0:
        # (stopping at a stall too: the largest Delta_M is reached tangentially)
        t1, w1, reached = speed_phase(case, u.law, target=delta_m, stop_at_limits=True)
        assert reached == pytest.approx(delta_m, rel=1e-6, abs=1e-7)
    else:
        t1, w1 = 0.0, u.dm.r_A * u.w_out0
    T_A1 = u.dm.open_B(w1, u.w_out(t1), u.a_out, u.law(t1, w1), u.T_o)[1]

    def rhs(t, y):
        T_A = T_A1 * (1 - (t - t1) / t_tr)
        dw = u.dm.transfer(y[0], u.w_out(t), u.a_out, u.law(t, y[0]), u.T_o, T_A)[0]
        # The speed limit holds in the transfer too: at n_max the motor torque is lowered
        # so that the input does not speed up further.
        return [0.0 if y[0] >= VEH.w_max and dw > 0 else dw]

    sol = solve_ivp(rhs, (t1, t1 + t_tr), [w1], method="DOP853", rtol=1e-11, atol=1e-9,
                    dense_output=True)
    deltas = [u.delta(t, sol.sol(t)[0]) for t in np.linspace(t1, t1 + t_tr, 41)]
    # Delta rises, then falls: it never dips below both ends, so with Delta_M >= 0 the
    # off-going torque keeps its sign through the transfer iff Delta_S >= 0.
    assert min(deltas) >= min(deltas[0], deltas[-1]) - 1e-9
    return deltas[-1]


@functools.cache
def theorem2_verdict(case):
    arch, kmh, a = case
    sh, sc = shift_and_scenario(arch, "1:2", kmh, a)
    assert sc.T_o == pytest.approx(wheel_load(kmh * KMH, a), rel=1e-12)
    assert sc.T_m0 == pytest.approx(upshift(case).T_m0, rel=1e-10)
    return theorem2.theorem2(sh, sc, MOTOR, T_TR, VEH.dTdt_max, "linear")


@pytest.mark.parametrize(("case", "end"), [(DCT1, "speed limit"), (DBT1, "stall")],
                         ids=["dct", "dbt"])
def test_theorem2_speed_phase_matches_integration(case, end):
    v = theorem2_verdict(case).values
    assert v["speed_phase_end"] == end
    t_end, _, dm_max = speed_phase(case, upshift(case).law, stop_at_limits=True)
    assert v["delta_m_max_rad_s"] == pytest.approx(dm_max, rel=1e-6)
    assert v["speed_phase_s"] == pytest.approx(t_end, rel=1e-5)
    assert v["delta_s_rad_s"] == pytest.approx(delta_s(case, dm_max), rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("case", [DCT1, DBT1], ids=["dct", "dbt"])
def test_theorem2_other_actuation_reaches_less_delta_m(case):
    u = upshift(case)
    t_end, _, _ = speed_phase(case, u.law, stop_at_limits=True)
    t_f = 0.6 * t_end  # a fixed time inside the speed phase
    best = speed_phase(case, u.law, t_end=t_f)[2]
    # The solver's own speed phase reaches this Delta_M at the same time.
    arch, kmh, a = case
    sh, sc = shift_and_scenario(arch, "1:2", kmh, a)
    m = theorem2.theorem2_model(sh, sc, MOTOR, VEH.dTdt_max)
    t_solver, _, why = theorem2.speed_phase(m, best)
    assert why == "target" and t_solver == pytest.approx(t_f, rel=1e-6)

    rng = np.random.default_rng(2024)
    for _ in range(6):
        eps = rng.uniform(0.01, 0.3)
        amp = rng.dirichlet(np.ones(3))  # sum 1, so the profile stays in [0, 1]
        freq, phase = rng.uniform(0.5, 15, 3), rng.uniform(0, 2 * np.pi, 3)

        def torque(t, w, eps=eps, amp=amp, freq=freq, phase=phase):
            profile = 0.5 + 0.5 * float(np.sum(amp * np.sin(freq * t + phase)))
            return u.law(t, w) * (1 - eps * profile)

        reached = speed_phase(case, torque, t_end=t_f)[2]
        assert reached < best, (eps, reached, best)


def test_theorem2_delta_s_grows_with_delta_m():
    dm_max = theorem2_verdict(DCT1).values["delta_m_max_rad_s"]
    grid = np.linspace(0.0, dm_max, 9)
    ds = [delta_s(DCT1, x) for x in grid]
    assert all(np.diff(ds) > 0), ds
    assert ds[0] < 0 < ds[-1]  # so a required Delta_M strictly inside (0, Delta_M max)


def test_theorem2_required_delta_m_gives_zero_delta_s():
    v = theorem2_verdict(DCT1)
    assert v.feasible is True
    required = v.values["delta_m_required_rad_s"]
    assert 0 < required < v.values["delta_m_max_rad_s"]
    assert abs(delta_s(DCT1, required)) < 1e-4
    # ... and it is the smallest: a little less and the transfer reverses the clutch torque.
    assert delta_s(DCT1, required - 0.05) < 0 < delta_s(DCT1, required + 0.05)


def test_theorem2_dual_brake_scenario1_is_infeasible():
    """dbt (ring and sun inertias), scenario 1: no Delta_M up to the largest reachable one
    ends the transfer with Delta_S >= 0."""
    v = theorem2_verdict(DBT1)
    dm_max = v.values["delta_m_max_rad_s"]
    ds = [delta_s(DBT1, x) for x in np.linspace(0.0, dm_max, 13)]
    assert max(ds) < 0, ds
    assert v.feasible is False and v.values["delta_m_required_rad_s"] is None


#: dbt, 50 km/h, 1.2 m/s^2 (DTD about 74 %, motor power-limited and below its speed limit):
#: the speed phase ends in a stall, and Delta_S falls again as Delta_M nears its largest value.
DBT_STALL = ("dbt", 50.0, 1.2)


def test_theorem2_verdict_considers_every_reachable_delta_m():
    """Theorem 2: feasible iff SOME reachable Delta_M >= 0 gives Delta_S >= 0. When the
    speed phase ends in a stall, Delta_S is not monotone in Delta_M (the last rad/s take
    long, and meanwhile the output speeds up and the power-limited motor torque falls), so
    the largest Delta_M is not the best one to start the transfer from."""
    out = cli("dbt", "--shift", "up", "--speed", "50", "--accel", "1.2", "--transfer-profile",
              "linear")  # the paper's ramp, which delta_s integrates
    dm_max = out["delta_m_max_rad_s"]
    assert (out["theorem"], out["speed_phase_end"]) == ("2", "stall")
    t_end, w_end, reached = speed_phase(DBT_STALL, upshift(DBT_STALL).law, stop_at_limits=True)
    assert reached == pytest.approx(dm_max, rel=1e-6) and w_end < VEH.w_max
    assert delta_s(DBT_STALL, dm_max) == pytest.approx(out["delta_s_rad_s"], abs=1e-5)
    assert delta_s(DBT_STALL, dm_max) < 0
    x = 0.96 * dm_max  # reached earlier in the speed phase, and sufficient:
    assert delta_s(DBT_STALL, x) > 1.0
    assert out["delta_m_required_rad_s"] is not None, (out["reason"], x)
    # Theorem 2 alone is satisfied; the shift is still not feasible, since gear 2 would need
    # more than T_max at the end (both gears carry the demand, tests/test_gear_b.py).
    g = out["gear_B"]
    assert g["motor_torque_required_Nm"] > VEH.T_max >= g["motor_torque_available_Nm"]
    assert out["feasible"] is False and "cannot carry the demand" in out["reason"]


# ------------------------------------------------------------------ friction sign (Eq:T1)
def element_power(dm: Direct, T_A: float, w_in: float, w_out: float) -> float:
    """Power the off-going element delivers to the shafts, T_A (B[:, 0] . q): a slipping
    friction element only dissipates (Eq:T1, Coulomb: its torque follows the slip's sign), so
    this is <= 0."""
    return T_A * float(dm.B[:, 0] @ np.array([w_in, w_out]))


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_theorem3_inertia_phase_off_going_element_only_dissipates(arch):
    """Scenario 2 (18 km/h, 1.0 m/s^2). A feasible verdict of Theorem 3 stands on the
    inertia phase at T_m = T_max; along it the slipping off-going element must brake, not
    drive. (dbt, ring and sun inertias: T_A = T_B2 needs the wrong sign at T_m = T_max, which
    the paper's section 4.2.3 adaptation does not consider.)"""
    dm, v, a = direct(arch, "2:1"), 18 * KMH, 1.0
    w_out0, a_out, T_o = dm.F * v / VEH.r_w, dm.F * a / VEH.r_w, wheel_load(v, a)
    sol = integrate_inertia(dm, w_out0, a_out, T_o, VEH.T_max, 60.0)
    t_s = float(sol.t_events[0][0])
    powers = []
    for t in np.linspace(1e-3 * t_s, t_s, 9):
        w_in, w_out = float(sol.sol(t)[0]), w_out0 + a_out * t
        T_A = dm.open_B(w_in, w_out, a_out, VEH.T_max, T_o)[1]
        powers.append(element_power(dm, T_A, w_in, w_out))
    verdict = cli(arch, "--shift", "down", "--speed", "18", "--accel", "1.0")
    closed = verdict.get("sync_time_closed_form_s", verdict["sync_time_s"])
    assert closed == pytest.approx(t_s, rel=1e-6)
    if max(powers) > 0:  # T_max is not admissible: the verdict must not stand on it
        assert verdict["motor_torque_limited_to_Nm"] < VEH.T_max
        assert verdict["sync_time_s"] is None or verdict["sync_time_s"] > t_s
    else:
        assert "motor_torque_limited_to_Nm" not in verdict


@pytest.mark.parametrize("case", [DCT1, DBT1, DBT_STALL], ids=["dct", "dbt", "dbt-stall"])
def test_theorem2_speed_phase_off_going_element_only_dissipates(case):
    u = upshift(case)
    t_end, _, _ = speed_phase(case, u.law, stop_at_limits=True)
    for t_f in np.linspace(0.02, 1.0, 6) * t_end:
        t1, w1, delta = speed_phase(case, u.law, t_end=t_f)
        assert delta > 0
        T_A = u.dm.open_B(w1, u.w_out(t1), u.a_out, u.law(t1, w1), u.T_o)[1]
        assert element_power(u.dm, T_A, w1, u.w_out(t1)) < 0, (case, t1)
