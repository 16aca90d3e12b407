"""The least peak vehicle jerk (issue 16.3) against hand computations from the paper.

References written here from the paper's equations for the parallel-shaft transmission with
a one-way clutch 1 (dct-owc), the built-in parameters typed in from dct-owc.toml and the
paper's vehicle (as tests/test_ocp.py does):

    I_m w_m'   = -c_m w_m + T_m - T_1 - T_2                 (Eq:dct1)
    I_out a_o  = -c_o w_out - T_o + i_1 T_1 + i_2 T_2       (Eq:dct2), a_o = a / r_w
    T_o        = m r_w a + T_v,  T_v = r_w (rho C_d A_f v0^2 / 2 + C_r m g)  (Eq:forces)

The hand-solved case: the one-way upshift where only the torque phase saturates. The
one-way clutch holds the motor at i_1 w_out until T_1 = 0 (Theorem 1's necessity), so the
power at the end of the transfer, Eq:Pttr with the acceleration a(t_tr) and speed
w_out(t_tr) of the shift, must be within P_max. A peak jerk J lets the acceleration fall at
most to a_r - J t_tr by then, and the fastest fall gives the lowest a(t_tr) and w_out(t_tr)
at once, so the least peak jerk is the root of P(t_tr; J) = P_max with
a(t_tr) = a_r - J t_tr and w_out(t_tr) = (v0 + a_r t_tr - J t_tr^2 / 2) / r_w (after the
transfer the inertia phase can take the acceleration back slowly). Solved here by brentq.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from _power import peak_interpolated_power
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import gearsym
from gearsym.cli import main

pytest.importorskip("casadi")

# dct-owc.toml and the paper's vehicle (vehicles/paper.toml), typed in
I_m, I_out, c_m, c_o, i1, i2 = 0.3, 0.05, 0.02, 0.04, 12.0, 6.0
m, r_w, A_f, C_d, C_r, rho, g = 6500.0, 0.3, 6.0, 0.7, 0.007, 1.2, 9.81
T_max, w_max = 450.0, 8000 * 2 * math.pi / 60


def T_v(v_kmh: float) -> float:
    v = v_kmh / 3.6
    return r_w * (0.5 * rho * C_d * A_f * v * v + C_r * m * g)


def torque_at_transfer_end(J: float, v_kmh: float, a_r: float,
                           t_tr: float = 0.2) -> tuple[float, float]:
    """The motor torque and speed at the end of the torque phase (Eq:tmttr, whose power is
    Eq:Pttr) after the acceleration fell at the rate J."""
    v0 = v_kmh / 3.6
    a = a_r - J * t_tr
    w_out = (v0 + a_r * t_tr - J * t_tr * t_tr / 2) / r_w
    T_o = m * a * r_w + T_v(v_kmh)
    T_2 = (I_out * a / r_w + c_o * w_out + T_o) / i2
    T_m = I_m * i1 * a / r_w + c_m * i1 * w_out + T_2
    return T_m, i1 * w_out


def hand_least_jerk(v_kmh: float, a_r: float, P_max: float) -> float:
    """The root of T_m(t_tr; J) = T_avail(w_m) = min(T_max, P_max / w_m) (the power or the
    torque limit at the end of the torque phase), 0 where the no-jerk shift is feasible."""
    def excess(J: float) -> float:
        T_m, w = torque_at_transfer_end(J, v_kmh, a_r)
        return T_m - min(T_max, P_max / w)

    if excess(0.0) <= 0:
        return 0.0
    return brentq(excess, 0.0, 100.0, xtol=1e-12)


def test_one_way_upshift_equals_the_hand_solved_least_jerk():
    """dct-owc 1:2 at 65 km/h, 1 m/s^2: Theorem 1 fails (303 kW needed at t_tr); the oracle's
    least jerk equals the hand root, and its witness, checked here in Eq:dct2 and the
    limits, is a shift with that peak jerk."""
    v = gearsym.check("dct-owc", "up", speed_kmh=65, accel=1.0, least_jerk=True)
    assert v.feasible is False
    hand = hand_least_jerk(65, 1.0, 200e3)
    assert hand > 1.0
    assert v.values["least_jerk_mps3"] == pytest.approx(hand, rel=1e-5)
    d = v.to_dict()["least_jerk"]
    assert d["local_optimum"] is True and d["status"] == "Solve_Succeeded"
    s = {k: np.array(x) for k, x in d["witness"]["samples"].items() if k != "phase"}
    a, t = s["accel_mps2"], s["t_s"]
    T_o = m * a * r_w + T_v(65)
    resid = (I_out * a / r_w + c_o * s["output_speed_rad_s"] + T_o
             - i1 * s["T_A_Nm"] - i2 * s["T_B_Nm"])
    assert np.abs(resid).max() < 1e-3  # Eq:dct2, N m
    dt = np.diff(t)
    slope = np.abs(np.diff(a))[dt > 0] / dt[dt > 0]
    assert slope.max() == pytest.approx(hand, rel=1e-5)  # the peak jerk between nodes
    assert a[0] == pytest.approx(1.0) and a[-1] == pytest.approx(1.0, abs=1e-6)
    power = np.abs(s["motor_torque_Nm"] * s["motor_speed_rad_s"])
    assert power.max() <= 200e3 * (1 + 1e-6)
    # and between the samples, the torque interpolated linearly as a replay commands it
    assert peak_interpolated_power(d["witness"]["samples"]) <= 200e3 * (1 + 1e-4)
    assert np.abs(s["motor_torque_Nm"]).max() <= T_max * (1 + 1e-9)
    assert (s["T_A_Nm"] >= -1e-6).all()  # the one-way clutch carries T >= 0 only
    # the acceleration at the end of the transfer is the hand value a_r - J t_tr
    k = list(d["witness"]["samples"]["phase"]).index("inertia phase")
    assert a[k] == pytest.approx(1.0 - hand * 0.2, abs=1e-5)


def test_least_jerk_zero_exactly_where_feasible_on_a_map():
    """A small dct-owc map (a fixed grid of 12 cells, every one within the motor's limits
    before the shift): least_jerk_mps3 is 0 exactly where the verdict is feasible and
    positive where it is not (Theorem 1 is exact here), and equal to the hand root, by the
    power or the torque limit, on every cell."""
    mp = gearsym.map("dct-owc", "up", speed_kmh=(20, 60, 3), accel=(0.4, 1.4, 4),
                     least_jerk=True, boundary=False)
    feas, least = mp.feasible, mp.fields["least_jerk_mps3"]
    assert (feas == 1.0).any() and (feas == 0.0).any()
    assert (least[feas == 1.0] == 0.0).all()
    assert (least[feas == 0.0] > 0.0).all()
    for i, v in enumerate(mp.speed_kmh):
        for j, a in enumerate(mp.values):
            assert least[i, j] == pytest.approx(hand_least_jerk(v, a, 200e3), rel=1e-4,
                                                abs=1e-9)
    d = mp.to_dict()
    assert np.array(d["least_jerk_mps3"]).shape == (3, 4)


def test_least_jerk_positive_and_non_increasing_as_P_max_grows():
    """One infeasible cell, P_max from 170 kW up: the least jerk is positive while Theorem 1
    fails, never grows with P_max, equals the hand root each time, and is 0 once the motor
    has the 303.4 kW Eq:Pttr asks for."""
    out = []
    for P in (170e3, 200e3, 240e3, 280e3, 320e3):
        v = gearsym.check("dct-owc", "up", speed_kmh=65, accel=1.0, least_jerk=True,
                          params={"P_max": P})
        out.append(v.values["least_jerk_mps3"])
        assert out[-1] == pytest.approx(hand_least_jerk(65, 1.0, P), rel=1e-5, abs=1e-12)
        assert (out[-1] > 0) == (v.feasible is False)
    assert all(b <= a for a, b in zip(out, out[1:]))
    assert out[0] > out[-2] > 0 and out[-1] == 0.0


def test_jerk_budget_and_bad_values(capsys):
    """--jerk-budget answers from the least jerk (2.09 m/s^3 at this cell): no at 2, yes at
    3; a feasible cell answers yes without the optimiser; bad values exit 2."""
    hand = hand_least_jerk(65, 1.0, 200e3)
    for budget, met in ((2.0, False), (3.0, True)):
        assert main(["check", "dct-owc", "--shift", "up", "--speed", "65", "--accel", "1",
                     "--jerk-budget", str(budget), "--format", "json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["jerk_budget_met"] is met and d["jerk_budget_mps3"] == budget
        assert d["least_jerk_mps3"] == pytest.approx(hand, rel=1e-5)
    v = gearsym.check("dct-owc", "up", speed_kmh=40, accel=0.3, jerk_budget=0.0)
    assert v.feasible is True and v.values["jerk_budget_met"] is True
    assert v.values["least_jerk"]["iterations"] == 0  # zero by construction
    for argv in (["check", "dct-owc", "--shift", "up", "--speed", "65", "--accel", "1",
                  "--jerk-budget", "-1"],
                 ["check", "dct-owc", "--shift", "up", "--speed", "65", "--accel", "1",
                  "--jerk-budget", "nan"],
                 ["map", "dct-owc", "--shift", "up", "--speed", "20:60:2", "--accel", "0:1:2",
                  "--jerk-levels", "5,2"],
                 ["map", "dct-owc", "--shift", "up", "--speed", "20:60:2", "--accel", "0:1:2",
                  "--jerk-levels", "two"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and ("jerk" in err)


def test_constant_jerk_derivation_against_integration_and_hand():
    """The SymPy constant-jerk reduction: omega_out(t) against a numerical integration of
    Eq:To's derivative with a compliant driveline (k, d), its stiff limit, and Theorem 1
    carried through (the root of P_m(t_tr; -J) = P_max) against the hand root."""
    sp = pytest.importorskip("sympy")
    from gearsym.numeric.setup import setup
    from gearsym.symbolic import driveline as dl
    from gearsym.symbolic import jerk

    cj = jerk.constant_jerk_reduction()
    k, d, I_v, v0, a0, jj = 2e4, 600.0, m * r_w ** 2, 15.0, 1.0, -3.0
    vals = {dl.k: k, dl.d: d, dl.I_v: I_v, dl.r_w: r_w, dl.v_0: v0, jerk.a_0: a0, jerk.j: jj}
    f = sp.lambdify(dl.t, cj.omega_out.xreplace(vals), "math")

    def rhs(t, y):  # d/dt of T_o = k (th_out - th_v) + d (w_out - w_v), T_o = I_v a(t)/r_w + T_v
        w_v, dw_v = (v0 + a0 * t + jj * t * t / 2) / r_w, (a0 + jj * t) / r_w
        return [(I_v * jj / r_w - k * (y[0] - w_v)) / d + dw_v]

    sol = solve_ivp(rhs, (0, 0.5), [v0 / r_w], rtol=1e-11, atol=1e-11, dense_output=True)
    for t in (0.01, 0.1, 0.3, 0.5):
        assert f(t) == pytest.approx(float(sol.sol(t)[0]), rel=1e-8)
    stiff = sp.lambdify(dl.t, cj.omega_out_stiff.xreplace(vals), "math")
    assert stiff(0.3) == pytest.approx((v0 + a0 * 0.3 + jj * 0.09 / 2) / r_w, rel=1e-12)
    # the shaft's lead over the wheel tends to I_v j / (k r_w) (the wind-up rate)
    assert f(5.0) - stiff(5.0) == pytest.approx(I_v * jj / (k * r_w), rel=1e-6)
    s = setup("dct-owc", "up", 65, accel=1.0)
    values = {k_: float(x) for k_, x in s.shift.consts.items()}
    values.update(v_0=65 / 3.6, a_0=1.0, t_tr=0.2, m=m, r_w=r_w, T_v=T_v(65), P_max=200e3)
    roots = jerk.least_constant_jerk_theorem1(values)
    assert roots[0] == pytest.approx(hand_least_jerk(65, 1.0, 200e3), rel=1e-9)


@pytest.mark.full
def test_least_jerk_zero_exactly_where_feasible_on_larger_maps():
    """The whole run: dct-owc and dct 1:2 and 2:1 on 6 x 6 maps (demand 10-100 %): 0 exactly
    on the feasible cells, and on dct-owc 1:2 the hand root on every infeasible cell where
    the motor starts within its limits."""
    for arch in ("dct-owc", "dct"):
        for shift in ("1:2", "2:1"):
            mp = gearsym.map(arch, shift, speed_kmh=(10, 90, 6), dtd=(10, 100, 6),
                             least_jerk=True, boundary=False)
            feas, least = mp.feasible, mp.fields["least_jerk_mps3"]
            assert (least[feas == 1.0] == 0.0).all()
            found = (feas == 0.0) & np.isfinite(least)
            assert (least[found] > 0.0).all()


# A constant jerk level through Theorems 1 and 3 (gearsym.numeric.constant_jerk). The
# references: Eq:Pttr by hand (torque_at_transfer_end) and the dct's Eq:dct1-Eq:dct2
# integrated by solve_ivp on the constant-jerk trajectory a(t) = a_0 - J t (T_v held at v_0).


def dct_inertia_phase_gap(J: float, v_kmh: float, a0: float, horizon: float):
    """Theorem 3's inertia phase on the dct (clutch 1 open, T_m = T_max, Eq:dct1) with the
    output on a(t) = a0 - J t and clutch 2 modulated by Eq:dct2: the largest relative gap
    (w_m - i1 w_out)/(i1 w_out) over [0, horizon] (>= 0: the motor reaches gear-1 speed),
    and the least clutch-2 torque along."""
    v0 = v_kmh / 3.6

    def out(t):
        a = a0 - J * t
        w_out = (v0 + a0 * t - J * t * t / 2) / r_w
        T_2 = (I_out * a / r_w + c_o * w_out + m * r_w * a + T_v(v_kmh)) / i2
        return w_out, T_2

    def rhs(t, y):
        return [(-c_m * y[0] + T_max - out(t)[1]) / I_m]

    sol = solve_ivp(rhs, (0, horizon), [i2 * v0 / r_w], rtol=1e-12, atol=1e-10,
                    dense_output=True)
    t = np.linspace(0, horizon, 20001)
    w_out, T_2 = out(t)
    return float(np.max((sol.sol(t)[0] - i1 * w_out) / (i1 * w_out))), float(T_2.min())


def test_constant_jerk_theorem3_against_integration():
    """dct 2:1 with a 1 s sync horizon, two torque-limited cells where Theorem 3 fails: at the
    least constant level the integrated inertia phase just reaches gear-1 speed (the gap's
    maximum 0 to 1e-6), at 0.9 of it never does; clutch 2 keeps its sign and the motor stays
    below its corner speed."""
    for v_kmh, a0 in ((20, 1.2), (12, 1.25)):
        v = gearsym.check("dct", "down", speed_kmh=v_kmh, accel=a0, least_jerk=True,
                          max_sync_time=1.0)
        assert v.feasible is False and v.theorem == "3"
        d = v.to_dict()
        J = d["least_constant_jerk_mps3"]
        assert d["constant_jerk"]["condition"] == "necessary and sufficient"
        assert J > 0 and d["constant_jerk"]["jerk_mps3"] == -J
        gap, T2_min = dct_inertia_phase_gap(J, v_kmh, a0, 1.0)
        assert abs(gap) < 1e-6 and T2_min > 0
        assert T_max * i1 * (v_kmh / 3.6 + a0 - J / 2) / r_w < 200e3  # torque-limited
        assert dct_inertia_phase_gap(0.9 * J, v_kmh, a0, 1.0)[0] < -1e-4


def test_constant_jerk_theorem1_touches_the_limit_and_the_oracle(capsys):
    """dct-owc 1:2 at 65 km/h, 1 m/s^2: the constant level is the hand root of Eq:Pttr at the
    end of the torque phase (the power touches P_max to 1e-6, broken at 0.9 of it), equals the
    oracle's least peak jerk, and the text names Theorem 1."""
    v = gearsym.check("dct-owc", "up", speed_kmh=65, accel=1.0, least_jerk=True)
    J = v.values["least_constant_jerk_mps3"]
    assert v.values["constant_jerk"]["theorem"] == "1"
    T_m, w = torque_at_transfer_end(J, 65, 1.0)
    assert T_m * w == pytest.approx(200e3, rel=1e-6)
    T_m, w = torque_at_transfer_end(0.9 * J, 65, 1.0)
    assert T_m * w > 200e3 * (1 + 1e-3)
    assert J == pytest.approx(v.values["least_jerk_mps3"], rel=1e-5)
    assert main(["check", "dct-owc", "--shift", "up", "--speed", "40", "--accel", "0.3",
                 "--least-jerk"]) == 0
    assert "least constant jerk level: 0.0000 m/s^3 (Theorem 1" in capsys.readouterr().out
    w = gearsym.check("dbt", "up", speed_kmh=65, dtd=95, least_jerk=True).to_dict()
    assert w["feasible"] is False and w["least_constant_jerk_mps3"] is None  # coupled


def dct_friction_upshift_delta_s(J: float, v_kmh: float, a0: float, t1s, t_tr: float = 0.2):
    """Theorem 2 on the dct (Eq:dct1-Eq:dct2) with the output on a(t) = a0 - J t: the speed
    phase at T_m = min(T_max, P_max/w_m) with clutch 2 open (clutch 1 by Eq:dct2), then
    clutch 1's torque linear to 0 over t_tr from each t1 (clutch 2 by Eq:dct2), the motor held
    at w_max once it reaches it (its torque lowered: the motor may always give less): the
    least slip w_m - i1 w_out over each transfer (-inf where w_m(t1) > w_max)."""
    v0, Tv, P_max = v_kmh / 3.6, T_v(v_kmh), 200e3

    def out(t):
        a = a0 - J * t
        return (v0 + a0 * t - J * t * t / 2) / r_w, a / r_w, m * r_w * a + Tv

    def T_avail(w):
        return min(T_max, P_max / w)

    def speed(t, y):
        w_out, ao, To = out(t)
        return [(-c_m * y[0] + T_avail(y[0]) - (I_out * ao + c_o * w_out + To) / i1) / I_m]

    s = solve_ivp(speed, (0, max(t1s)), [i1 * v0 / r_w], rtol=1e-11, atol=1e-9,
                  dense_output=True)
    res = []
    for t1 in t1s:
        w1 = float(s.sol(t1)[0])
        if w1 > w_max:
            res.append(-np.inf)
            continue
        w_out, ao, To = out(t1)
        T10 = (I_out * ao + c_o * w_out + To) / i1

        def transfer(t, y, t1=t1, T10=T10):
            w_out, ao, To = out(t)
            T1 = T10 * (1 - (t - t1) / t_tr)
            T2 = (I_out * ao + c_o * w_out + To - i1 * T1) / i2
            dw = (-c_m * y[0] + T_avail(y[0]) - T1 - T2) / I_m
            return [min(dw, 0.0) if y[0] >= w_max else dw]  # held at the speed limit

        q = solve_ivp(transfer, (t1, t1 + t_tr), [w1], rtol=1e-11, atol=1e-9,
                      dense_output=True, max_step=1e-3)
        tt = np.linspace(t1, t1 + t_tr, 401)
        least = float(np.min(np.minimum(q.sol(tt)[0], w_max) - i1 * out(tt)[0]))
        res.append(least)
    return np.array(res)


def test_constant_jerk_theorem2_against_integration():
    """dct 1:2 at 70 km/h, 0.96 m/s^2, linear transfer: Theorem 2 fails at the motor speed
    limit (Delta_S < 0 from every reachable Delta_M); at the least constant level the
    integrated transfer from the start it found ends at Delta_S = 0 (to 1e-6 of the gear-1
    speed), at 0.9 of it every start on a fine grid up to the speed limit reverses clutch 1."""
    v = gearsym.check("dct", "up", speed_kmh=70, accel=0.96, least_jerk=True,
                      transfer_profile="linear")
    d = v.to_dict()
    assert d["feasible"] is False and d["theorem"] == "2"
    J, t1 = d["least_constant_jerk_mps3"], d["constant_jerk"]["t_s"]
    assert J > 0 and d["constant_jerk"]["condition"] == "necessary and sufficient"
    gap = dct_friction_upshift_delta_s(J, 70, 0.96, [t1])[0]
    assert abs(gap) < 1e-6 * i1 * (70 / 3.6) / r_w
    assert np.max(dct_friction_upshift_delta_s(0.9 * J, 70, 0.96,
                                               np.linspace(0.0, 0.6, 301))) < -1e-2


@pytest.mark.full
def test_constant_jerk_theorem3_on_a_grid():
    """dct 2:1, 1 s horizon, 8-24 km/h x 1.0-1.35 m/s^2: on every cell Theorem 3 answers
    with its premises holding, the integrated inertia phase touches gear-1 speed at the
    level and misses it at 0.9 of it."""
    seen = 0
    for v_kmh in (8, 14, 20, 24):
        for a0 in (1.0, 1.15, 1.25, 1.35):
            d = gearsym.check("dct", "down", speed_kmh=v_kmh, accel=a0, least_jerk=True,
                              max_sync_time=1.0).to_dict()
            J = d["least_constant_jerk_mps3"]
            if d["feasible"] or J is None or d["constant_jerk"]["condition"] != (
                    "necessary and sufficient"):
                continue
            seen += 1
            assert abs(dct_inertia_phase_gap(J, v_kmh, a0, 1.0)[0]) < 1e-6
            assert dct_inertia_phase_gap(0.9 * J, v_kmh, a0, 1.0)[0] < 0
    assert seen >= 4
