"""Issue 15.6: braking downshifts judged at the right speed and in the right phase order.

The reference here is written in the test: the reduced model of the topology as SymPy's
analysis gives it, M q' = -D q + [T_m, -T_o/F] + B [T_A, T_B] (``test_theorems_numeric.
Direct``, not the C-form), integrated by SciPy. A friction element's torque dissipates: its
generalised force B[:, e] T_e does no positive work, T_e (B[:, e] . q) <= 0 while it slips.
On that model the test builds both phase orders of a braking downshift A -> B:

* inertia phase first (Theorem 3's order): the input rises above gear-A speed with B open,
  so A slips upwards, and must carry the torque the output needs; on every braking cell it
  would do positive work (T_A0 B[0, 0] > 0): impossible, checked cell by cell;
* torque phase first: at gear-A speed T_A ramps to 0 in t_tr while B, slipping, takes the
  braking torque (motor torque solved from the model at every sample); then the input is
  driven up with the largest motor torque within min(T_max, P_max/w) that keeps B
  dissipating (integrated with events at gear-B speed and at the motor speed limit); where
  it reaches the speed limit first it waits there (the hold torque solved from the model)
  until gear-B speed has come down; then gear B at the shift's end.

gearsym's verdict, sync time and sync speed are compared with that construction on whole
(coarse) maps of every built-in braking downshift and of two docs/topologies files, on
both axes; the motor speed along every feasible construction is at most n_max; no braking
cell is without a verdict.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _c_harness import CC, run_harness
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from test_c_boundary import Case, harness  # noqa: F401 (harness is a fixture)
from test_motor_quadrants import hand_limit, hand_motor_torque
from test_theorems_numeric import DOCS, KMH, MOTOR, T_TR, VEH, direct, module, wheel_load

from gearsym.numeric import check as dispatch
from gearsym.numeric.adapters import scenario, shift_of
from gearsym.numeric.envelope import decode as decode_field
from gearsym.numeric.envelope import grid_verdicts

SHIFTS = [("dct", "2:1"), ("dbt", "2:1"), ("dct-owc", "2:1"), ("dbt-owc", "2:1"),
          (str(DOCS / "simpson.toml"), "3:1"), (str(DOCS / "zf8hp.toml"), "4:3")]
SPEEDS = np.linspace(10.0, 120.0, 8)  # km/h
ACCELS = np.linspace(-2.0, -0.2, 7)  # m/s^2
DTDS = np.linspace(-100.0, -10.0, 7)  # %
SAMPLES = 41
HORIZON = 60.0  # s: a synchronisation later than this is "never" (gearsym's definition)


def _dissipates(T, slip) -> bool:
    return T * slip <= 1e-9 * (1 + abs(T))


def _at_gear(dm, col: int, w_out, dw_out, T_o, T_other):
    """Element ``1 - col`` carrying ``T_other``, the input at gear-``col`` speed: the motor
    torque and element ``col``'s torque that keep q on its trajectory (2 x 2 from the model)."""
    r = dm.ratio(col)
    q, qd = np.array([r * w_out, w_out]), np.array([r * dw_out, dw_out])
    A = np.array([[1.0, dm.B[0, col]], [0.0, dm.B[1, col]]])
    b = dm.M @ qd + dm.D @ q + np.array([0.0, T_o / dm.F]) - dm.B[:, 1 - col] * T_other
    T_m, T_e = np.linalg.solve(A, b)
    return float(T_m), float(T_e)


def _hold_torque(dm, w_in, w_out, dw_out, T_o):
    """A released (T_A = 0), B slipping, the input held at w_in (w_in' = 0): (T_m, T_B)."""
    q, qd = np.array([w_in, w_out]), np.array([0.0, dw_out])
    A = np.array([[1.0, dm.B[0, 1]], [0.0, dm.B[1, 1]]])
    b = dm.M @ qd + dm.D @ q + np.array([0.0, T_o / dm.F])
    T_m, T_B = np.linalg.solve(A, b)
    return float(T_m), float(T_B)


def construction(dm, w_out0: float, a_out: float, T_o: float, t_tr: float = T_TR,
                 dTdt_max: float = VEH.dTdt_max) -> dict:
    """The torque-phase-first construction of a braking downshift on the direct model; the
    first limit it breaks (``fail``, None where it completes), ``t_s``, ``w_sync``, and the
    largest motor speed along it."""
    r_A, r_B, w_max = dm.r_A, dm.r_B, MOTOR.w_max
    out = {"fail": None, "t_s": math.nan, "w_sync": math.nan, "w_top": 0.0, "later": False}

    def w_out(t):
        return w_out0 + a_out * t

    def slip_B(w_in, t):
        return float(dm.B[:, 1] @ np.array([w_in, w_out(t)]))

    T_m0, T_A0 = _at_gear(dm, 0, w_out0, a_out, T_o, 0.0)
    if _dissipates(T_A0, dm.B[0, 0]):  # A slipping upwards could carry it: not braking
        out["fail"] = "inertia first"
        return out
    # torque phase at gear-A speed
    T_B1 = 0.0
    for t in np.linspace(0.0, t_tr, SAMPLES):
        T_A = T_A0 * (1 - t / t_tr)
        T_m, T_B = _solve_with_A(dm, w_out(t), a_out, T_o, T_A)
        w = r_A * w_out(t)
        out["w_top"] = max(out["w_top"], w)
        if w > w_max:
            out["fail"] = "speed"
            return out
        if abs(T_m) > MOTOR.T_avail(w) * (1 + 1e-9):
            out["fail"] = "torque"
            return out
        if t > 0 and not _dissipates(T_B, slip_B(w, t)):
            out["fail"] = "drives"
            return out
        T_B1 = T_B
    if max(abs(T_A0), abs(T_B1)) / t_tr > dTdt_max:
        out["fail"] = "rate"
        return out

    # inertia phase: T_A = 0; the model's w_in' and T_B are affine in (w_in, w_out, T_m):
    # their offsets and gains from four solves of the model
    base = np.array(dm.transfer(0.0, 0.0, a_out, 0.0, T_o, 0.0))
    gains = [np.array(dm.transfer(*x, a_out, 0.0 if i < 2 else 1.0, T_o, 0.0)) - base
             for i, x in enumerate(((1.0, 0.0), (0.0, 1.0), (0.0, 0.0)))]

    def model(w_in, t, T_m):  # (w_in', T_B)
        return base + gains[0] * w_in + gains[1] * w_out(t) + gains[2] * T_m

    def motor(t, w_in):
        avail = MOTOR.T_avail(w_in)
        s = slip_B(w_in, t)
        b0, b1 = model(w_in, t, 0.0)[1], gains[2][1]
        hi, lo = avail, -avail
        if s * b1 < 0:  # raising T_m makes B dissipate more: bounded below
            lo = max(lo, -b0 / b1)
        elif s * b1 > 0:
            hi = min(hi, -b0 / b1)
        return hi, hi >= lo - 1e-9 * (1 + abs(b0))

    def rhs(t, y):
        return [model(y[0], t, motor(t, y[0])[0])[0]]

    def sync(t, y):
        return y[0] - r_B * w_out(t)

    def cap(t, y):
        return y[0] - w_max

    sync.terminal = cap.terminal = True
    sync.direction = cap.direction = 1
    stop = -w_out0 / a_out if a_out < 0 else HORIZON
    sol = solve_ivp(rhs, (t_tr, min(HORIZON, stop)), [r_A * w_out(t_tr)], method="DOP853",
                    events=[sync, cap], rtol=1e-12, atol=1e-10, dense_output=True)
    t_sync = sol.t_events[0][0] if len(sol.t_events[0]) else math.inf
    t_cap = sol.t_events[1][0] if len(sol.t_events[1]) else math.inf
    t_end = min(t_sync, t_cap)
    if not math.isfinite(t_end):
        out["fail"] = "never"
        return out
    for k, t in enumerate(np.linspace(t_tr, t_end, 201)):
        w = float(sol.sol(t)[0])
        out["w_top"] = max(out["w_top"], w)
        if k < 200 and not motor(t, w)[1]:  # at t_end B's slip is 0 (or w_in is at w_max)
            out["fail"] = "drives"
            return out
    t_s = t_sync
    if t_cap < t_sync:  # wait at the speed limit until gear-B speed comes down to it
        if not a_out < 0:
            out["fail"] = "speed"
            return out
        t_s = (w_max / r_B - w_out0) / a_out
        out["w_top"] = max(out["w_top"], w_max)
        for t in np.linspace(t_cap, t_s, SAMPLES):
            T_m, T_B = _hold_torque(dm, w_max, w_out(t), a_out, T_o)
            if abs(T_m) > MOTOR.T_avail(w_max) * (1 + 1e-9):
                out["fail"] = "hold torque"
                return out
            if not _dissipates(T_B, slip_B(w_max, t)):
                out["fail"] = "drives"
                return out
    if t_s > HORIZON:  # gearsym's horizon (Theorem 3's too): no synchronisation after it
        out["fail"] = "never"
        return out
    out["t_s"], out["w_sync"] = t_s, r_B * w_out(t_s)

    def gear_B_slack(w_o):  # the motor's slack in gear B at output speed w_o
        return MOTOR.T_avail(r_B * w_o) - abs(_at_gear(dm, 1, w_o, a_out, T_o, 0.0)[0])

    if gear_B_slack(w_out(t_s)) >= -1e-9 * MOTOR.T_max:
        return out
    # a later end at a lower speed: the motor driven up to w* and waiting there until gear-B
    # speed comes down to it, w* where gear B reaches its limit (a root of its slack)
    lo = r_A * w_out(t_tr) / r_B
    if not (a_out < 0 and gear_B_slack(lo) >= 0):
        out["fail"] = "gear B torque"
        return out
    w_o = brentq(gear_B_slack, lo, w_out(t_s), xtol=1e-13, rtol=1e-15)
    w_star, t_star = r_B * w_o, (w_o - w_out0) / a_out
    t_reach = brentq(lambda t: float(sol.sol(t)[0]) - w_star, t_tr, t_end, xtol=1e-13)
    for t in np.linspace(t_reach, t_star, SAMPLES):
        T_m, T_B = _hold_torque(dm, w_star, w_out(t), a_out, T_o)
        if abs(T_m) > MOTOR.T_avail(w_star) * (1 + 1e-9) or not _dissipates(
                T_B, slip_B(w_star, t)):
            out["fail"] = "gear B torque"
            return out
    if t_star > HORIZON:
        out["fail"] = "never"
        return out
    out["t_s"], out["w_sync"], out["later"] = t_star, w_star, True
    return out


def _solve_with_A(dm, w_out, dw_out, T_o, T_A):
    """The torque phase: A locked carrying T_A (its torque as the ramp sets it), the input at
    gear-A speed, B slipping: (T_m, T_B) from the model."""
    r = dm.ratio(0)
    q, qd = np.array([r * w_out, w_out]), np.array([r * dw_out, dw_out])
    A = np.array([[1.0, dm.B[0, 1]], [0.0, dm.B[1, 1]]])
    b = dm.M @ qd + dm.D @ q + np.array([0.0, T_o / dm.F]) - dm.B[:, 0] * T_A
    T_m, T_B = np.linalg.solve(A, b)
    return float(T_m), float(T_B)


def _one_way_blocks(sh, T_A0: float, T_B: float) -> bool:
    return (sh.off_one_way and T_A0 < 0) or (sh.on_one_way and T_B < 0)


# ------------------------------------------------------------------ the issue's cell
def test_the_issue_cell_is_feasible_and_synchronises_where_the_model_does():
    """dct 2:1 at 77.5 km/h and -1.6 m/s^2: gear 1 is over speed at the start speed (861 >
    837.8 rad/s) but not when the motor synchronises, the truck having slowed."""
    mod = module("dct")
    sh = shift_of(mod, "2:1", dict(mod.PARAMETERS))
    sc = scenario(sh, VEH, MOTOR, 77.5 * KMH, -1.6)
    assert sh.consts["r_B"] * sc.w_out0 > MOTOR.w_max  # the old verdict's reason
    v = dispatch.check(sh, sc, MOTOR)
    assert v.theorem == "regen" and v.feasible is True, v.reason
    ref = construction(direct("dct", "2:1"), sc.w_out0, sc.a_out, wheel_load(77.5 * KMH, -1.6))
    assert ref["fail"] is None
    assert v.values["sync_time_s"] == pytest.approx(ref["t_s"], rel=1e-6)
    assert v.values["sync_speed_rad_s"] == pytest.approx(ref["w_sync"], rel=1e-7)
    assert ref["w_sync"] < MOTOR.w_max and ref["w_top"] <= MOTOR.w_max
    # gear 1 at the shift's end by the hand formula (test_motor_quadrants, Eq:dct1-2)
    end = v.values["motor_limits"][1]
    kmh_end = 77.5 - 1.6 / KMH * ref["t_s"]
    assert end["motor_torque_required_Nm"] == pytest.approx(
        hand_motor_torque(12.0, kmh_end, -1.6, load_kmh=77.5), rel=1e-9)
    assert end["motor_torque_available_Nm"] == pytest.approx(hand_limit(12.0, kmh_end))
    # --max-sync-time applies, as for Theorem 3
    slow = dispatch.check(sh, sc, MOTOR, max_sync_time=0.5 * ref["t_s"])
    assert slow.feasible is False and "longer than" in slow.reason


# ------------------------------------------------------------------ whole maps
def _map(arch: str, shift: str, axis: str):
    mod = module(arch)
    sh = shift_of(mod, shift, dict(mod.PARAMETERS))
    values = ACCELS if axis == "accel_mps2" else DTDS
    g = grid_verdicts(sh, VEH, MOTOR, SPEEDS, values, axis, t_tr=T_TR)
    return sh, values, g


@pytest.mark.parametrize("axis", ["accel_mps2", "dtd_percent"])
@pytest.mark.parametrize(("arch", "shift"), SHIFTS,
                         ids=[f"{a.rsplit('/', 1)[-1]}-{s}" for a, s in SHIFTS])
def test_braking_cells_match_the_construction(arch, shift, axis):
    sh, values, g = _map(arch, shift, axis)
    dm = direct(arch, shift)
    theorem = decode_field("theorem", g["theorem"])
    braking = theorem == "regen"
    assert braking.sum() > len(SPEEDS)  # the map has braking cells to judge
    assert not np.isnan(g["feasible"][braking]).any()  # every braking cell has a verdict
    seen = {"feasible": 0, "infeasible": 0}
    for i, j in zip(*np.nonzero(braking)):
        kw = {"accel": values[j]} if axis == "accel_mps2" else {"dtd": values[j] / 100}
        sc = scenario(sh, VEH, MOTOR, SPEEDS[i] * KMH, **kw)
        T_o = wheel_load(SPEEDS[i] * KMH, sc.a)
        assert T_o == pytest.approx(sc.T_o, rel=1e-9)
        got = bool(g["feasible"][i, j] == 1.0)
        w_A = dm.r_A * sc.w_out0
        T_m0, T_A0 = _at_gear(dm, 0, sc.w_out0, sc.a_out, T_o, 0.0)
        _, T_Bstart = _at_gear(dm, 1, sc.w_out0, sc.a_out, T_o, 0.0)
        blocked = (w_A > MOTOR.w_max or abs(T_m0) > MOTOR.T_avail(w_A) * (1 + 1e-9)
                   or _one_way_blocks(sh, T_A0, T_Bstart))
        if blocked:
            assert not got, (SPEEDS[i], values[j])
            seen["infeasible"] += 1
            continue
        ref = construction(dm, sc.w_out0, sc.a_out, T_o)
        assert ref["fail"] != "inertia first"  # braking: only the torque phase comes first
        assert got is (ref["fail"] is None), (SPEEDS[i], values[j], ref)
        seen["feasible" if got else "infeasible"] += 1
        if got:
            assert g["sync_time_s"][i, j] == pytest.approx(ref["t_s"], rel=1e-6, abs=1e-9)
            assert ref["w_top"] <= MOTOR.w_max * (1 + 1e-12)
            v = dispatch.check(sh, sc, MOTOR, T_TR, VEH.dTdt_max)
            assert v.feasible is True and v.values["sync_speed_rad_s"] <= MOTOR.w_max * (
                1 + 1e-12)
    assert seen["feasible"] or sh.off_one_way or sh.on_one_way


@pytest.mark.parametrize(("arch", "shift"), SHIFTS[:2])
def test_the_inertia_phase_cannot_come_first_when_braking(arch, shift):
    """Theorem 3's order, integrated: B open, the motor at T_max, the input leaves gear-A
    speed, and the torque A must carry (the model's open_B) opposes its slip from the start:
    A would do positive work."""
    dm = direct(arch, shift)
    for kmh, a in ((30.0, -1.0), (77.5, -1.6), (100.0, -0.5)):
        v, w_out0, a_out = kmh * KMH, kmh * KMH * dm.F / VEH.r_w, a * dm.F / VEH.r_w
        T_o = wheel_load(v, a)
        for dt in (1e-4, 1e-2):
            def rhs(t, y, w_out0=w_out0, a_out=a_out, T_o=T_o):
                return [dm.open_B(y[0], w_out0 + a_out * t, a_out, MOTOR.T_max, T_o)[0]]

            sol = solve_ivp(rhs, (0.0, dt), [dm.r_A * w_out0], rtol=1e-12, atol=1e-10)
            w_in, t = float(sol.y[0, -1]), float(sol.t[-1])
            T_A = dm.open_B(w_in, w_out0 + a_out * t, a_out, MOTOR.T_max, T_o)[1]
            slip = float(dm.B[:, 0] @ np.array([w_in, w_out0 + a_out * t]))
            assert slip != 0 and not _dissipates(T_A, slip), (kmh, a, dt, T_A, slip)


def test_waiting_at_the_speed_limit_and_the_sync_time_limit():
    """dbt 2:1 at 100 km/h, -1.0 m/s^2: the motor reaches 8000 rpm long before gear-1 speed
    comes down to it, waits there, and synchronises when the vehicle has slowed to
    w_max / r_B (a closed form of Definition 1's w_out(t))."""
    mod = module("dbt")
    sh = shift_of(mod, "2:1", dict(mod.PARAMETERS))
    sc = scenario(sh, VEH, MOTOR, 100 * KMH, -1.0)
    v = dispatch.check(sh, sc, MOTOR)
    assert v.feasible is True, v.reason
    dm = direct("dbt", "2:1")
    t_h = (MOTOR.w_max / dm.r_B - sc.w_out0) / sc.a_out
    assert v.values["sync_time_s"] == pytest.approx(t_h, rel=1e-12)
    ref = construction(dm, sc.w_out0, sc.a_out, wheel_load(100 * KMH, -1.0))
    assert ref["fail"] is None and ref["t_s"] == pytest.approx(t_h, rel=1e-12)
    assert v.values["speed_limit_reached_s"] < t_h
    assert dispatch.check(sh, sc, MOTOR, max_sync_time=2.0).feasible is False
    g = grid_verdicts(sh, VEH, MOTOR, np.array([100.0]), np.array([-1.0]), "accel_mps2",
                      max_sync_time=2.0)
    assert decode_field("binding", g["binding"])[0, 0] == "sync time"
    assert g["margin"][0, 0] == pytest.approx(2.0 - t_h)


def test_a_low_clutch_rate_limit_binds_the_torque_phase():
    """The torque phase hands |T_A0| over in t_tr: with dTdt_max below |T_A0| / t_tr the
    construction (and check) fail on the rate."""
    mod = module("dct")
    sh = shift_of(mod, "2:1", dict(mod.PARAMETERS))
    sc = scenario(sh, VEH, MOTOR, 45 * KMH, -1.0)
    rate = abs(sc.T_A0) / T_TR
    ok = dispatch.check(sh, sc, MOTOR, T_TR, 1.01 * rate)
    bad = dispatch.check(sh, sc, MOTOR, T_TR, 0.99 * rate)
    assert ok.feasible is True and bad.feasible is False, (ok.reason, bad.reason)
    assert ok.values["clutch_torque_rate_Nm_s"] == pytest.approx(rate, rel=1e-12)
    ref = construction(direct("dct", "2:1"), sc.w_out0, sc.a_out, wheel_load(45 * KMH, -1.0),
                       dTdt_max=0.99 * rate)
    assert ref["fail"] == "rate"


def test_a_later_end_where_gear_B_is_over_its_power_limit_at_the_earliest():
    """dbt 2:1 at 79.07 km/h and -100 % demand: at the earliest synchronisation gear 1 needs
    more than P_max allows; the truck slowing, a later end at a lower speed is within it (the
    construction's root of gear 1's slack, brentq)."""
    mod = module("dbt")
    sh = shift_of(mod, "2:1", dict(mod.PARAMETERS))
    kmh = 5 + 115 * 38 / 59  # a cell of the 5:120:60 map
    sc = scenario(sh, VEH, MOTOR, kmh * KMH, dtd=-1.0)
    ref = construction(direct("dbt", "2:1"), sc.w_out0, sc.a_out, sc.T_o)
    assert ref["fail"] is None and ref["later"], ref
    v = dispatch.check(sh, sc, MOTOR)
    assert v.feasible is True, v.reason
    # gearsym's limit has a relative slack of 1e-9 (as check's 100 % demand): 1e-6 here
    assert v.values["sync_time_s"] == pytest.approx(ref["t_s"], rel=1e-6)
    assert v.values["motor_waits_at_rad_s"] == pytest.approx(ref["w_sync"], rel=1e-6)
    end = v.values["motor_limits"][1]
    assert abs(end["motor_torque_required_Nm"]) == pytest.approx(
        end["motor_torque_available_Nm"], rel=1e-8)  # at the limit: the earliest such end


# ------------------------------------------------------------------ the C runtime
@pytest.mark.skipif(CC is None, reason="no C compiler (cc/gcc) on this machine")
@pytest.mark.parametrize("max_sync", [math.inf, 1.0, 0.45])
@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_the_c_verdict_is_the_maps_on_braking_cells(harness, arch, max_sync):  # noqa: F811
    """gearsym_shift_verdict (gearsym_boundary.c, the same construction in C) against the
    map's braking cells, with and without a sync-time limit, and the dbt's later-end cell."""
    case = Case(arch, "2:1", {})
    mod = module(arch)
    sh = shift_of(mod, "2:1", dict(mod.PARAMETERS))
    mst = None if math.isinf(max_sync) else max_sync
    g = grid_verdicts(sh, VEH, MOTOR, SPEEDS, ACCELS, "accel_mps2", t_tr=T_TR,
                      max_sync_time=mst)
    cells = [(k, a, g["feasible"][i, j] == 1.0) for i, k in enumerate(SPEEDS)
             for j, a in enumerate(ACCELS)]
    kmh = 5 + 115 * 38 / 59
    later = scenario(sh, VEH, MOTOR, kmh * KMH, dtd=-1.0)
    v = dispatch.check(sh, later, MOTOR, T_TR, VEH.dTdt_max, mst)
    cells.append((kmh, later.a, v.feasible is True))

    def request(k, a):
        r = case.request("S", k * KMH, a, 0.0)
        r[-4] = max_sync  # the harness's max_sync_time
        return r

    got = run_harness(harness, [request(k, a) for k, a, _ in cells])
    assert [int(x[0]) == 1 for x in got] == [bool(w) for _, _, w in cells]
    assert any(w for *_, w in cells) and not all(w for *_, w in cells)
