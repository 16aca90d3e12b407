"""Tests of gearsym.driveline (paper section 2.1), each against an independent computation:
the paper's printed equations typed in here, hand formulas from the physics, or a numerical
integration of the three-body driveline with scipy."""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from gearsym.symbolic import driveline as dl
from gearsym.symbolic import model

R = {"real": True}
m, r_w, A_f, C_d, C_r, rho, g, alpha, v = sp.symbols("m r_w A_f C_d C_r rho g alpha v", **R)
I_m, I_out, I_v, c_m, c_o, k, d = sp.symbols("I_m I_out I_v c_m c_o k d", **R)
T_m, T_in, T_out, T_o, T_v = sp.symbols("T_m T_in T_out T_o T_v", **R)
a_r, v_0, t, omega_0 = sp.symbols("a_r v_0 t omega_0", **R)
th_m, th_out, th_v = (sp.Function(n, **R)(t) for n in ("theta_m", "theta_out", "theta_v"))
w_out = sp.Function("omega_out", **R)(t)


def D(f, n=1):
    return sp.diff(f, t, n)


def same(a: sp.Eq, b: sp.Eq) -> bool:
    """Two equations agree (as lhs - rhs, up to expansion)."""
    return sp.expand((a.lhs - a.rhs) - (b.lhs - b.rhs)) == 0


def names(expr: sp.Basic) -> set[str]:
    return {s.name for s in expr.free_symbols}


# Table 1 of the paper, plus the rho and g the paper leaves unstated.
TABLE1 = {"m": 6500.0, "r_w": 0.3, "A_f": 6.0, "C_d": 0.7, "C_r": 0.007,
          "I_out": 0.05, "c_o": 0.04, "k": 10_000.0, "d": 75.0}
RHO, G = 1.2, 9.81
V0 = 65 / 3.6


def hand_road_load(m, r_w, A_f, C_d, C_r, rho, g, alpha, v):
    """T_v = r_w (1/2 rho A_f C_d v^2 + m g C_r cos(alpha) + m g sin(alpha)), from the physics."""
    f_aero = 0.5 * rho * A_f * C_d * v * v
    f_tire = m * g * C_r * math.cos(alpha)
    f_slope = m * g * math.sin(alpha)
    return r_w * (f_aero + f_tire + f_slope)


# --- symbols ------------------------------------------------------------------------------

def test_symbols_are_the_projects():
    assert dl.T_o is model.T_o and dl.T_m is model.T_m and dl.t is model.t
    assert dl.T_o == T_o and dl.theta_out == th_out and dl.omega_out == w_out


# --- road load (Eq:forces) ----------------------------------------------------------------

def test_road_load_at_a_hand_computed_point():
    p = dict(m=6500, r_w=0.3, A_f=6, C_d=0.7, C_r=0.007, rho=1.2, g=9.81, alpha=0.0, v=65 / 3.6)
    expected = hand_road_load(**p)
    # By hand: 2.52 * 18.0556^2 = 821.53 N drag, 6500*9.81*0.007 = 446.36 N rolling.
    assert expected == pytest.approx(0.3 * (821.528 + 446.355), rel=1e-5)
    values = {sp.Symbol(name, **R): val for name, val in p.items()}
    assert float(dl.road_load().xreplace(values)) == pytest.approx(expected, rel=1e-12)


def test_road_load_on_a_slope_separates_rolling_and_gravity():
    alpha_5pct = math.atan(0.05)
    p = dict(m=6500, r_w=0.3, A_f=6, C_d=0.7, C_r=0.007, rho=1.2, g=9.81, alpha=alpha_5pct,
             v=10.0)
    values = {sp.Symbol(name, **R): val for name, val in p.items()}
    assert float(dl.road_load().xreplace(values)) == pytest.approx(hand_road_load(**p), rel=1e-12)
    assert names(dl.road_load()) == {"m", "r_w", "A_f", "C_d", "C_r", "rho", "g", "alpha", "v"}


# --- equations of motion (Eq:gen1-Eq:gen3) ------------------------------------------------

PAPER_GEN = (
    sp.Eq(I_m * D(th_m, 2), -c_m * D(th_m) + T_m - T_in),
    sp.Eq(I_out * D(th_out, 2),
          -c_o * D(th_out) + T_out - k * (th_out - th_v) - d * (D(th_out) - D(th_v))),
    sp.Eq(I_v * D(th_v, 2), -T_v + k * (th_out - th_v) + d * (D(th_out) - D(th_v))),
)


@pytest.mark.parametrize("i", [0, 1, 2])
def test_equations_of_motion_match_the_paper(i):
    derived = dl.driveline_equations()[i]
    assert same(derived, PAPER_GEN[i])
    assert derived.lhs == PAPER_GEN[i].lhs  # inertia times acceleration on the left


def test_spring_damper_torque_is_internal():
    # Newton's third law: adding Eq:gen2 and Eq:gen3 cancels k and d.
    _, gen2, gen3 = dl.driveline_equations()
    total = sp.expand(gen2.rhs + gen3.rhs)
    assert sp.expand(total - (-c_o * D(th_out) + T_out - T_v)) == 0
    assert not names(total) & {"k", "d"}


# --- no-jerk reduction --------------------------------------------------------------------

@pytest.fixture(scope="module")
def red() -> dl.NoJerkReduction:
    return dl.no_jerk_reduction()


def test_omega_out_is_the_no_jerk_speed_without_k_or_d(red):
    assert sp.simplify(red.omega_out - (a_r * t + v_0) / r_w) == 0
    assert not names(red.omega_out) & {"k", "d"}
    assert red.solution.lhs == w_out and red.solution.rhs == red.omega_out


def test_eq_to_and_eq_kd_match_the_paper(red):
    assert same(red.to_equation, sp.Eq(T_o, k * (th_out - th_v) + d * (D(th_out) - D(th_v))))
    assert same(red.kd_equation, sp.Eq(0, k * (D(th_out) - D(th_v)) + d * (D(th_out, 2)
                                                                          - D(th_v, 2))))


def test_ode_matches_the_paper(red):
    paper = sp.Eq(D(w_out) + k / d * w_out, k / (d * r_w) * (a_r * t + v_0) + a_r / r_w)
    assert same(red.ode, paper)


def test_no_jerk_constraint_integrates_to_the_wheel_speed(red):
    accel, speed = red.constraint
    assert same(accel, sp.Eq(D(th_v, 2), a_r / r_w))
    assert same(speed, sp.Eq(D(th_v), (a_r * t + v_0) / r_w))


def test_general_solution_depends_on_k_and_d(red):
    w = red.general_solution.rhs
    assert {"k", "d", "omega_0"} <= names(w)
    assert sp.simplify(sp.diff(w, k)) != 0 and sp.simplify(sp.diff(w, d)) != 0
    # Closed form by hand: the no-jerk ramp plus a transient decaying with time constant d/k.
    hand = (a_r * t + v_0) / r_w + (omega_0 - v_0 / r_w) * sp.exp(-k * t / d)
    assert sp.simplify(w - hand) == 0
    # It satisfies the paper's ODE and the initial condition ...
    residual = D(hand) + k / d * hand - (k / (d * r_w) * (a_r * t + v_0) + a_r / r_w)
    assert sp.simplify(residual) == 0 and sp.simplify(w.subs(t, 0) - omega_0) == 0
    # ... and k, d drop out exactly when omega_0 = v_0/r_w.
    assert sp.simplify(w.subs(omega_0, v_0 / r_w) - red.omega_out) == 0
    assert {"k", "d"} <= names(sp.simplify(w.subs(omega_0, v_0 / r_w + 1)))


def test_twist_is_the_static_wind_up(red):
    assert same(red.twist, sp.Eq(th_out - th_v, T_o / k))


def test_definition_1_output_torque(red):
    assert same(red.output_torque, sp.Eq(T_o, I_v * a_r / r_w + T_v))
    hand = m * r_w * a_r + r_w * (rho * A_f * C_d * v**2 / 2 + m * g * C_r * sp.cos(alpha)
                                  + m * g * sp.sin(alpha))
    assert sp.expand(red.output_torque_vehicle - hand) == 0


def test_reduced_model_matches_eq_gen11_gen12(red):
    gen11, gen12 = red.reduced
    assert same(gen11, PAPER_GEN[0])
    assert same(gen12, sp.Eq(I_out * D(th_out, 2), -c_o * D(th_out) + T_out - T_o))
    assert not (names(gen11.lhs - gen11.rhs) | names(gen12.lhs - gen12.rhs)) & {"k", "d"}


@pytest.mark.parametrize("alpha_, a_r_", [(0.0, 1.0), (math.atan(0.05), 0.4), (0.0, -1.5)])
def test_output_torque_numeric(alpha_, a_r_):
    p = dict(m=6500, r_w=0.3, A_f=6, C_d=0.7, C_r=0.007, rho=1.2, g=9.81, alpha=alpha_, v=V0)
    hand = p["m"] * p["r_w"] * a_r_ + hand_road_load(**p)
    got = dl.output_torque(**p, a_r=a_r_)
    assert isinstance(got, float)
    assert got == pytest.approx(hand, rel=1e-12)


def test_output_torque_value_for_scenario_point():
    # 6500 * 0.3 * 1.0 = 1950 N m of inertia torque plus 380.37 N m of road load.
    got = dl.output_torque(6500, 0.3, 6, 0.7, 0.007, 1.2, 9.81, 0.0, V0, 1.0)
    assert got == pytest.approx(1950 + 380.365, abs=0.01)


# --- numerical check against the full driveline (scipy) -----------------------------------

def _vehicle(a_r_: float):
    """T_v (constant, at v_0), I_v and T_o for Table 1, all by hand."""
    p = TABLE1
    T_v_ = hand_road_load(p["m"], p["r_w"], p["A_f"], p["C_d"], p["C_r"], RHO, G, 0.0, V0)
    I_v_ = p["m"] * p["r_w"] ** 2
    return T_v_, I_v_, I_v_ * a_r_ / p["r_w"] + T_v_


def _numeric(expr: sp.Expr, a_r_: float, omega_0_: float | None = None):
    """expr(t) at Table 1 with v_0 = 65 km/h."""
    values = {r_w: TABLE1["r_w"], k: TABLE1["k"], d: TABLE1["d"], a_r: a_r_, v_0: V0}
    if omega_0_ is not None:
        values[omega_0] = omega_0_
    return sp.lambdify(t, expr.xreplace(values), modules="math")


def _prescribed_shaft(omega_out_expr, a_r_, omega_0_=None, wind_up=True, t_end=0.5):
    """Integrate Eq:gen3 with the output shaft speed prescribed; return the wheel's
    acceleration error from a_r/r_w along the solution."""
    p = TABLE1
    T_v_, I_v_, T_o_ = _vehicle(a_r_)
    w = _numeric(omega_out_expr, a_r_, omega_0_)

    def rhs(time, y):
        theta_out_, theta_v_, omega_v_ = y
        torque = p["k"] * (theta_out_ - theta_v_) + p["d"] * (w(time) - omega_v_)
        return [w(time), omega_v_, (-T_v_ + torque) / I_v_]

    y0 = [T_o_ / p["k"] if wind_up else 0.0, 0.0, V0 / p["r_w"]]
    times = np.linspace(0.0, t_end, 201)
    sol = solve_ivp(rhs, (0.0, t_end), y0, t_eval=times, rtol=1e-11, atol=1e-12)
    assert sol.success
    accel = np.array([rhs(ti, yi)[2] for ti, yi in zip(sol.t, sol.y.T, strict=True)])
    speed_error = sol.y[2] - (a_r_ * sol.t + V0) / p["r_w"]
    return accel - a_r_ / p["r_w"], speed_error


@pytest.mark.parametrize("a_r_", [1.0, -1.5])
def test_no_jerk_shaft_speed_gives_constant_vehicle_acceleration(red, a_r_):
    accel_error, speed_error = _prescribed_shaft(red.omega_out, a_r_)
    assert np.max(np.abs(accel_error)) < 1e-6 * abs(a_r_ / TABLE1["r_w"])
    assert np.max(np.abs(speed_error)) < 1e-7


def test_numerical_check_detects_a_wrong_initial_speed(red):
    # The general solution with omega_out(0) = v_0/r_w + 0.5 rad/s: the transient through d
    # shows up as jerk at the wheel, so the check above is not vacuous.
    accel_error, _ = _prescribed_shaft(red.general_solution.rhs, 1.0,
                                       omega_0_=V0 / TABLE1["r_w"] + 0.5)
    assert np.max(np.abs(accel_error)) > 0.05
    # Without the static wind-up T_o/k, the shaft does not carry T_o either.
    accel_error, _ = _prescribed_shaft(red.omega_out, 1.0, wind_up=False)
    assert np.max(np.abs(accel_error)) > 1.0


@pytest.mark.parametrize("a_r_", [1.0, -1.5])
def test_full_two_body_driveline_follows_the_reduced_model(red, a_r_):
    # Eq:gen2-gen3 integrated with T_out(t) taken from the reduced Eq:gen12 on the no-jerk
    # trajectory: both shafts must follow (a_r t + v_0)/r_w.
    p = TABLE1
    T_v_, I_v_, T_o_ = _vehicle(a_r_)
    gen12 = red.reduced[1]
    on_path = {D(th_out, 2): D(red.omega_out), D(th_out): red.omega_out}
    T_out_expr = sp.solve(gen12.xreplace(on_path), T_out)[0]
    T_out_expr = T_out_expr.xreplace({I_out: p["I_out"], c_o: p["c_o"], T_o: T_o_})
    T_out_t = _numeric(T_out_expr, a_r_)

    def rhs(time, y):
        theta_out_, omega_out_, theta_v_, omega_v_ = y
        torque = p["k"] * (theta_out_ - theta_v_) + p["d"] * (omega_out_ - omega_v_)
        return [omega_out_, (-p["c_o"] * omega_out_ + T_out_t(time) - torque) / p["I_out"],
                omega_v_, (-T_v_ + torque) / I_v_]

    y0 = [T_o_ / p["k"], V0 / p["r_w"], 0.0, V0 / p["r_w"]]
    times = np.linspace(0.0, 0.5, 101)
    sol = solve_ivp(rhs, (0.0, 0.5), y0, method="Radau", t_eval=times, rtol=1e-11,
                    atol=1e-12)
    assert sol.success
    ramp = (a_r_ * sol.t + V0) / p["r_w"]
    assert np.max(np.abs(sol.y[1] - ramp)) < 1e-6
    assert np.max(np.abs(sol.y[3] - ramp)) < 1e-6
    accel = np.array([rhs(ti, yi)[3] for ti, yi in zip(sol.t, sol.y.T, strict=True)])
    assert np.max(np.abs(accel - a_r_ / p["r_w"])) < 1e-5


# --- describe() ---------------------------------------------------------------------------

def test_describe_is_plain_ascii_and_complete():
    text = dl.describe()
    assert text.isascii()
    for label in ("Eq:forces", "Eq:gen1", "Eq:gen2", "Eq:gen3", "Eq:To", "Eq:kd",
                  "Eq:tpoutt", "Definition 1", "Eq:gen11", "Eq:gen12", "rho = 1.2",
                  "g = 9.81"):
        assert label in text
    assert "omega_out = (a_r*t + v_0)/r_w" in text
    assert "I_out*theta_out'' = -T_o + T_out - c_o*theta_out'" in text


def test_describe_is_deterministic_across_hash_seeds():
    src = str(Path(dl.__file__).resolve().parents[1])
    code = "from gearsym.symbolic import driveline; print(driveline.describe(), end='')"
    outputs = set()
    for seed in ("1", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": src}
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        outputs.add(run.stdout)
    assert outputs == {dl.describe()}


def test_module_never_parses_strings():
    tree = ast.parse(Path(dl.__file__).read_text())
    called = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            called.add(f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", ""))
    assert not called & {"sympify", "parse_expr", "eval", "exec", "S"}
