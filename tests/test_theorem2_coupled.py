"""Theorem 2 in a coupled model (the dbt with ring and sun inertia, C5 != 0): the speed phase
keeps the off-going brake's law (Eq:T1) and ends where its torque falls to zero.

The model here is the paper's own, written afresh: the four bodies of Eq:DBTEOM1-Eq:DBTEOM4
(ring, input with motor and carrier 1, output with carrier 2, sun) and the kinematics
Eq:DBTc1-Eq:DBTc2, solved at every instant as one linear system (no reduction to C1-C8), the
parameters read from the built-in topology and vehicle files. In the speed phase the sun brake
is open (T_2 = 0), the output follows its no-jerk trajectory (Definition 1) and the motor
torque ramps from its gear-1 value so that the ring brake's torque falls at exactly dTdt_max,
up to the motor limit. The ring slips backwards (w_r < 0) as the motor speeds up, so its
brake's friction torque must keep T_1 >= 0 (Eq:T1: it opposes the slip).
"""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
import tomllib
from scipy.integrate import solve_ivp

import gearsym
from gearsym.numeric.check import check
from gearsym.numeric.setup import setup

VEH = tomllib.loads((resources.files("gearsym") / "vehicles" / "paper.toml").read_text())
DBT = tomllib.loads((resources.files("gearsym") / "builtin" / "dbt.toml").read_text())
P = DBT["parameters"]
B1, B2 = P["beta1"], P["beta2"]  # ring/sun tooth ratios; sun radius 1, ring radius beta
W_MAX = VEH["n_max"] * 2 * math.pi / 60


def solve(w_m: float, w_out: float, a_out: float, T_m: float, T_o: float) -> tuple[float, float]:
    """(T_1, w_m'') of the speed phase (T_2 = 0, the output at a_out): Eq:DBTEOM1-4 with the
    time derivatives of Eq:DBTc1-2. Unknowns: a_r, a_m, a_s, F_1, F_2, T_1."""
    c_m, c_o, I_F = P["c_m"], P["c_o"], P["I_F"]
    A = np.zeros((6, 6))
    rhs = np.zeros(6)
    # ring: I_r a_r - T_1 + N_r1 F_1 + N_r2 F_2 = 0
    A[0] = [P["I_r"], 0, 0, B1, B2, -1]
    # input: I_m a_m - (N_r1 + N_s1) F_1 = -c_m w_m + T_m
    A[1] = [0, P["I_m"], 0, -(B1 + 1), 0, 0]
    rhs[1] = -c_m * w_m + T_m
    # output: -(N_r2 + N_s2) F_2 = -I_out a_out - c_o w_out - T_o / I_F
    A[2] = [0, 0, 0, 0, -(B2 + 1), 0]
    rhs[2] = -P["I_out"] * a_out - c_o * w_out - T_o / I_F
    # sun: I_s a_s + N_s1 F_1 + N_s2 F_2 = T_2 = 0
    A[3] = [0, 0, P["I_s"], 1, 1, 0]
    # kinematics: a_s + beta1 a_r = (1 + beta1) a_m; a_s + beta2 a_r = (1 + beta2) a_out
    A[4] = [B1, -(1 + B1), 1, 0, 0, 0]
    A[5] = [B2, 0, 1, 0, 0, 0]
    rhs[5] = (1 + B2) * a_out
    x = np.linalg.solve(A, rhs)
    return float(x[5]), float(x[1])


def scenario(kmh: float, a: float):
    """Definition 1's output trajectory and load (Eq:forces, level road), by hand."""
    v = kmh / 3.6
    T_o = VEH["m"] * VEH["r_w"] * a + VEH["r_w"] * (
        VEH["m"] * VEH["g"] * VEH["C_r"] + 0.5 * VEH["rho"] * VEH["C_d"] * VEH["A_f"] * v**2)
    return v / VEH["r_w"] * P["I_F"], a / VEH["r_w"] * P["I_F"], T_o


def gear1_motor_torque(w_out0, a_out, T_o) -> float:
    """The motor torque in gear 1 (ring stuck: its acceleration 0), from the same bodies."""
    r1 = (1 + B2) / (1 + B1)  # Eq:DBTc1-2 with w_r = 0
    # T_1 is the ring's reaction; the motor torque that gives w_m'' = r1 a_out with it:
    # solve() is linear in T_m, so two evaluations find it
    f = [solve(r1 * w_out0, w_out0, a_out, T, T_o)[1] - r1 * a_out for T in (0.0, 100.0)]
    return -f[0] * 100.0 / (f[1] - f[0])


def speed_phase(kmh: float, a: float, ramped: bool = True, t_end: float = 0.05):
    """The speed phase of the independent model: arrays t, Delta_M, T_1, and the release
    time (T_1 = 0) or None."""
    w_out0, a_out, T_o = scenario(kmh, a)
    r1 = (1 + B2) / (1 + B1)
    T_m0 = gear1_motor_torque(w_out0, a_out, T_o)
    T_10 = solve(r1 * w_out0, w_out0, a_out, T_m0, T_o)[0]

    def T_m(t, w):
        avail = min(VEH["T_max"], VEH["P_max"] / w)
        if not ramped:
            return avail
        # the motor torque that gives T_1 = T_10 - dTdt_max t (T_1 is affine in T_m)
        lo, hi = (solve(w, w_out0 + a_out * t, a_out, T, T_o)[0] for T in (0.0, 100.0))
        return min((T_10 - VEH["dTdt_max"] * t - lo) * 100.0 / (hi - lo), avail)

    def state(t, w):
        return solve(w, w_out0 + a_out * t, a_out, T_m(t, w), T_o)

    def release(t, y):
        return state(t, y[0])[0]

    release.terminal, release.direction = True, -1
    sol = solve_ivp(lambda t, y: [state(t, y[0])[1]], (0.0, t_end), [r1 * w_out0],
                    events=[release], rtol=1e-10, atol=1e-10, max_step=1e-4, dense_output=True)
    t = np.linspace(0.0, sol.t[-1], 400)
    w = sol.sol(t)[0]
    T_1 = np.array([state(ti, wi)[0] for ti, wi in zip(t, w)])
    delta = w - r1 * (w_out0 + a_out * t)
    t_rel = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    return t, delta, T_1, t_rel


#: (km/h, m/s^2): low demands, where the motor's ramp drives T_1 to zero before the limit
RELEASED = [(20.0, 0.3), (70.0, -0.19)]


@pytest.mark.parametrize("kmh,a", RELEASED)
def test_the_speed_phase_ends_where_the_off_going_brake_releases(kmh, a):
    t, delta, T_1, t_rel = speed_phase(kmh, a)
    assert t_rel is not None and np.all(T_1[:-1] > 0) and np.all(delta >= -1e-9)
    s = setup("dbt", "1:2", kmh, accel=a)
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.theorem == "2" and v.feasible, v.reason
    assert v.values["speed_phase_end"] == "released"
    assert t_rel == pytest.approx(T_1[0] / VEH["dTdt_max"], rel=1e-6)  # before the limit
    assert v.values["speed_phase_s"] == pytest.approx(t_rel, rel=1e-6)
    assert v.values["delta_m_max_rad_s"] == pytest.approx(delta[-1], rel=1e-3, abs=1e-6)
    # the map's batched speed phase (theorem2_batch) ends there too
    m = gearsym.map("dbt", "1:2", speed_kmh=f"{kmh}:{kmh}:1", accel=f"{a}:{a}:1",
                    boundary=False, figures=False)
    assert m.feasible[0, 0] == 1.0
    assert m.fields["delta_m_max_rad_s"][0, 0] == pytest.approx(delta[-1], rel=1e-3, abs=1e-6)


@pytest.mark.parametrize("kmh,a", RELEASED)
def test_a_speed_phase_at_the_motor_limit_would_reverse_the_brake(kmh, a):
    """The premise the verdict had: the motor torque at its limit with the sun brake open
    needs T_1 against the slip (the ring turns backwards, T_1 < 0), where gear 1's is > 0."""
    w_out0, a_out, T_o = scenario(kmh, a)
    r1 = (1 + B2) / (1 + B1)
    avail = min(VEH["T_max"], VEH["P_max"] / (r1 * w_out0))
    T_m0 = gear1_motor_torque(w_out0, a_out, T_o)
    assert solve(r1 * w_out0, w_out0, a_out, avail, T_o)[0] < 0 < solve(
        r1 * w_out0, w_out0, a_out, T_m0, T_o)[0]


def test_a_speed_phase_that_keeps_the_brake_torque_reaches_the_limit():
    """dbt 1:2, 70 km/h, 0.5 m/s^2: T_1 stays > 0 up to the motor limit, no release."""
    kmh, a = 70.0, 0.5
    _, _, T_1, t_rel = speed_phase(kmh, a, t_end=0.01)
    assert t_rel is None and np.all(T_1 > 0)
    s = setup("dbt", "1:2", kmh, accel=a)
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.feasible and v.values["speed_phase_end"] == "speed limit"
