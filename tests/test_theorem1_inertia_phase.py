"""Theorem 1 once took its inertia phase as instantaneous (check.shift_end judged gear B at
t_tr): does gear B still carry the demand at the end of the fastest real one? (issue 16;
docs/theorem1.md, "Gear B after the inertia phase".)

No shipped topology shows the difference (every Theorem 1 map measured keeps the same
verdicts), so the shift here is the dbt-owc with a damped ring, a file in tmp_path: the ring
stands still in gear 1 and at the end of the torque phase, and spins in gear 2, so gear 2
needs more motor torque than the torque phase does, more as the vehicle speeds up.

The reference is the four-body dbt typed in (tests/_dbt_model.py's bodies and Lagrange
reduction, the ring's damping torque -c_r w_r added here). At the end of the torque phase
(t_tr, Eq:Pttr) the one-way ring brake carries nothing and the input turns at gear-1 speed;
then the ring brake freewheels, the sun brake B2 slips forwards (its torque from the output
equation given the motor torque, Definition 1's trajectory) and the motor torque moves at
most at dTdt_max / |dT_B2/dT_m|: down from the torque phase's end value, then up, back to
gear 2's torque exactly when the input reaches gear-2 speed (the fastest such profile,
integrated by scipy, its dip found by brentq). At its end, gear 2's margin T_avail - T_m.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest
from _dbt_model import GEAR_1, GEAR_2, I_F, I_r, J, M, P_max, T_max, c_m, c_o, load, speeds
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import gearsym
from gearsym.numeric.setup import setup

C_R = 0.3  # N m s/rad, the ring's damping
KMH = 70.0
SHORT = 0.258  # m/s^2: gear 2 carries at t_tr, not after the inertia phase
LONG = 0.2  # m/s^2: gear 2 carries after it too
T_TR = 0.2

#: the shipped dbt-owc, its ring damped
DBT_OWC = (resources.files("gearsym.builtin") / "dbt-owc.toml").read_text(encoding="utf-8")
RING, DAMPED = 'ring   = { inertia = "I_r" }', 'ring   = { inertia = "I_r", damping = "c_r" }'
TOPOLOGY = DBT_OWC.replace(RING, DAMPED).replace("c_o = 0.04", f"c_o = 0.04\nc_r = {C_R}") \
    .replace('name = "dbt-owc"', 'name = "dbt-owc-damped-ring"')


@pytest.fixture(scope="module")
def topology(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("thm1") / "dbt-owc-damped-ring.toml"
    path.write_text(TOPOLOGY)
    return str(path)


def accels(w_m, w_o, T_m, T_ring, T_sun, T_o) -> np.ndarray:
    """(w_m', w_out') of the four bodies, the ring damped."""
    w_r, _ = speeds(w_m, w_o)
    tau = np.array([T_m - c_m * w_m, -c_o * w_o - T_o / I_F, T_ring - C_R * w_r, T_sun])
    return np.linalg.solve(M, J.T @ tau)


def solve_torques(w_m, w_o, T_o, target, free: tuple[str, str], fixed: dict) -> dict:
    """The two torques ``free`` that give (w_m', w_out') = ``target`` (both affine)."""
    base = {"T_m": 0.0, "T_ring": 0.0, "T_sun": 0.0, **fixed}
    f0 = accels(w_m, w_o, T_o=T_o, **base)
    A = np.column_stack([accels(w_m, w_o, T_o=T_o, **{**base, k: 1.0}) - f0 for k in free])
    x = np.linalg.solve(A, np.asarray(target, float) - f0)
    return dict(zip(free, x))


def _avail(w: float) -> float:
    return T_max if w <= 0 else min(T_max, P_max / w)


def inertia_phase(a: float) -> dict:
    """Theorem 1's end of the torque phase, and the fastest inertia phase after it."""
    w_o0, a_o, T_o = load(KMH, a)

    def w_o(t):
        return w_o0 + a_o * t

    def sun(w, t, T_m):  # B2's torque keeping the output on its trajectory, B1 open
        base = accels(w, w_o(t), T_m, 0.0, 0.0, T_o)[1]
        unit = accels(w, w_o(t), T_m, 0.0, 1.0, T_o)[1] - base
        return (a_o - base) / unit

    def gear_2(t):  # the rigid gear 2 on Definition 1's trajectory
        return solve_torques(GEAR_2 * w_o(t), w_o(t), T_o, (GEAR_2 * a_o, a_o),
                             ("T_m", "T_sun"), {})["T_m"]

    w1 = GEAR_1 * w_o(T_TR)
    end = solve_torques(w1, w_o(T_TR), T_o, (GEAR_1 * a_o, a_o), ("T_m", "T_sun"), {})
    T1 = end["T_m"]  # the torque phase's end: ring brake torque 0, gear-1 speed
    rate = 20000.0 / abs(sun(w1, T_TR, 1.0) - sun(w1, T_TR, 0.0))

    def profile(ts):
        def T_m(t, w):
            down = T1 - rate * (min(t, ts) - T_TR)
            T = down if t <= ts else down + rate * (t - ts)
            return max(T, -_avail(w))

        def rhs(t, y):
            T = T_m(t, y[0])
            return [accels(y[0], w_o(t), T, 0.0, sun(y[0], t, T), T_o)[0]]

        def back(t, y):  # the torque is back at gear 2's: the lock-up
            return T_m(t, y[0]) - gear_2(t) if t > ts else -1.0
        back.terminal, back.direction = True, 1
        sol = solve_ivp(rhs, (T_TR, T_TR + 2.0), [w1], events=[back], rtol=1e-10, atol=1e-9,
                        max_step=2e-3)
        return sol

    def residual(ts):
        sol = profile(ts)
        return sol.y[0, -1] - GEAR_2 * w_o(sol.t[-1])

    ts = brentq(residual, T_TR + 0.02, T_TR + 0.5, xtol=1e-9)
    sol = profile(ts)
    t_end = float(sol.t[-1])
    T_sun = [sun(w, t, max(T1 - rate * (min(t, ts) - T_TR) + rate * max(t - ts, 0.0),
                           -_avail(w))) for t, w in zip(sol.t, sol.y[0])]
    return {"T_m1": T1, "P_m1": w1 * T1, "t_end": t_end,
            "above_gear_1": float(np.max(sol.y[0] - GEAR_1 * w_o(sol.t))), "T_sun_max": max(T_sun),
            "margin_ttr": _avail(GEAR_2 * w_o(T_TR)) - gear_2(T_TR),
            "margin_end": _avail(GEAR_2 * w_o(t_end)) - gear_2(t_end)}


def test_gear_2_runs_out_after_the_rate_limited_inertia_phase(topology):
    """The typed-in model: Theorem 1's own criterion holds with room (power at the torque
    phase's end well within P_max), gear 2 carries at t_tr and no longer at the end of the
    fastest inertia phase; the ring brake stays open (the input below gear-1 speed) and the
    sun brake's torque keeps its friction sign (<= 0) along it. gearsym's check and map: the
    phase's duration, and the verdict 'gear B cannot carry the demand'."""
    r = inertia_phase(SHORT)
    assert r["P_m1"] < 0.8 * P_max and r["T_m1"] < 0.5 * T_max
    assert r["margin_ttr"] > 0.2 and r["margin_end"] < -0.1
    assert r["above_gear_1"] <= 1e-9
    assert r["T_sun_max"] <= 1e-9
    v = gearsym.check(topology, "1:2", speed_kmh=KMH, accel=SHORT)
    assert v.theorem == "1" and v.feasible is False
    assert v.values["inertia_duration_s"] == pytest.approx(r["t_end"] - T_TR, rel=1e-4)
    assert v.values["gear_B"]["motor_torque_required_Nm"] > T_max
    m = gearsym.map(topology, "1:2", speed_kmh=[KMH], accel=[SHORT, LONG], boundary=False)
    assert m.feasible.tolist() == [[0.0, 1.0]]
    assert m["binding"][0, 0] == "gear B cannot carry the demand"
    assert m["inertia_duration_s"][0, 0] == pytest.approx(v.values["inertia_duration_s"],
                                                          rel=1e-9)


def test_gear_2_carries_after_the_phase_and_the_witness_certifies(topology):
    """A little less acceleration: gear 2 keeps its margin after the fastest phase in the
    typed-in model, check says feasible with the same duration, and the witness replays."""
    r = inertia_phase(LONG)
    assert r["margin_end"] > 10.0
    v = gearsym.check(topology, "1:2", speed_kmh=KMH, accel=LONG, certify=True)
    assert v.feasible is True
    assert v.values["inertia_duration_s"] == pytest.approx(r["t_end"] - T_TR, rel=1e-4)
    assert v.values["gear_B"]["shift_end_s"] == pytest.approx(r["t_end"], rel=1e-4)
    assert v.values["certified"] is True


def test_setup_reads_the_damped_ring(topology):
    """The file is the shift the model types in: the ring damped, ratios 5/3 and 5/6."""
    assert TOPOLOGY.count(DAMPED) == 1 and TOPOLOGY.count(f"c_r = {C_R}") == 1
    s = setup(topology, "1:2", KMH, accel=SHORT)
    assert s.shift.off_one_way and s.shift.upshift
    assert s.shift.consts["r_A"] == pytest.approx(GEAR_1)
    assert s.shift.consts["r_B"] == pytest.approx(GEAR_2)


def test_the_boundary_is_where_gear_2_runs_out_after_the_phase(topology):
    """gearsym.boundary at 70 km/h: the largest feasible acceleration is where the typed-in
    model's gear 2 runs out at the end of the fastest inertia phase (feasible side, within
    tol), below the root of gear 2 at t_tr (the old closed form) by more than tol."""
    tol = 1e-4
    b = gearsym.boundary(topology, "1:2", speed_kmh=[KMH], accel=(-2.5, 3.0, 12), tol=tol)
    x = float(b["accel_max_mps2"][0])
    inside, outside = inertia_phase(x), inertia_phase(x + tol)
    assert -1e-3 <= inside["margin_end"] and outside["margin_end"] < 0
    # gear 2's margin at t_tr is affine in the acceleration: its root by the secant
    slope = (outside["margin_ttr"] - inside["margin_ttr"]) / tol
    assert x + tol < x - inside["margin_ttr"] / slope


def test_no_verdict_where_a_lower_motor_torque_does_not_slow_the_input():
    """The dbt-owc with a heavy ring (I_r = 0.3): with the ring brake open and the sun brake
    keeping the output on its path, the typed-in bodies' input accelerates as the motor
    torque falls (d w_m'/d T_m < 0, past the singular I_r = 2/15), so no rate-limited dip
    brings it down to gear-2 speed: Theorem 1's torque phase is within the motor's power,
    and check and map give no verdict (premise rate_limited_inertia_phase_exists)."""
    heavy_ring = 0.3
    heavy = M + (heavy_ring - I_r) * np.outer(J[2], J[2])  # the ring's row of J

    def acc(T_m, T_sun):
        return np.linalg.solve(heavy, J.T @ np.array([T_m, 0.0, 0.0, T_sun]))
    sun_per_motor = -acc(1.0, 0.0)[1] / acc(0.0, 1.0)[1]  # w_out' unchanged
    assert (acc(1.0, 0.0) + sun_per_motor * acc(0.0, 1.0))[0] < 0
    v = gearsym.check("dbt-owc", "1:2", speed_kmh=40.0, accel=1.0, params={"I_r": heavy_ring})
    assert v.values["required_power_W"] < v.values["power_limit_W"]
    assert v.feasible is None
    assert v.values["premise_failed"] == "rate_limited_inertia_phase_exists"
    m = gearsym.map("dbt-owc", "1:2", speed_kmh=[40.0], accel=[1.0], params={"I_r": heavy_ring},
                    boundary=False)
    assert np.isnan(m.feasible[0, 0]) and m["binding"][0, 0] == "premise"
