"""A constant vehicle jerk (issue 16, item 3; the paper's section "Theorem adaptation for
other kinematic conditions", sec:thmadaptkin), derived with SymPy as section 2.1 derives the
no-jerk case in :mod:`gearsym.symbolic.driveline`.

The kinematic condition ``theta_v'' = a_r(t)/r_w`` with ``a_r(t) = a_0 + j t`` replaces the
constant acceleration; ``T_v`` is held constant over the shift, as the paper holds it. Steps,
each checked:

1. ``theta_v'(t)`` by ``dsolve`` from ``theta_v'(0) = v_0/r_w``.
2. The wheel load ``T_o(t) = I_v theta_v'' + T_v`` is no longer constant but affine in t.
3. Eq:To (:func:`gearsym.symbolic.driveline.no_jerk_reduction`'s ``to_equation``),
   differentiated in t, now has ``dT_o/dt = I_v j / r_w`` on its left, where the no-jerk
   case (Eq:kd) has 0; with the wheel trajectory this is a first-order linear ODE in
   ``omega_out``, solved by ``dsolve`` with ``omega_out(0) = v_0/r_w``.
4. Unlike Eq:tpoutt, k and d do not drop out: the output shaft runs ahead of the wheel by
   ``(I_v j / (k r_w)) (1 - exp(-k t / d))``, the rate at which the driveline must wind up to
   pass a growing torque. For a stiff driveline (``k -> oo``, the reduced model's and the
   oracle's assumption) ``omega_out(t) = omega_v(t) = (v_0 + a_0 t + j t^2/2)/r_w``.
5. Theorem 1 (Eq:Pttr and its C-form adaptation, :func:`gearsym.symbolic.theorems.theorems`'
   ``theorem1["P_m"]``) carried through: at the end of the torque phase the motor still
   turns at gear A's speed with ``T_A = 0``, and on the constant-jerk trajectory of the stiff
   model the power it needs there, ``P_m(t_tr; j)``, is quadratic in j. The no-jerk
   Theorem 1 is ``P_m(t_tr; 0) <= P_max``; with a jerk level j the same necessity argument
   gives ``P_m(t_tr; j) <= P_max``, and the least constant (negative) jerk through the torque
   phase is the root of ``P_m(t_tr; -J) = P_max`` (:func:`least_constant_jerk_theorem1`).

6. The C-form on the constant-jerk trajectory (:func:`cform_output_trajectory`: the output
   shaft's ``w_out(t) = w_out0 + a_out t + j_out t^2/2`` with ``j_out = F j / r_w`` and the
   wheel load ``T_o(t) = T_o + dT_o t`` with ``dT_o = I_v j / r_w``), for the generated
   NumPy/C functions (:func:`cform_functions`): Theorem 1's motor torque and power at
   ``t_tr`` (:func:`theorem1_constant_jerk`) and Theorem 3's inertia phase
   (:func:`theorem3_constant_jerk`): with the on-coming element open and ``T_m`` constant,
   ``w_in' = p0 + p1 t + p2 t^2 - k w_in`` (the forcing is now quadratic in t), solved by
   ``dsolve`` for ``k > 0``; the synchronisation residual ``f(t) = w_in - r_B w_out`` is
   affine in the jerk level (through ``j_out`` and ``dT_o``), so the least level that lets
   the motor synchronise within a horizon is a one-dimensional search over t
   (:mod:`gearsym.numeric.constant_jerk`).

Theorem 2's speed phase at ``T_m = P_max / w_in`` is nonlinear (no closed form even without
jerk): ``jerk_output`` gives the numeric side the trajectory and the C-form's affine
``open_B`` and ``transfer`` the right-hand sides (:mod:`gearsym.numeric.constant_jerk_t2`).
Not carried through (docs/certify.md): sufficiency of Theorem 1 with j != 0 (its proof uses
that every term of Eq:Pmax peaks at t_tr, which a falling acceleration can break before
t_tr), Theorem 2 in a coupled model and the braking shift.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from . import driveline as dl
from . import theorems as th

j, a_0, t_tr, P_max, J = sp.symbols("j a_0 t_tr P_max J", real=True)


@dataclass(frozen=True)
class ConstantJerk:
    """The constant-jerk reduction, every field derived.

    accel           theta_v'' = (a_0 + j t)/r_w
    wheel_speed     theta_v'(t), by dsolve
    output_torque   T_o(t) = I_v (a_0 + j t)/r_w + T_v
    ode             Eq:To differentiated, with dT_o/dt = I_v j/r_w: linear ODE in omega_out
    omega_out       its dsolve solution with omega_out(0) = v_0/r_w (depends on k, d)
    lead            omega_out - theta_v', the output shaft's lead over the wheel
    omega_out_stiff the limit k -> oo (the reduced model's)
    """

    accel: sp.Expr
    wheel_speed: sp.Expr
    output_torque: sp.Expr
    ode: sp.Eq
    omega_out: sp.Expr
    lead: sp.Expr
    omega_out_stiff: sp.Expr


@cache
def wheel_trajectory() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``theta_v''``, ``theta_v'(t)`` (by dsolve) and ``T_o(t) = I_v theta_v'' + T_v`` (the
    module's steps 1-2)."""
    t, r_w, v_0, omega_v = dl.t, dl.r_w, dl.v_0, dl.omega_v
    accel = (a_0 + j * t) / r_w
    wheel = sp.dsolve(sp.Eq(sp.Derivative(omega_v, t), accel), omega_v,
                      ics={omega_v.subs(t, 0): v_0 / r_w})
    wheel_speed = sp.expand(wheel.rhs)
    dl._require(sp.simplify(sp.diff(wheel_speed, t) - accel) == 0, "theta_v'' = a_r(t)/r_w")
    return accel, wheel_speed, sp.expand(dl.I_v * accel + dl.T_v)


@cache
def constant_jerk_reduction() -> ConstantJerk:
    """Impose ``theta_v'' = (a_0 + j t)/r_w`` on Eq:gen1-Eq:gen3 and solve (the module's
    steps 1-4)."""
    t, r_w, v_0, k, d = dl.t, dl.r_w, dl.v_0, dl.k, dl.d
    theta_v, theta_out, omega_out = dl.theta_v, dl.theta_out, dl.omega_out
    accel, wheel_speed, T_o_t = wheel_trajectory()
    # Eq:To: T_o = k (theta_out - theta_v) + d (theta_out' - theta_v'), differentiated in t
    to_rhs = dl.no_jerk_reduction().to_equation.rhs
    rate = sp.diff(to_rhs, t)
    on = {sp.Derivative(theta_v, (t, 2)): accel, sp.Derivative(theta_v, t): wheel_speed,
          sp.Derivative(theta_out, (t, 2)): sp.Derivative(omega_out, t),
          sp.Derivative(theta_out, t): omega_out}
    ode = sp.Eq(sp.diff(T_o_t, t), rate.xreplace(on))
    dl._require(not ode.rhs.atoms(sp.Function) - {omega_out},
                f"the differentiated Eq:To depends on omega_out only, got {ode.rhs}")
    sol = sp.dsolve(ode, omega_out, ics={omega_out.subs(t, 0): v_0 / r_w})
    w_out = sp.expand(sol.rhs)
    dl._require(sp.expand((ode.rhs - ode.lhs).xreplace({omega_out: w_out}).doit()) == 0,
                "omega_out(t) satisfies the ODE")
    dl._require(sp.expand(w_out.subs(t, 0) - v_0 / r_w) == 0, "omega_out(0) = v_0/r_w")
    lead = sp.expand(w_out - wheel_speed)
    kp = sp.Symbol("k_pos", positive=True)
    dp = sp.Symbol("d_pos", positive=True)
    tp = sp.Symbol("t_pos", positive=True)
    stiff = wheel_speed + sp.limit(lead.subs({k: kp, d: dp, t: tp}), kp, sp.oo)
    dl._require(sp.expand(stiff - wheel_speed) == 0,
                "a stiff driveline: the output shaft follows the wheel")
    dl._require(sp.expand(lead.subs(j, 0)) == 0, "j = 0 gives Eq:tpoutt back")
    return ConstantJerk(accel, wheel_speed, T_o_t, ode, w_out, lead, sp.expand(stiff))


@cache
def theorem1_power_constant_jerk() -> sp.Expr:
    """``P_m(t_tr; j)``: Theorem 1's motor power at the end of the torque phase (the C-form's
    ``theorem1["P_m"]``, Eq:Pttr) on the constant-jerk trajectory of the stiff model, in the
    C-form constants, ``v_0``, ``a_0``, ``j``, ``t_tr``, the vehicle's ``m``, ``r_w`` and a
    constant ``T_v``. The final drive F maps the wheel to the output shaft
    (``w_out = F theta_v'``, the wheel load enters the C-form as ``T_o / F``)."""
    cj = constant_jerk_reduction()
    at = {dl.t: t_tr}
    F = th.F
    wheel = cj.omega_out_stiff.xreplace(at)
    subs = {th.w_out: F * wheel, th.dw_out: F * cj.accel.xreplace(at),
            th.T_o: cj.output_torque.xreplace(at).xreplace({dl.I_v: dl.m * dl.r_w ** 2})}
    P = th.theorem1_power_in(sp.Integer(0)).xreplace(subs)  # T_A = 0 at gear-A speed
    dl._require(sp.Poly(sp.expand(P), j).degree() == 2, "P_m(t_tr; j) is quadratic in j")
    return P


def least_constant_jerk_theorem1(values: dict) -> tuple[float, ...]:
    """The real roots J >= 0 of ``P_m(t_tr; -J) = P_max`` at ``values`` (symbol name ->
    number: the C-form constants, ``v_0``, ``a_0``, ``t_tr``, ``m``, ``r_w``, ``T_v``,
    ``P_max``), smallest first: the least constant jerk level through the torque phase of a
    one-way upshift where ``P_m(t_tr; 0) > P_max``."""
    P = theorem1_power_constant_jerk().xreplace({j: -J})
    names = {s.name: s for s in P.free_symbols | {P_max}}
    num = sp.expand((P - P_max).xreplace({names[k]: sp.Float(v) for k, v in values.items()
                                          if k in names}))
    dl._require(num.free_symbols <= {J}, f"every constant given, left {num.free_symbols}")
    roots = sp.Poly(num, J).nroots()
    return tuple(sorted(float(sp.re(r)) for r in roots
                        if abs(sp.im(r)) < 1e-9 and sp.re(r) >= 0))


j_out, dT_o = sp.symbols("j_out dT_o", real=True)


@cache
def cform_output_trajectory() -> dict[sp.Symbol, sp.Expr]:
    """The C-form's output state (``w_out``, ``dw_out``, ``T_o``) at time ``t`` on the
    constant-jerk trajectory of the stiff model, from :func:`constant_jerk_reduction`: the
    final drive maps the wheel to the output shaft (``w_out = F theta_v'``), ``w_out0``,
    ``a_out`` and ``j_out`` are the output shaft's speed, acceleration and jerk at t = 0,
    ``T_o`` the wheel load at t = 0 and ``dT_o`` its rate."""
    # the stiff limit of constant_jerk_reduction (the output shaft follows the wheel), taken
    # from the wheel's trajectory directly: the compliant dsolve and its limit cost more than
    # the rest of the C-form's derivation, which every `gearsym derive` runs
    _, wheel_speed, output_torque = wheel_trajectory()
    F, r_w = th.F, dl.r_w
    scale = {dl.v_0: r_w * th.w_out0 / F, a_0: r_w * th.a_out / F, j: r_w * j_out / F,
             dl.t: th.t}
    w = sp.expand(F * wheel_speed.xreplace(scale))
    dl._require(r_w not in w.free_symbols, "w_out(t) in output-shaft quantities only")
    rate = sp.diff(output_torque, dl.t)
    dl._require(sp.diff(rate, dl.t) == 0, "T_o(t) affine in t")
    dl._require(sp.expand(rate - dl.I_v * j / r_w) == 0, "dT_o/dt = I_v j / r_w")
    return {th.w_out: w, th.dw_out: sp.diff(w, th.t), th.T_o: th.T_o + dT_o * th.t}


@cache
def theorem1_constant_jerk() -> dict[str, sp.Expr]:
    """Theorem 1 (Eq:Pttr, the C-form's ``theorem1``) at ``t = t_tr`` on the constant-jerk
    trajectory: the motor torque ``T_m`` (affine in the jerk) and power ``P_m`` (quadratic)
    at the end of the torque phase, the input at gear-A speed and ``T_A = 0``."""
    traj = cform_output_trajectory()
    T1 = th.theorems().theorem1
    out = {k: sp.expand(T1[k].xreplace(traj)) for k in ("T_m", "P_m")}
    dl._require(sp.Poly(out["P_m"], j_out, dT_o).total_degree() == 2, "P_m quadratic in j")
    return out


@dataclass(frozen=True)
class JerkSync:
    """Theorem 3's inertia phase (on-coming element open, ``T_m`` constant) on the
    constant-jerk trajectory.

    rhs       w_in' (the C-form's ``open_B``), linear in w_in, quadratic in t
    k         the decay rate -d(w_in')/d(w_in) (positive for a damped motor)
    omega_in  w_in(t) by dsolve with w_in(0) = w_in0 (k > 0)
    residual  f(t) = w_in(t) - r_B w_out(t): zero at synchronisation with gear B
    T_A       the off-going torque that holds the output on the trajectory (``open_B``)
    """

    rhs: sp.Expr
    k: sp.Expr
    omega_in: sp.Expr
    residual: sp.Expr
    T_A: sp.Expr


@cache
def theorem3_constant_jerk() -> JerkSync:
    """Solve Theorem 3's inertia phase (Eq:thm3tppm, Eq:thm3adapt) with the output on the
    constant-jerk trajectory; checked against the no-jerk :class:`gearsym.symbolic.theorems.
    Sync` at ``j_out = dT_o = 0``."""
    t = th.t
    traj = cform_output_trajectory()
    ob = th.theorems().open_B
    rhs = sp.expand(ob["dw_in"].xreplace(traj))
    k = sp.factor(-sp.diff(rhs, th.w_in))
    forcing = sp.expand(rhs + k * th.w_in)
    dl._require(th.w_in not in forcing.free_symbols, "w_in' linear in w_in")
    poly = sp.Poly(forcing, t)
    dl._require(poly.degree() <= 2, "the inertia phase's forcing is quadratic in t")
    p = [sp.factor(poly.coeff_monomial(t ** n)) for n in range(3)]
    W = sp.Function("W", real=True)
    P0, P1, P2 = sp.symbols("P0 P1 P2", real=True)
    kp = sp.Symbol("k", positive=True)
    ode = sp.Eq(W(t).diff(t), P0 + P1 * t + P2 * t ** 2 - kp * W(t))
    sol = sp.dsolve(ode, W(t), ics={W(0): th.w_in0}).rhs
    dl._require(sp.simplify(sol.diff(t) - ode.rhs.xreplace({W(t): sol})) == 0,
                "w_in(t) solves the inertia-phase ODE")
    dl._require(sp.simplify(sol.subs(t, 0) - th.w_in0) == 0, "w_in(0) = w_in0")
    omega = sol.xreplace({P0: p[0], P1: p[1], P2: p[2], kp: k})
    f = omega - th.r_B * traj[th.w_out]
    _same_as_no_jerk(f.xreplace({j_out: 0, dT_o: 0}), th.theorems().sync)
    T_A = ob["T_A"].xreplace(traj).xreplace({th.w_in: omega})
    return JerkSync(rhs, k, omega, f, T_A)


def _same_as_no_jerk(f: sp.Expr, sync: th.Sync) -> None:
    """``f`` at zero jerk against the no-jerk Sync form, at rational values of every symbol
    (the two are identities in them; an exact check on the full expressions is slow)."""
    regular = sync.f0 + sync.f1 * th.t * th.phi1(-sync.k * th.t) \
        + sync.f2 * th.t ** 2 * th.phi2(-sync.k * th.t)
    syms = sorted((f.free_symbols | regular.free_symbols), key=str)
    for seed in (1, 2):
        vals = {s: sp.Rational(((seed * 7919 + 104729 * i) % 97) + 3, 37 + i)
                for i, s in enumerate(syms)}
        a, b = (sp.N(e.xreplace(vals).rewrite(sp.exp), 30) for e in (f, regular))
        dl._require(abs(a - b) <= 1e-20 * (1 + abs(b)),
                    "zero jerk gives Theorem 3's no-jerk inertia phase back")


def cform_functions() -> list[tuple[str, str, dict[str, sp.Expr], tuple[sp.Symbol, ...]]]:
    """``(name, doc, outputs, state)`` of the constant-jerk functions that codegen renders
    into the generated C-form module (NumPy and C) beside the no-jerk ones."""
    sync = theorem3_constant_jerk()
    traj = cform_output_trajectory()
    return [
        ("jerk_output", "The output shaft's speed and acceleration and the wheel load at time t "
         "on the constant-jerk trajectory of a stiff driveline (Theorem 2's speed phase and "
         "transfer under a constant jerk).",
         {"w_out": traj[th.w_out], "dw_out": traj[th.dw_out], "T_o": traj[th.T_o]},
         (th.w_out0, th.a_out, j_out, th.T_o, dT_o, th.t)),
        ("jerk_theorem1", "Theorem 1 (Eq:Pttr) on the constant-jerk trajectory: motor torque "
         "and power at t = t_tr, the input at gear-A speed and T_A = 0.",
         theorem1_constant_jerk(),
         (th.w_out0, th.a_out, j_out, th.T_o, dT_o, th.t)),
        ("jerk_sync", "Theorem 3's inertia phase (T_B = 0, T_m constant) on the constant-"
         "jerk trajectory, k > 0: synchronisation residual f = w_in - r_B w_out (zero at "
         "gear-B speed; affine in j_out and dT_o), input speed, output-shaft speed and the "
         "off-going torque, at time t.",
         {"f": sync.residual, "w_in": sync.omega_in, "w_out": traj[th.w_out],
          "T_A": sync.T_A},
         (th.w_in0, th.w_out0, th.a_out, j_out, th.T_m, th.T_o, dT_o, th.t)),
    ]
