"""Issue 15.4: Theorem 3 beyond the torque-limited region and at light demand, against
numerics written here.

Oracles (never gearsym's own functions):

- the dct's inertia phase by hand from the paper: Eq:dct1 and Eq:dct2 with the on-coming
  clutch open (T_1 = 0 in the paper's numbering, gear 1 on-coming), the off-going clutch
  torque from Eq:dct2 on the no-jerk output (Definition 1, Eq:forces), the motor at its
  limit T_avail(w) = min(T_max, P_max/w) (section 3.1), integrated with ``solve_ivp`` until
  the motor reaches gear-1 speed;
- for the coupled models (dbt, the docs topologies) the direct model M q' = -D q + ... of
  ``test_theorems_numeric`` (SymPy's matrices, solved with NumPy), the largest admissible
  torque found there: T_avail(w), lowered to the torque that zeroes the off-going torque
  where T_avail would make that friction element deliver power (Eq:T1);
- a brute force over motor torque shapes (piecewise-constant fractions of the admissible
  torque): none synchronises earlier than the verdict's t_s (necessity of the extension);
- the count of no-verdict cells over 5-120 km/h x accel -2:3 and x demand 0:100 % on every
  built-in and two docs/topologies files: 0 (forward shifts; the reverse ones are refused
  elsewhere).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from test_theorems_numeric import DOCS, VEH, direct, element_power, t_avail, wheel_load

import gearsym
from gearsym.numeric import theorem3
from gearsym.numeric.loader import load_module
from gearsym.numeric.setup import setup

KMH = 1 / 3.6
HORIZON = 60.0  # s: a phase that does not synchronise within it counts as never (docs)
DCT = load_module("dct").PARAMETERS


def dct_inertia(kmh: float, a: float, shape=None, horizon: float = HORIZON):
    """The dct 2:1 inertia phase by hand (Eq:dct1, Eq:dct2 with T_1 = 0; gear 2 off-going,
    clutch torque T_2 on its slip w_m - i2 w_out > 0). ``shape``: the fraction of T_avail
    the motor gives at time t (default 1: the largest); where the output slows down, the
    motor speed is held at n_max until gear-1 speed comes down to it. Returns (t_s or None,
    highest motor speed, lowest T_2 along, T_2 at the start)."""
    p = DCT
    v0 = kmh * KMH
    T_o = wheel_load(v0, a)

    def w_out(t):
        return (v0 + a * t) / VEH.r_w

    def T_2(t):  # Eq:dct2 with w_out'' = a / r_w and T_1 = 0
        return (p["I_out"] * a / VEH.r_w + p["c_o"] * w_out(t) + T_o) / p["i2"]

    def rhs(t, y):  # Eq:dct1
        frac = 1.0 if shape is None else shape(t)
        dw = (frac * t_avail(y[0]) - p["c_m"] * y[0] - T_2(t)) / p["I_m"]
        if a < 0 and y[0] >= VEH.w_max * (1 - 1e-6):  # held below n_max while gear-1
            dw = min(dw, 0.0)  # speed comes down (the motor can: dw > 0 at T_avail)
        return [dw]

    def sync(t, y):
        return y[0] - p["i1"] * w_out(t)
    sync.terminal, sync.direction = True, 1
    sol = solve_ivp(rhs, (0.0, horizon), [p["i2"] * w_out(0.0)], events=sync, rtol=1e-10,
                    atol=1e-9, max_step=0.02, dense_output=True)
    t_s = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    end = t_s if t_s is not None else horizon
    ts = np.linspace(0.0, end, 401)
    return (t_s, float(np.max(sol.sol(ts)[0])), min(T_2(0.0), T_2(end)), T_2(0.0))


def _near(x: float, bound: float, rel: float = 1e-4) -> bool:
    return abs(x - bound) <= rel * abs(bound)


@pytest.mark.parametrize("axis", ["accel", "dtd"])
@pytest.mark.parametrize("arch", ["dct", "dct-owc"])
def test_dct_downshift_map_against_the_hand_integration(arch, axis):
    """Every cell of the 2:1 map over 5-120 km/h: the theorem (regen where the off-going
    clutch torque of Eq:dct2 is <= 0 at the start, the light-demand premise), and on the
    Theorem 3 cells the verdict and t_s of the hand integration at the motor's limit;
    the motor speed along every feasible construction is at most n_max."""
    rng = "-2:3:11" if axis == "accel" else "0:100:11"
    m = gearsym.map(arch, "2:1", speed_kmh="5:120:12", boundary=False, **{axis: rng})
    assert not np.isnan(m.feasible).any()
    checked = beyond = held = 0
    for i, kmh in enumerate(m.speed_kmh):
        for j in range(len(m.values)):
            a = float(m["accel_mps2"][i, j])
            if m["binding"][i, j] == "demand over 100 %":
                continue
            t_s, w_top, T2_low, T2_start = dct_inertia(float(kmh), a)
            if abs(T2_start) < 1e-6:
                continue  # on the dispatch boundary
            assert (m["theorem"][i, j] == "regen") == (T2_start <= 0), (kmh, a)
            if m["theorem"][i, j] != "3":
                continue
            assert T2_low >= 0  # the off-going clutch only brakes along the phase
            if i2_speed(kmh) > VEH.w_max:  # over speed in gear A before the shift
                assert m.feasible[i, j] == 0.0
                continue
            if t_s is None:
                assert m.feasible[i, j] == 0.0, (kmh, a)
                assert m["binding"][i, j] == "never synchronises"
                checked += 1
                continue
            if _near(t_s, HORIZON) or (a >= 0 and _near(w_top, VEH.w_max)):
                continue
            want = w_top <= VEH.w_max
            assert m.feasible[i, j] == float(want), (kmh, a, t_s, w_top)
            held += a < 0 and w_top > VEH.w_max * (1 - 1e-5)
            assert m["sync_time_s"][i, j] == pytest.approx(t_s, rel=1e-6), (kmh, a)
            beyond += VEH.T_max * w_top > VEH.P_max
            checked += 1
    assert checked > 25 and beyond > 5, (checked, beyond)
    assert held or axis == "dtd"  # a slowing output with the motor held at n_max


def i2_speed(kmh: float) -> float:
    return DCT["i2"] * kmh * KMH / VEH.r_w


@pytest.mark.parametrize(("kmh", "a"), [(35.0, 1.1), (60.0, 0.6), (90.0, 0.3)])
def test_dct_check_past_the_corner_speed(kmh, a):
    """The issue's cell (35 km/h, 1.1 m/s^2: no verdict before) and two more past the
    corner speed: check's t_s is the hand integration's at T_avail(w), not the closed
    form's at T_max, and the JSON says how the phase was decided."""
    t_s, w_top, _, _ = dct_inertia(kmh, a)
    d = gearsym.check("dct", "2:1", speed_kmh=kmh, accel=a).to_dict()
    assert VEH.T_max * w_top > VEH.P_max  # beyond the torque-limited region
    assert d["feasible"] is (t_s is not None and w_top <= VEH.w_max)
    if t_s is not None:
        assert d["sync_time_s"] == pytest.approx(t_s, rel=1e-6)
        assert d["sync_time_s"] > d["sync_time_closed_form_s"]  # P_max/w < T_max
    assert d["inertia_phase"].endswith("integrated")
    assert "premise_failed" not in d


def test_dct_issue_cell_synchronises_in_1_54_s():
    t_s, _, _, _ = dct_inertia(35.0, 1.1)
    assert t_s == pytest.approx(1.54, abs=0.005)


# ------------------------------------------------------------------ coupled models
def coupled_law(dm, w_out0, a_out, T_o):
    """The largest admissible motor torque on the direct model: T_avail(w), lowered to the
    torque that zeroes the off-going torque where T_avail makes it deliver power; None
    where that would need more torque than T_avail (no admissible torque)."""
    def T_A(t, w, T):
        return dm.open_B(w, w_out0 + a_out * t, a_out, T, T_o)[1]

    def law(t, w):
        top = t_avail(w)
        if element_power(dm, T_A(t, w, top), w, w_out0 + a_out * t) <= 1e-9:
            return top
        lo, hi = T_A(t, w, 0.0), T_A(t, w, 1.0)
        zero = -lo / (hi - lo)  # T_A is affine in T_m
        return zero if zero < top else None
    return law, T_A


def coupled_inertia(dm, kmh: float, a: float, shape=None, horizon: float = HORIZON):
    """The inertia phase on the direct model under the largest admissible torque (times
    ``shape(t)`` in [0, 1], never above it). Returns (t_s or None, highest speed, whether
    the off-going element only brakes along)."""
    v0 = kmh * KMH
    w_out0, a_out, T_o = dm.F * v0 / VEH.r_w, dm.F * a / VEH.r_w, wheel_load(v0, a)
    law, T_A = coupled_law(dm, w_out0, a_out, T_o)
    bad = []

    def torque(t, w):
        if w < dm.r_A * (w_out0 + a_out * t):  # fallen behind gear A: the phase has failed
            return t_avail(w)
        T = law(t, w)
        if T is None:
            bad.append(t)
            return t_avail(w)
        return T if shape is None else shape(t) * T

    def rhs(t, y):
        dw = dm.open_B(y[0], w_out0 + a_out * t, a_out, torque(t, y[0]), T_o)[0]
        if a < 0 and y[0] >= VEH.w_max * (1 - 1e-6):  # held below n_max
            dw = min(dw, 0.0)
        return [dw]

    def sync(t, y):
        return y[0] - dm.r_B * (w_out0 + a_out * t)
    def behind(t, y):  # the input falls below gear-A speed: it never reaches gear B
        return y[0] - dm.r_A * (w_out0 + a_out * t) + 1e-9
    sync.terminal, sync.direction = True, 1
    behind.terminal, behind.direction = True, -1
    sol = solve_ivp(rhs, (0.0, horizon), [dm.r_A * w_out0], events=[sync, behind],
                    rtol=1e-10, atol=1e-9, max_step=0.02, dense_output=True)
    t_s = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    end = t_s if t_s is not None else sol.t[-1]
    w = sol.sol(np.linspace(0.0, end, 201))[0]
    return t_s, float(np.max(w)), not bad


COUPLED = [("dbt", "2:1"), (str(DOCS / "simpson.toml"), "3:1"),
           (str(DOCS / "ravigneaux.toml"), "3:2")]


@pytest.mark.parametrize(("arch", "shift"), COUPLED, ids=["dbt", "simpson-3:1", "rav-3:2"])
def test_coupled_downshift_cells_against_the_direct_model(arch, shift):
    """Cells of the map (accel and demand) where the motor leaves the torque-limited region
    or the held torque binds: verdict and t_s against the direct model's integration."""
    dm = direct(arch, shift)
    checked = beyond = 0
    for axis, rng in (("accel", "0:3:7"), ("dtd", "10:100:7")):
        m = gearsym.map(arch, shift, speed_kmh="5:120:7", boundary=False, **{axis: rng})
        assert not np.isnan(m.feasible[m["binding"] != "premise"]).any()
        for i, kmh in enumerate(m.speed_kmh):
            for j in range(len(m.values)):
                if m["theorem"][i, j] != "3" or m["binding"][i, j] in (
                        "demand over 100 %",) or dm.r_A * kmh * KMH * dm.F / VEH.r_w > VEH.w_max:
                    continue
                a = float(m["accel_mps2"][i, j])
                t_s, w_top, brakes = coupled_inertia(dm, float(kmh), a)
                assert brakes, (kmh, a)
                # where the held law (B1 open) fails on the dbt, the vertex law (B1 braking
                # early) decides: tests/test_theorem3_early_on_coming.py
                early = arch == "dbt" and (t_s is None or w_top > VEH.w_max)
                if early:
                    assert not np.isnan(m.feasible[i, j]), (kmh, a)
                    continue
                if t_s is None:
                    assert m.feasible[i, j] == 0.0, (kmh, a)
                    checked += 1
                    continue
                if _near(t_s, HORIZON) or (a >= 0 and _near(w_top, VEH.w_max)):
                    continue
                assert m.feasible[i, j] == float(w_top <= VEH.w_max), (kmh, a, t_s, w_top)
                assert m["sync_time_s"][i, j] == pytest.approx(t_s, rel=1e-5), (kmh, a)
                beyond += VEH.T_max * w_top > VEH.P_max
                checked += 1
    assert checked > 15 and beyond > 3, (checked, beyond)


@pytest.mark.parametrize(("arch", "shift", "kmh", "a"),
                         [("dct", "2:1", 35.0, 1.1), ("dct", "2:1", 25.0, 1.3)])
def test_no_smaller_torque_synchronises_earlier(arch, shift, kmh, a):
    """Necessity, sampled: constant fractions of the admissible torque never reach gear-B
    speed before the verdict's t_s (the comparison argument of docs/theorem3.md), and where
    the verdict says never, none reaches it."""
    d = gearsym.check(arch, shift, speed_kmh=kmh, accel=a).to_dict()
    assert d["theorem"] == "3" and d["feasible"] is not None
    t_ref = d["sync_time_s"]
    horizon = 2.0 * t_ref if t_ref is not None else 10.0
    for frac in (0.99, 0.95, 0.85):
        t_s = dct_inertia(kmh, a, lambda t, f=frac: f, horizon)[0]
        assert t_s is None or (t_ref is not None and t_s >= t_ref * (1 - 1e-6)), frac


# ------------------------------------------------------------------ light demand
@pytest.mark.parametrize("kmh", [23.0, 47.0, 53.0, 59.0])
def test_zero_demand_is_a_braking_shift_whatever_the_rounding(kmh):
    """At exactly 0 % the motor torque's sign flips with rounding (53 km/h was braking
    feasible, 47 and 59 no verdict); the off-going clutch torque of Eq:dct2 does not: it
    is <= 0 (the output feeds the input), so the braking shift decides, everywhere."""
    d = gearsym.check("dct", "2:1", speed_kmh=kmh, dtd=0.0).to_dict()
    a = d["scenario"]["accel_mps2"]
    assert dct_inertia(kmh, a, horizon=1e-3)[3] < 0
    assert d["theorem"] == "regen" and d["feasible"] is not None
    tiny = gearsym.check("dct", "2:1", speed_kmh=kmh, dtd=1e-6).to_dict()
    assert tiny["theorem"] == "regen" and tiny["feasible"] == d["feasible"]


# ------------------------------------------------------------------ the count
MAPPED = ["dct", "dct-owc", "dbt", "dbt-owc", str(DOCS / "simpson.toml"),
          str(DOCS / "ravigneaux.toml")]


@pytest.mark.parametrize("arch", MAPPED, ids=[a.rsplit("/", 1)[-1] for a in MAPPED])
def test_no_forward_shift_cell_without_a_verdict(arch):
    """Issue 15.4's goal: over 5-120 km/h with --accel -2:3 and --dtd 0:100 no cell of a
    forward shift is left without a verdict (before: 29.7 % of the dct's 2:1 cells), but
    Theorem 2's cells where no transfer is proved best (docs/theorem2.md), left to the oracle;
    the dbt's 2:1 cells where an early on-coming brake torque may synchronise are decided by
    Theorem 3's vertex law (docs/theorem3.md)."""
    for axis, rng in (("accel", "-2:3:11"), ("dtd", "0:100:11")):
        maps = gearsym.map(arch, "all", speed_kmh="5:120:9", boundary=False, figures=False,
                           **{axis: rng})
        for name, m in maps.items():
            if "R" in name.split(":"):
                continue  # forward <-> reverse: refused (issue 15, the lead's item)
            # where an early on-coming torque may help the vertex law decides (dbt 2:1)
            held = (m["binding"] == "premise") & (m["theorem"] == "3")
            assert not held.any(), (arch, name, axis)
            # Theorem 2 where its best transfer is not proved (docs/theorem2.md)
            unproved = (m["binding"] == "premise") & (m["theorem"] == "2")
            assert not np.isnan(m.feasible[~(held | unproved)]).any(), (arch, name, axis)


def test_a_failed_premise_is_named_in_the_json():
    """Where a sign condition of the proof fails the JSON names it (premise_failed): the
    dct 2:1 with the motor's input gain C1 reversed, so that d(w_in')/dT_m = C1/I_in < 0
    with the on-coming clutch open."""
    s = setup("dct", "2:1", 30.0, accel=0.5)
    sh = dataclasses.replace(s.shift, consts={**s.shift.consts, "C1": -1.0})
    v = theorem3.theorem3(sh, s.scenario, s.motor)
    assert v.feasible is None
    assert v.values["premise_failed"] == "motor_drives_input_B_open"
