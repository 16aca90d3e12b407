"""Tests of gearsym.simulate, the forward stick/slip simulation of one shift.

Every expected value comes from somewhere else than the simulator's C-form code path:

* a reference model built here from the paper's equations and the topology's kinematics
  (Eq:dct1-2 for the dual-clutch transmission; for the dual-brake one the ring and sun speeds
  from the planetary constraints, the mass matrix from the kinetic energy of the four shafts,
  the element torques' generalized forces from the element sign convention) with the
  compliant driveline of Eq:gen2-3;
* closed-form solutions of its linear ODEs (matrix exponential, constant road load);
* hand formulas (Eq:T1, the road load Eq:forces, the motor limit), energy conservation;
* the inverse no-jerk solution of ``gearsym.solver`` where the test is that the forward
  model reproduces it.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from gearsym.numeric import adapters, loader, types
from gearsym.numeric import simulate as S
from gearsym.numeric.vehicle import load_vehicle

cform = adapters.cform  # the generated C-form module (gearsym.generated.cform)

VEH = load_vehicle()
# With no aerodynamic drag the road load is constant and the model is linear between
# switches, so closed forms exist; the no-jerk trajectory of Definition 1 is then exact.
VEH0 = replace(VEH, C_d=0.0)
V0 = 65 / 3.6
A_R = 1.0


def motor_of(veh):
    return types.Motor(veh.P_max, veh.T_max, veh.w_max)


def shift(arch: str, name: str = "1:2"):
    mod = loader.load_module(arch)
    return adapters.shift_of(mod, name, mod.PARAMETERS)


def start(arch: str, veh=VEH0, accel: float = A_R, name: str = "1:2"):
    sh = shift(arch, name)
    sc = adapters.scenario(sh, veh, motor_of(veh), V0, accel=accel)
    return sh, sc, S.no_jerk_initial_state(sh, veh, sc)


def ramp(t: float, t0: float, t1: float, a: float, b: float) -> float:
    return a + (b - a) * min(max((t - t0) / (t1 - t0), 0.0), 1.0)


def no_jerk_motor_torque(sh, sc):
    """The inverse solution's motor torque along the no-jerk trajectory in gear A (solver's
    stuck_A at w_out(t) = w_out0 + a_out t)."""
    def T_m(t):
        w = sc.w_out0 + sc.a_out * t
        return adapters.call(cform.stuck_A, sh.consts,
                           {"w_out": w, "dw_out": sc.a_out, "T_o": sc.T_o})["T_m"]
    return T_m


def hand_road_load(veh, v):
    """Eq:forces written out: r_w (rho A_f C_d v^2 / 2 + m g C_r cos(alpha) + m g sin(alpha))."""
    return veh.r_w * (0.5 * veh.rho * veh.A_f * veh.C_d * v * v
                      + veh.m * veh.g * (veh.C_r * math.cos(veh.alpha) + math.sin(veh.alpha)))


# ------------------------------------------------------------------ reference model
class Ref:
    """The two-shaft transmission rebuilt from its topology, not from the C-form.

    Generalized speeds q = (w_in, w_out). ``M`` from the kinetic energy, ``damp`` the viscous
    coefficients on input and output, ``slip[e]`` the row with slip_e = slip[e] . q
    (omega_a - omega_b), and the generalized force of an element torque T is -slip[e] T
    (-T on a, +T on b).
    """

    def __init__(self, arch: str):
        p = loader.load_module(arch).PARAMETERS
        self.damp = np.array([p["c_m"], p["c_o"]])
        if arch.startswith("dct"):  # Fig. DCT: C1 input -> g1 (= i1 w_out), C2 input -> g2
            self.M = np.diag([p["I_m"], p["I_out"]])
            self.slip = {"A": np.array([1.0, -p["i1"]]), "B": np.array([1.0, -p["i2"]])}
            self.F = 1.0
            self.speeds = {}
        else:  # Fig. DBT: sun + beta ring = (1 + beta) carrier, carriers = input, output
            b1, b2 = p["beta1"], p["beta2"]
            ring = np.array([(1 + b1) / (b1 - b2), -(1 + b2) / (b1 - b2)])
            sun = np.array([1 + b1, 0.0]) - b1 * ring
            assert np.allclose(sun + b2 * ring, [0.0, 1 + b2])  # second set holds too
            self.M = (np.diag([p["I_m"], p["I_out"]]) + p["I_r"] * np.outer(ring, ring)
                      + p["I_s"] * np.outer(sun, sun))
            # B1 brakes the ring, B2 the sun: a = housing (speed 0), b = the shaft
            self.slip = {"A": -ring, "B": -sun}
            self.F = p["I_F"]
            self.speeds = {"ring": ring, "sun": sun}

    def kinetic(self, w_in, w_out):
        q = np.stack([w_in, w_out])
        return 0.5 * np.einsum("in,ij,jn->n", q, self.M, q)

    def linear(self, veh, T_m, torques=None, stuck=None):
        """x' = A x + b for x = (w_in, w_out, twist, w_v): constant motor torque, constant
        torques of the slipping elements, element ``stuck`` locked (its reaction eliminated
        by projecting on the gear's motion), constant road load (needs C_d = 0)."""
        assert veh.C_d == 0.0
        k, d, F, I_v = veh.k, veh.d, self.F, veh.m * veh.r_w ** 2
        T_v = hand_road_load(veh, 0.0)
        # generalized force f = Fx x + f0
        Fx = np.zeros((2, 4))
        Fx[0, 0] = -self.damp[0]
        Fx[1, 1] = -self.damp[1] - d / F ** 2
        Fx[1, 2] = -k / F
        Fx[1, 3] = d / F
        f0 = np.array([T_m, 0.0])
        for e, T in (torques or {}).items():
            f0 = f0 - self.slip[e] * T
        if stuck is None:
            Minv = np.linalg.inv(self.M)
            Aq, bq = Minv @ Fx, Minv @ f0
        else:
            n = np.array([-self.slip[stuck][1] / self.slip[stuck][0], 1.0])  # slip . n = 0
            J = n @ self.M @ n
            Aq, bq = np.outer(n, n @ Fx) / J, n * (n @ f0) / J
        A = np.zeros((4, 4))
        b = np.zeros(4)
        A[:2], b[:2] = Aq, bq
        A[2, 1], A[2, 3] = 1 / F, -1.0
        A[3] = np.array([0.0, d / F, k, -d]) / I_v
        b[3] = -T_v / I_v
        return A, b


def closed_form(A, b, x0, t):
    """x(t) of x' = A x + b, x(t0) = x0, as expm of the augmented matrix; t relative to t0."""
    Z = np.zeros((5, 5))
    Z[:4, :4], Z[:4, 4] = A, b
    z0 = np.append(x0, 1.0)
    return np.array([(expm(Z * tt) @ z0)[:4] for tt in np.atleast_1d(t)])


def states(r):
    return np.column_stack([r.w_in, r.w_out, r.twist, r.w_v])


def some(r, n=101):
    """Indices of ``n`` samples spread over the run (the closed forms cost one expm each)."""
    return np.unique(np.linspace(0, len(r.t) - 1, n).astype(int))


# ------------------------------------------------------------------ (1) steady gear A
@pytest.mark.parametrize("arch", ["dct", "dbt", "dct-owc", "dbt-owc"])
def test_held_motor_torque_matches_closed_form_and_no_jerk_start(arch):
    """T_m held at the steady gear-1 value T_m0, A stuck: the acceleration starts at the
    scenario's a, and follows the closed form of the locked-gear linear ODE (the slow sag is
    the viscous losses growing with speed), with next to no jerk."""
    sh, sc, y0 = start(arch)
    r = S.simulate(sh, VEH0, sc.T_m0, 1e5, 0.0, (0.0, 0.5), y0, stuck=("A",))
    assert r.switches == ()
    assert np.all(r.modes[:, 0] == "stuck")
    assert r.accel[0] == pytest.approx(sc.a, rel=1e-10)
    assert r.T_s[0] == pytest.approx(sc.T_o, rel=1e-10)
    assert r.T_A[0] == pytest.approx(sc.T_A0, rel=1e-9)
    ref = Ref(arch)
    A, b = ref.linear(VEH0, sc.T_m0, stuck="A")
    i = some(r)
    x = closed_form(A, b, np.array(y0), r.t[i])
    scale = np.abs(x).max(axis=0)
    assert np.max(np.abs(states(r)[i] - x) / scale) < 1e-9
    dx = x @ A.T + b
    a_ref = VEH0.r_w * dx[:, 3]
    jerk_ref = VEH0.r_w * (dx @ A.T)[:, 3]
    assert np.max(np.abs(r.accel[i] - a_ref)) < 1e-8
    assert np.max(np.abs(r.jerk[i] - jerk_ref)) < 1e-6
    assert np.max(np.abs(r.jerk)) < 0.02  # m/s^3: the sag is slow
    assert abs(r.accel[-1] - sc.a) < 5e-3


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_no_jerk_command_reproduces_definition_1(arch):
    """Commanding the inverse solution's motor torque along the no-jerk trajectory (solver's
    stuck_A at w_out(t) = w_out0 + a_out t) gives exactly a = a_r and zero jerk."""
    sh, sc, y0 = start(arch)
    T_m = no_jerk_motor_torque(sh, sc)

    r = S.simulate(sh, VEH0, T_m, 1e5, 0.0, (0.0, 0.5), y0)
    assert np.max(np.abs(r.accel - sc.a)) < 1e-8
    assert np.max(np.abs(r.jerk)) < 1e-6
    assert np.max(np.abs(r.w_out - (sc.w_out0 + sc.a_out * r.t))) < 1e-8 * sc.w_out0
    assert np.max(np.abs(r.T_s / sc.T_o - 1)) < 1e-9
    m = S.metrics(r, sc.a)
    assert m["hole_duration"] == 0.0 and m["hole_start"] is None
    assert m["vdv"] < 1e-6 and m["peak_jerk"] < 1e-6
    if arch == "dct":  # Eq:T1 by hand: T_1 = T_m - I_m w_m'' - c_m w_m, w_m = i1 w_out
        p = loader.load_module(arch).PARAMETERS
        w_m = p["i1"] * r.w_out
        T1 = np.array([T_m(t) for t in r.t]) - p["I_m"] * p["i1"] * sc.a_out - p["c_m"] * w_m
        assert np.max(np.abs(r.T_A - T1)) < 1e-6


def test_frozen_road_load_keeps_definition_1_exact():
    """``road_speed=v0`` holds the road load at Eq:forces' value at v0 (Definition 1's
    premise): the inverse no-jerk command of the dbt with drag then gives a = a_r exactly
    for seconds, where the road load at the current speed makes the vehicle fall behind by
    the drag's rise (hand formula: dT_v/dv a t / (m r_w) ~ 3e-3 m/s^2 after 2 s)."""
    sh, sc, y0 = start("dbt", veh=VEH)
    T_m = no_jerk_motor_torque(sh, sc)

    held = S.simulate(sh, VEH, T_m, 1e5, 0.0, (0.0, 2.0), y0, dt=1e-2, road_speed=V0)
    assert np.max(np.abs(held.T_v - hand_road_load(VEH, V0))) < 1e-9 * held.T_v[0]
    assert np.max(np.abs(held.accel - sc.a)) < 1e-8
    assert np.max(np.abs(held.v - (V0 + sc.a * held.t))) < 1e-8 * V0
    live = S.simulate(sh, VEH, T_m, 1e5, 0.0, (0.0, 2.0), y0, dt=1e-2)
    dTv = VEH.r_w * VEH.rho * VEH.A_f * VEH.C_d * V0
    sag = dTv * sc.a * 2.0 / (VEH.m * VEH.r_w)  # the wheel's share; the shafts add inertia
    assert sc.a - live.accel[-1] == pytest.approx(sag, rel=0.2)


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_drag_rise_gives_the_quasi_static_jerk(arch):
    """With aerodynamic drag (the generated road load at the current speed) and T_m held, the
    acceleration sags at the rate a quasi-static estimate from the locked-gear inertia and
    the losses gives: jerk = -r_w (dT_v/dv a + c_eff a/r_w) / J_eff."""
    sh, sc, y0 = start(arch, veh=VEH)
    r = S.simulate(sh, VEH, sc.T_m0, 1e5, 0.0, (0.0, 0.6), y0)
    assert r.accel[0] == pytest.approx(sc.a, rel=1e-10)
    ref = Ref(arch)
    n = np.array([sh.consts["r_A"], 1.0]) * ref.F  # shaft speeds per unit wheel speed
    J_eff = VEH.m * VEH.r_w ** 2 + n @ ref.M @ n
    c_eff = ref.damp @ n ** 2
    dTv = VEH.r_w * VEH.rho * VEH.A_f * VEH.C_d * (V0 + 0.35 * sc.a)  # dT_v/dv mid-window
    jerk = -VEH.r_w * (dTv * sc.a + c_eff * sc.a / VEH.r_w) / J_eff
    i, j = np.searchsorted(r.t, [0.1, 0.6])
    mean = (r.accel[j - 1] - r.accel[i]) / (r.t[j - 1] - r.t[i])
    assert mean == pytest.approx(jerk, rel=0.05)
    assert np.all(np.abs(r.T_v - hand_road_load(VEH, r.v)) < 1e-9 * r.T_v)


# ------------------------------------------------------------------ (2) energy balance
def _shift_run(arch):
    """An open-loop upshift: torque phase 0.05-0.25 s (A's capacity ramped down, B's up),
    then the motor torque is cut for the inertia phase until B locks."""
    sh, sc, y0 = start(arch, veh=VEH)
    T_B = adapters.call(cform.stuck_B, sh.consts,
                      {"w_out": sc.w_out0, "dw_out": sc.a_out, "T_o": sc.T_o})["T_B"]
    cap_A = lambda t: ramp(t, 0.05, 0.25, 2 * abs(sc.T_A0), 0.0)  # noqa: E731
    cap_B = lambda t: ramp(t, 0.05, 0.25, 0.0, 1.3 * abs(T_B))  # noqa: E731
    T_m = lambda t: sc.T_m0 if t < 0.25 else 60.0  # noqa: E731
    r = S.simulate(sh, VEH, T_m, cap_A, cap_B, (0.0, 0.8), y0, breaks=[0.05, 0.25])
    return sh, r


@pytest.mark.parametrize("arch", ["dct", "dbt", "dct-owc"])
def test_energy_balance(arch):
    """Motor work = kinetic energy change + viscous losses + clutch dissipation + road-load
    work + spring energy change, every term computed here from the sampled arrays."""
    sh, r = _shift_run(arch)
    ref = Ref(arch)
    kinds = [s.new for s in r.switches]
    assert any(s.old == "stuck" for s in r.switches)  # A let go
    if arch == "dct":
        assert "stuck" in kinds  # and B locked again after the speed phase

    def integral(y):
        return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(r.t)))

    # slips and torques from the reference kinematics and the sign convention
    q = np.stack([r.w_in, r.w_out])
    slip = {e: ref.slip[e] @ q for e in "AB"}
    assert np.allclose(slip["A"], r.slip_A, atol=1e-9 * np.abs(r.w_in).max())
    assert np.allclose(slip["B"], r.slip_B, atol=1e-9 * np.abs(r.w_in).max())
    dtw = r.w_out / ref.F - r.w_v
    W_motor = integral(r.T_m * r.w_in)
    E_damp = integral(ref.damp[0] * r.w_in ** 2 + ref.damp[1] * r.w_out ** 2
                      + VEH.d * dtw ** 2)
    E_clutch = integral(np.abs(r.T_A * slip["A"])) + integral(np.abs(r.T_B * slip["B"]))
    W_road = integral(hand_road_load(VEH, VEH.r_w * r.w_v) * r.w_v)
    KE = ref.kinetic(r.w_in, r.w_out) + 0.5 * VEH.m * VEH.r_w ** 2 * r.w_v ** 2
    PE = 0.5 * VEH.k * r.twist ** 2
    out = KE[-1] - KE[0] + E_damp + E_clutch + W_road + PE[-1] - PE[0]
    assert W_motor > 1e4
    assert abs(W_motor - out) / W_motor < 1e-4
    # the simulator's own quadratures agree with these sampled integrals
    m = S.metrics(r, 1.0)
    for mine, theirs in [(r.E_motor[-1], W_motor), (r.E_damping[-1], E_damp),
                         (m["E_clutch_A"] + m["E_clutch_B"], E_clutch), (r.E_road[-1], W_road)]:
        assert mine == pytest.approx(theirs, rel=1e-4, abs=1e-3)


# ------------------------------------------------------------------ (3) pure slip
@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_pure_slip_matches_closed_form(arch):
    """Both elements slipping at constant capacity, constant motor torque and road load: the
    model is the linear ODE of the reference model, solved in closed form."""
    sh, sc, (w_in, w_out, tw, w_v) = start(arch)
    ref = Ref(arch)
    x0 = np.array([w_in + 100.0, w_out, tw, w_v])
    cap = {"A": 100.0, "B": 60.0}
    sign = {e: np.sign(ref.slip[e] @ x0[:2]) for e in "AB"}
    assert sign["A"] != 0 and sign["B"] != 0
    T_m = 200.0
    r = S.simulate(sh, VEH0, T_m, cap["A"], cap["B"], (0.0, 0.2), x0, stuck=())
    assert r.switches == ()
    assert np.all(np.sign(r.slip_A) == sign["A"]) and np.all(np.sign(r.slip_B) == sign["B"])
    A, b = ref.linear(VEH0, T_m, torques={e: sign[e] * cap[e] for e in "AB"})
    i = some(r)
    x = closed_form(A, b, x0, r.t[i])
    scale = np.abs(x).max(axis=0)
    assert np.max(np.abs(states(r)[i] - x) / scale) < 1e-9
    assert np.all(r.T_A == sign["A"] * cap["A"]) and np.all(r.T_B == sign["B"] * cap["B"])
    if arch == "dct":  # the input decouples: I_m w' = T_m - c_m w - T_1 - T_2
        p = loader.load_module(arch).PARAMETERS
        w_ss = (T_m - cap["A"] - cap["B"]) / p["c_m"]
        w = w_ss + (x0[0] - w_ss) * np.exp(-p["c_m"] * r.t / p["I_m"])
        assert np.max(np.abs(r.w_in - w)) < 1e-9 * x0[0]


# ------------------------------------------------------------------ (4) stick to slip
def gear_a_reaction(arch: str):
    """The start, and A's reaction and the motor torque along the no-jerk trajectory in gear
    A, both affine in t, from the reference model (M n a = f + (-slip_A) T_A)."""
    sh, sc, y0 = start(arch)
    ref = Ref(arch)
    n = np.array([sh.consts["r_A"], 1.0])

    def rhs(t):
        w = sc.w_out0 + sc.a_out * t
        q, dq = n * w, n * sc.a_out
        return ref.M @ dq + ref.damp * q + np.array([0.0, sc.T_o / ref.F])

    def reaction(t):  # rows: [1, -sA0] [T_m, T_A] = rhs0 ; [0, -sA1] = rhs1
        return -rhs(t)[1] / ref.slip["A"][1]

    def T_m(t):
        return rhs(t)[0] + ref.slip["A"][0] * reaction(t)

    return sh, sc, y0, reaction, T_m


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_ramped_capacity_breaks_loose_at_the_analytic_time(arch):
    """A stuck on the no-jerk trajectory carries a reaction T_A(t) affine in t (from the
    reference model); its capacity ramps down linearly, and A must start slipping exactly
    where the two lines cross, in the direction of the reaction, with T_A = capacity."""
    sh, sc, y0, reaction, T_m = gear_a_reaction(arch)
    T0, T1 = reaction(0.0), reaction(1.0)
    assert T0 == pytest.approx(sc.T_A0, rel=1e-9)
    c0, rate = 1.5 * abs(T0), 400.0
    t_star = (c0 - abs(T0)) / (rate + np.sign(T0) * (T1 - T0))
    cap_A = lambda t: max(c0 - rate * t, 0.0)  # noqa: E731
    r = S.simulate(sh, VEH0, T_m, cap_A, 0.0, (0.0, t_star + 0.1), y0)
    assert np.max(np.abs(r.accel[r.t <= t_star] - sc.a)) < 1e-8
    first = r.switches[0]
    assert first.element == "A" and first.old == "stuck"
    assert first.new == ("slip+" if T0 > 0 else "slip-")
    assert first.t == pytest.approx(t_star, abs=1e-8)
    after = r.t > t_star + 1e-3
    assert np.all(np.sign(r.slip_A[after]) == np.sign(T0))
    assert np.allclose(np.abs(r.T_A[after]), [cap_A(t) for t in r.t[after]], rtol=1e-12)
    assert np.max(np.abs(r.jerk[after])) > 1.0  # losing the grip is felt


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_a_capacity_falling_from_the_reaction_releases_at_once(arch):
    """The capacity starts at A's reaction (the hand line's crossing is t = 0) and falls, as
    where a witness lets the off-going element slip from the shift's first instant: A slips
    from t = 0, not from the next restart of the integration (once it stayed stuck until
    then, and the input lagged the plan by 0.03 rad/s), with T_A = capacity."""
    sh, sc, y0, reaction, T_m = gear_a_reaction(arch)
    T0 = reaction(0.0)
    cap_A = lambda t: max(abs(T0) - 2000.0 * t, 0.0)  # noqa: E731
    r = S.simulate(sh, VEH0, T_m, cap_A, 0.0, (0.0, 0.01), y0, breaks=[0.005])
    first = r.switches[0]
    assert (first.element, first.old, first.new) == ("A", "stuck", "slip+" if T0 > 0 else
                                                     "slip-")
    assert first.t == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(np.abs(r.T_A), [cap_A(t) for t in r.t], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_a_capacity_a_rounding_below_the_reaction_breaks_loose_at_once(arch):
    """The release ramp of a witness starts at the stuck element's reaction, its capacity
    falling from there: computed by another route, the capacity can start a rounding below
    the reaction (1e-13 relative, within the tolerance that keeps the element stuck). A must
    break loose at the start (the hand model's crossing is at t = 0, the reaction above the
    falling capacity from then on), not at the next restart of the integration (the whole
    run here)."""
    sh, sc, y0 = start(arch)
    ref = Ref(arch)
    n = np.array([sh.consts["r_A"], 1.0])

    def rhs(t):  # M n a = f + (-slip_A) T_A on the stuck gear's no-jerk motion
        w = sc.w_out0 + sc.a_out * t
        return ref.M @ (n * sc.a_out) + ref.damp * (n * w) + np.array([0.0, sc.T_o / ref.F])

    def T_m(t):
        return rhs(t)[0] - ref.slip["A"][0] * rhs(t)[1] / ref.slip["A"][1]

    T0 = -rhs(0.0)[1] / ref.slip["A"][1]
    assert T0 == pytest.approx(sc.T_A0, rel=1e-9)
    c0, rate = abs(T0) * (1 - 1e-13), 400.0
    cap_A = lambda t: max(c0 - rate * t, 0.0)  # noqa: E731
    r = S.simulate(sh, VEH0, T_m, cap_A, 0.0, (0.0, 0.05), y0)
    first = r.switches[0]
    assert first.element == "A" and first.old == "stuck"
    assert first.new == ("slip+" if T0 > 0 else "slip-")
    assert first.t == pytest.approx(0.0, abs=1e-9)
    after = r.t > 1e-3
    assert np.all(np.sign(r.slip_A[after]) == np.sign(T0))
    assert np.allclose(np.abs(r.T_A[after]), [cap_A(t) for t in r.t[after]], rtol=1e-12)


# ------------------------------------------------------------------ (5) one-way freewheel
def test_one_way_clutch_freewheels_when_the_motor_torque_is_cut_and_relocks():
    """dct-owc, gear 1, A = one-way clutch. At 0.05 s the motor torque is cut to -40 N m.
    The wound-up driveline still pushes the input back through A, so A lets go only when the
    reaction of Eq:T1 reaches zero, at the time the closed form of the locked gear predicts;
    then it freewheels (slip < 0, T_A = 0) with the input on Eq:dct1's closed form. Restoring
    250 N m at 0.3 s re-locks A when the input catches up with i1 w_out, at the time the
    closed forms of the open transmission predict."""
    sh, sc, y0 = start("dct-owc")
    p = loader.load_module("dct-owc").PARAMETERS
    i1, I_m, c_m = p["i1"], p["I_m"], p["c_m"]
    t_cut, t_on, T_cut, T_on = 0.05, 0.3, -40.0, 250.0
    T_m = lambda t: sc.T_m0 if t < t_cut else (T_cut if t < t_on else T_on)  # noqa: E731
    r = S.simulate(sh, VEH0, T_m, 0.0, 0.0, (0.0, 0.5), y0, breaks=[t_cut, t_on])
    assert len(r.switches) == 2
    s0, s1 = r.switches
    ref = Ref("dct-owc")
    # locked gear after the cut: x(t) in closed form, T_1 = T_m - I_m w_m' - c_m w_m
    A, b = ref.linear(VEH0, T_cut, stuck="A")
    x_cut = np.array(y0)
    x_cut = closed_form(*ref.linear(VEH0, sc.T_m0, stuck="A"), x_cut, t_cut)[0]

    def T1(t):
        x = closed_form(A, b, x_cut, t - t_cut)[0]
        return T_cut - I_m * (A @ x + b)[0] - c_m * x[0]

    assert T1(t_cut) > 100.0  # the shaft still carries the load: A stays locked
    t_rel = brentq(T1, t_cut, t_on, xtol=1e-12)
    assert (s0.element, s0.old, s0.new, s0.reason) == ("A", "stuck", "free",
                                                       "reaction negative")
    assert s0.t == pytest.approx(t_rel, abs=1e-7)
    locked = r.t < t_rel - 1e-4
    assert np.all(r.T_A[locked] > 0) and np.all(r.modes[locked, 0] == "stuck")
    free = (r.t > s0.t) & (r.t < s1.t)
    assert np.all(r.T_A[free] == 0.0) and np.all(r.slip_A[free] < 0)
    assert np.all(r.modes[free, 0] == "free")

    # free input: I_m w' = T_m - c_m w; output side: the open reference model
    def w_in(t, w0, t0, T):
        w_ss = T / c_m
        return w_ss + (w0 - w_ss) * np.exp(-c_m * (t - t0) / I_m)

    x_rel = closed_form(A, b, x_cut, t_rel - t_cut)[0]
    seg = free & (r.t <= t_on)
    assert np.max(np.abs(r.w_in[seg] - w_in(r.t[seg], x_rel[0], t_rel, T_cut))) < 1e-8 * 800
    Ao, bo = ref.linear(VEH0, 0.0, torques={})  # its w_in row is not used
    w_on = w_in(t_on, x_rel[0], t_rel, T_cut)
    x_on = closed_form(Ao, bo, x_rel, t_on - t_rel)[0]

    def slip(t):
        x = closed_form(Ao, bo, x_on, t - t_on)[0]
        return w_in(t, w_on, t_on, T_on) - i1 * x[1]

    assert slip(t_on) < 0 < slip(0.5)
    t_lock = brentq(slip, t_on, 0.5, xtol=1e-12)
    assert (s1.element, s1.old, s1.new) == ("A", "free", "stuck")
    assert s1.t == pytest.approx(t_lock, abs=1e-7)
    relocked = r.t > s1.t
    assert np.all(r.T_A[relocked] > 0) and np.all(np.abs(r.slip_A[relocked]) < 1e-9)
    m = S.metrics(r, sc.a)
    assert m["peak_jerk"] > 1.0 and m["E_clutch_A"] < 1e-6  # a one-way clutch never slips


def test_one_way_brake_freewheels_in_the_dual_brake_transmission():
    """dbt-owc: cutting the motor torque to -40 N m at 0.05 s; B1 (one-way brake on the
    ring) lets go when its reaction reaches zero, then carries no torque and the ring turns
    backwards (slip < 0)."""
    sh, sc, y0 = start("dbt-owc")
    T_m = lambda t: sc.T_m0 if t < 0.05 else -40.0  # noqa: E731
    r = S.simulate(sh, VEH0, T_m, 0.0, 0.0, (0.0, 0.3), y0, breaks=[0.05])
    assert [s.new for s in r.switches] == ["free"]
    t_rel = r.switches[0].t
    assert 0.05 < t_rel < 0.3
    i = np.searchsorted(r.t, t_rel)  # the last sample of the locked segment
    assert r.t[i] == t_rel and r.modes[i, 0] == "stuck" and r.modes[i + 1, 0] == "free"
    assert r.T_A[i] == pytest.approx(0.0, abs=1e-6)  # the reaction went through zero
    assert r.T_A[0] == pytest.approx(sc.T_A0, rel=1e-9)
    after = r.t > t_rel
    assert np.all(r.T_A[after] == 0.0) and np.all(r.slip_A[after] < 0)
    ref = Ref("dbt-owc")
    ring = ref.speeds["ring"] @ np.stack([r.w_in, r.w_out])
    assert np.all(ring[after] > 0) and np.allclose(r.slip_A, -ring, atol=1e-9 * 800)


# ------------------------------------------------------------------ (6) saturation
def _torque_phase(veh):
    """dct-owc, scenario 1 (65 km/h, 1 m/s^2): the no-jerk torque phase of Theorem 1 as open-
    loop commands from Eq:dct1-2 (A one-way, stuck; T_2 ramped 0 -> T_o/i2 over 0.2 s)."""
    sh, sc, y0 = start("dct-owc", veh=VEH0)
    p = loader.load_module("dct-owc").PARAMETERS
    i1, i2 = p["i1"], p["i2"]
    w_end = sc.w_out0 + sc.a_out * 0.25
    T2_end = (p["I_out"] * sc.a_out + p["c_o"] * w_end + sc.T_o) / i2

    def T2(t):
        return ramp(t, 0.05, 0.25, 0.0, T2_end)

    def T_cmd(t):
        w = sc.w_out0 + sc.a_out * t
        T1 = (p["I_out"] * sc.a_out + p["c_o"] * w + sc.T_o - i2 * T2(t)) / i1
        return p["I_m"] * i1 * sc.a_out + p["c_m"] * i1 * w + T1 + T2(t)

    r = S.simulate(sh, veh, T_cmd, 0.0, T2, (0.0, 0.25), y0, breaks=[0.05])
    return sh, sc, r, T_cmd


def test_motor_saturation_clips_and_makes_a_torque_hole():
    sh, sc, r, T_cmd = _torque_phase(VEH0)
    # where the command meets T_avail = P_max / w_in on the (exact) pre-clip trajectory
    i1 = sh.consts["r_A"]
    t_clip = brentq(lambda t: T_cmd(t) - VEH0.P_max / (i1 * (sc.w_out0 + sc.a_out * t)),
                    0.05, 0.25, xtol=1e-12)
    m = S.metrics(r, sc.a)
    assert m["clip_start"] == pytest.approx(t_clip, abs=2e-4)
    assert np.all(r.T_m[r.clipped] == r.T_avail[r.clipped])
    assert np.all(r.T_m[r.clipped] < r.T_m_command[r.clipped])
    assert np.allclose(r.T_avail, np.minimum(VEH0.T_max, VEH0.P_max / r.w_in), rtol=1e-14)
    before = r.t < t_clip - 1e-3
    assert np.max(np.abs(r.accel[before] - sc.a)) < 1e-7  # no jerk until the motor saturates
    assert m["hole_duration"] > 0.02 and m["hole_start"] > t_clip
    assert m["hole_depth_rel"] > 0.05 and m["hole_depth"] > 0.05 * sc.T_o
    assert m["peak_jerk"] > 1.0 and m["vdv"] > 0.03  # measured: 5.9 m/s^3, 0.050 m/s^1.75
    assert m["accel_min"] < 0.95 * sc.a
    # the control: the same commands with a motor powerful enough
    _, _, rc, _ = _torque_phase(replace(VEH0, P_max=1e6))
    mc = S.metrics(rc, sc.a)
    assert not rc.clipped.any() and mc["clip_start"] is None
    assert mc["hole_duration"] == 0.0 and mc["peak_jerk"] < 1e-5 and mc["vdv"] < 1e-6


# ------------------------------------------------------------------ metrics, by hand
def _synthetic(t, accel, T_s, T_v, E_clutch_A=None):
    n = len(t)
    z = np.zeros(n)
    return S.SimResult(t=t, w_in=z, w_out=z, twist=z, w_v=z, v=z, T_A=z, T_B=z, T_m=z,
                       T_m_command=z, T_avail=z, clipped=np.zeros(n, bool), T_s=T_s, T_v=T_v,
                       slip_A=z, slip_B=z, accel=accel, jerk=np.gradient(accel, t),
                       modes=np.full((n, 2), "stuck"), E_motor=z, E_damping=z,
                       E_clutch_A=z if E_clutch_A is None else E_clutch_A, E_clutch_B=z,
                       E_road=z, switches=(), I_v=585.0, r_w=0.3, F=1.0, k=1e4, d=75.0)


def test_metrics_on_a_hand_made_trajectory():
    """A 0.2 s rectangular acceleration dip of 0.5 m/s^2 below a_target = 1: VDV =
    (0.5^4 0.2)^(1/4); the wheel torque falls short by I_v 0.5 / r_w = 975 N m there."""
    t = np.linspace(0.0, 1.0, 100001)
    dip = (t >= 0.3) & (t < 0.5)
    a = np.where(dip, 0.5, 1.0)
    m_veh = 585.0 / 0.3 ** 2
    T_v = np.full_like(t, 380.0)
    T_s = m_veh * 0.3 * a + T_v  # T_s = I_v w_v' + T_v
    r = _synthetic(t, a, T_s, T_v, E_clutch_A=50.0 + 200.0 * t)
    m = S.metrics(r, 1.0)
    assert m["vdv"] == pytest.approx((0.5 ** 4 * 0.2) ** 0.25, rel=1e-3)
    assert m["hole_duration"] == pytest.approx(0.2, abs=2e-5)
    assert m["hole_start"] == pytest.approx(0.3, abs=1e-5)
    assert m["hole_end"] == pytest.approx(0.5, abs=2e-5)
    assert m["hole_depth"] == pytest.approx(585.0 * 0.5 / 0.3, rel=1e-9)
    assert m["hole_depth_rel"] == pytest.approx(975.0 / (m_veh * 0.3 + 380.0), rel=1e-9)
    assert m["E_clutch_A"] == pytest.approx(200.0, rel=1e-9)  # accumulated over the run
    assert m["peak_jerk"] == pytest.approx(0.5 / (t[1] - t[0]) / 2, rel=1e-9)
    # a 1 % dip stays under the 2 % tolerance
    r2 = _synthetic(t, np.where(dip, 0.99, 1.0), m_veh * 0.3 * np.where(dip, 0.99, 1.0) + T_v,
                    T_v)
    assert S.metrics(r2, 1.0)["hole_duration"] == 0.0


def test_the_roles_A_and_B_win_over_element_names():
    """The 8HP's elements are named A-E; in its 3:2 downshift the off-going element is C and
    the on-coming one is A. ``stuck=("A",)`` is the role (C, stuck in gear 3), so the start
    in gear 3 is accepted and the element named A slips at gear 3's speeds."""
    mod = loader.load_module(str(Path(__file__).resolve().parents[1] / "docs" / "topologies"
                                 / "zf8hp.toml"))
    sh = adapters.shift_of(mod, "3:2", mod.PARAMETERS)
    assert (sh.off, sh.on) == ("C", "A")
    sc = adapters.scenario(sh, VEH, motor_of(VEH), V0, accel=A_R)
    y0 = S.no_jerk_initial_state(sh, VEH, sc)
    r = S.simulate(sh, VEH, sc.T_m0, 1e5, 0.0, (0.0, 0.01), y0, stuck=("A",))
    assert r.modes[0][0] == "stuck" and r.slip_A[0] == 0.0
    # the element named A, slipping in gear 3 by its own kinematics (Eq:slip, k_B and r_B)
    hand = sh.consts["k_B"] * (y0[0] - sh.consts["r_B"] * y0[1])
    assert r.slip_B[0] == pytest.approx(hand, rel=1e-12) and abs(hand) > 1.0


def test_zero_initial_slip_sticks_without_being_told():
    sh, sc, y0 = start("dct")
    told = S.simulate(sh, VEH0, sc.T_m0, 1e5, 0.0, (0.0, 0.02), y0, stuck=("C1",))
    found = S.simulate(sh, VEH0, sc.T_m0, 1e5, 0.0, (0.0, 0.02), y0, stuck=())
    assert np.all(found.modes == told.modes) and np.all(found.modes[:, 0] == "stuck")
    assert np.array_equal(found.w_in, told.w_in) and found.switches == ()
    weak = S.simulate(sh, VEH0, sc.T_m0, 0.5 * sc.T_A0, 0.0, (0.0, 0.02), y0, stuck=())
    assert weak.modes[0, 0] == "slip+" and weak.T_A[0] == 0.5 * sc.T_A0


# ------------------------------------------------------------------ input checks
def test_bad_inputs_are_rejected():
    sh, sc, y0 = start("dct")
    with pytest.raises(ValueError, match="slips"):
        S.simulate(sh, VEH0, sc.T_m0, 1e5, 0.0, (0, 0.01), (y0[0] + 1, *y0[1:]))
    with pytest.raises(ValueError, match="tie-up"):
        S.simulate(sh, VEH0, sc.T_m0, 1e5, 1e5, (0, 0.01), y0, stuck=("A", "B"))
    with pytest.raises(ValueError, match="capacities"):
        S.simulate(sh, VEH0, sc.T_m0, -1.0, 0.0, (0, 0.01), y0)
    sh, sc, y0 = start("dct-owc")
    with pytest.raises(ValueError, match="one-way"):
        S.simulate(sh, VEH0, sc.T_m0, 0.0, 0.0, (0, 0.01), (y0[0] + 1, *y0[1:]), stuck=())
