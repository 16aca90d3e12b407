"""The braking upshift (issue 16 item 1, docs/certify.md): its verdict judges gear B at the
shift's end, when the vehicle has slowed, and its witness (both elements slipping in the
inertia phase) certifies in the forward hybrid simulation.

Independent of gearsym's numeric code: the dct by hand from the paper's Eq:dct1-Eq:dct2 (gear
2 stuck, T_1 = 0: the motor torque it needs, with the damping c_m and c_o that helps the
motor brake, less so as the vehicle slows) and Definition 1's T_o (Eq:forces, held at its
start value, Eq:tpoutt), the motor limit min(T_max, P_max / w) from the vehicle file; the
dbt by the optimal-control oracle (its own formulation, docs/certify.md); the C runtime
against ``check``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_certify import VEH, judge, wheel_load

import gearsym
from gearsym.generated import dct

P = dct.PARAMETERS  # the dct's own parameters (the paper's table): I_m, I_out, c_m, c_o, i1, i2
#: s, the braking upshift's inertia phase and torque phase (docs/certify.md's witness table)
T_END = 0.25 + 0.2
KMH = 30.0


def motor_in_gear(i: float, v0: float, a: float, t: float) -> float:
    """The motor torque the dct stuck in the gear of ratio ``i`` needs at time ``t`` of a
    no-jerk shift from ``v0`` (m/s) at ``a`` (m/s^2): Eq:dct2 gives the clutch torque, Eq:dct1
    the motor's (w_m = i w_out, the other clutch open)."""
    r_w = VEH["r_w"]
    w_out, dw_out = (v0 + a * t) / r_w, a / r_w
    T_i = (P["I_out"] * dw_out + P["c_o"] * w_out + wheel_load(a, v0)) / i
    return P["I_m"] * i * dw_out + P["c_m"] * i * w_out + T_i


def avail(w: float) -> float:
    return min(VEH["T_max"], VEH["P_max"] / w) if w > 0 else VEH["T_max"]


def gear2_margin(a: float, t: float, v0: float = KMH / 3.6) -> float:
    w = P["i2"] * (v0 + a * t) / VEH["r_w"]
    return avail(w) - abs(motor_in_gear(P["i2"], v0, a, t))


def gear2_limit(t: float) -> float:
    """The strongest deceleration at 30 km/h at which gear 2 is within the motor's limit at
    time ``t`` of the shift (bisection)."""
    lo, hi = -6.0, -0.5  # gear 2 over its limit, within it
    assert gear2_margin(lo, t) < 0 < gear2_margin(hi, t)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gear2_margin(mid, t) < 0 else (lo, mid)
    return hi


def braking_where_gear2_runs_out() -> tuple[float, float]:
    """Two decelerations at 30 km/h: gear 2 within the motor limit at the start and at the
    shift's end (inside), and within at the start but over it at the end (outside)."""
    start, end = gear2_limit(0.0), gear2_limit(T_END)
    assert start < end  # the slower end needs more braking torque: the band between
    outside, inside = 0.5 * (start + end), end + 0.5 * (end - start)
    assert gear2_margin(outside, 0.0) > 0 > gear2_margin(outside, T_END)
    assert gear2_margin(inside, T_END) > 0
    w1 = P["i1"] * KMH / 3.6 / VEH["r_w"]  # gear 1 brakes within its limit at the start
    assert abs(motor_in_gear(P["i1"], KMH / 3.6, outside, 0.0)) < avail(w1)
    return inside, outside


def test_gear_B_is_judged_at_the_shift_end():
    """The dct's braking upshift where gear 2 carries the demand at the start speed but not
    at the slower end of the shift: not feasible (the verdict judged gear B at the start
    speed before); just inside, feasible, and the witness certifies."""
    inside, outside = braking_where_gear2_runs_out()
    v = gearsym.check("dct", "up", speed_kmh=KMH, accel=outside)
    assert v.theorem == "regen" and v.feasible is False, v.reason
    assert "shift's end" in v.reason
    v = gearsym.check("dct", "up", speed_kmh=KMH, accel=inside)
    assert v.feasible is True, v.reason
    assert v.values["shift_end_s"] == pytest.approx(T_END)
    assert judge("dct", "1:2", KMH, "accel", inside) == []


def test_the_map_agrees_with_check_at_the_gear_B_end():
    inside, outside = braking_where_gear2_runs_out()
    m = gearsym.map("dct", "1:2", speed_kmh=f"{KMH}:{KMH}:1", accel=[outside, inside],
                    boundary=False, figures=False)
    assert list(m.feasible[0]) == [0.0, 1.0]


def test_the_oracle_finds_no_shift_where_gear_B_runs_out():
    """dbt 1:2, 35 km/h, DTD -55 %: gear B carries the demand at the start speed (449.5 of
    450 N m) but not 0.3 s later; the oracle, with its own formulation, finds no shift; the
    verdict says not feasible."""
    pytest.importorskip("casadi")
    v = gearsym.check("dbt", "up", speed_kmh=35.0, dtd=-55.0, method="ocp")
    assert v.values["theorem_feasible"] is False and v.feasible is False


@pytest.mark.parametrize("kmh,dtd", [(40.0, -40.0), (70.0, -80.0)])
def test_the_dbt_witness_slips_both_brakes(kmh, dtd):
    """In the dbt (C5 != 0) the off-going brake's torque follows the motor's: the on-coming
    brake slips too in the inertia phase, carrying torque of its slip's sign, and the witness
    certifies (docs/certify.md, known failure 6 before)."""
    v = gearsym.check("dbt", "up", speed_kmh=kmh, dtd=dtd)
    smp = {k: np.array(x) for k, x in v.witness["samples"].items()}
    inertia = smp["phase"] == "inertia"
    assert np.max(np.abs(smp["T_B_Nm"][inertia])) > 10.0
    assert np.all(smp["T_B_Nm"][inertia] * np.sign(smp["slip_B_rad_s"][inertia]) >= -1e-6)
    assert np.all(smp["T_A_Nm"][inertia] * np.sign(smp["slip_A_rad_s"][inertia]) >= -1e-6)
    assert judge("dbt", "1:2", kmh, "dtd", dtd) == []


# ------------------------------------------------------------------ the C runtime
def test_the_c_verdict_judges_gear_B_at_the_end(tmp_path):
    """gearsym_shift_verdict on the dct's braking upshift either side of gear 2's limit at
    the shift's end, as check."""
    from _c_harness import CC, compile_harness, run_harness
    from test_c_boundary import MODULES, VEHICLE, harness_source

    if CC is None:
        pytest.skip("no C compiler (cc/gcc) on this machine")
    from gearsym.numeric.setup import setup

    inside, outside = braking_where_gear2_runs_out()
    s = setup("dct", "1:2", KMH, accel=inside)
    mod = MODULES["dct"]
    m, veh = s.motor, s.vehicle
    head = [mod.PARAMETERS[k] for k in mod.PARAMETERS]
    # theorem 1's code: the C decides the braking cells by the braking shift whatever it says
    req = ["dct", list(mod.SHIFTS).index("1:2"), *head, m.P_max, m.T_max, m.w_max,
           *(getattr(veh, k) for k in VEHICLE), 1, 0, 0.2, math.inf]
    harness = compile_harness(harness_source(), tmp_path)
    got = run_harness(harness, [["S", *req, KMH / 3.6, a, 0.0] for a in (outside, inside)])
    assert [int(rc) for (rc,) in got] == [0, 1]


def test_a_one_way_off_going_element_never_lets_go(tmp_path):
    """A random topology (tests/topogen.py, seed 0) whose 1:2 upshift leaves a one-way
    clutch that carries a positive torque while the motor brakes (its slip gain k_A < 0): as
    the input falls to gear-2 speed its slip turns the way it locks (Eq:torqueOWC), so the
    verdict is not feasible (it said feasible, and the witness slipped the one-way clutch
    with torque); the oracle finds no shift either."""
    pytest.importorskip("casadi")
    from topogen import generate

    path = tmp_path / "random0.toml"
    path.write_text(generate(0).text)
    v = gearsym.check(str(path), "1:2", speed_kmh=10.0, dtd=-50.0)
    assert v.theorem == "regen" and v.feasible is False and "one-way" in v.reason
    m = gearsym.map(str(path), "1:2", speed_kmh="10:30:2", dtd="-50:-20:2", boundary=False,
                    figures=False)
    assert np.all(m.feasible == 0.0)
    assert gearsym.check(str(path), "1:2", speed_kmh=10.0, dtd=-50.0,
                         method="ocp").feasible is False
