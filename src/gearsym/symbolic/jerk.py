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

What is not carried through (a stated gap, docs/certify.md): sufficiency with j != 0
(Theorem 1's proof uses that every term of Eq:Pmax peaks at t_tr, which a negative j can
break before t_tr but not at it, where the power is checked), Theorems 2 and 3 and the braking
shift under a constant jerk, and a generated (NumPy/C) form of these expressions.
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
def constant_jerk_reduction() -> ConstantJerk:
    """Impose ``theta_v'' = (a_0 + j t)/r_w`` on Eq:gen1-Eq:gen3 and solve (the module's
    steps 1-4)."""
    t, r_w, v_0, I_v, T_v, k, d = dl.t, dl.r_w, dl.v_0, dl.I_v, dl.T_v, dl.k, dl.d
    theta_v, theta_out, omega_out, omega_v = dl.theta_v, dl.theta_out, dl.omega_out, dl.omega_v
    accel = (a_0 + j * t) / r_w
    wheel = sp.dsolve(sp.Eq(sp.Derivative(omega_v, t), accel), omega_v,
                      ics={omega_v.subs(t, 0): v_0 / r_w})
    wheel_speed = sp.expand(wheel.rhs)
    dl._require(sp.simplify(sp.diff(wheel_speed, t) - accel) == 0, "theta_v'' = a_r(t)/r_w")
    T_o_t = sp.expand(I_v * accel + T_v)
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
