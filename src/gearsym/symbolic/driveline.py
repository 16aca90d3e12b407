"""The generic vehicle and driveline model of the paper's section 2.1, derived with SymPy.

Nothing here is typed in as a final result. The road load is built from its three forces
(Eq:forces), the equations of motion from free-body torque lists (Eq:gen1-Eq:gen3), and the
no-jerk results are obtained from them by substitution, differentiation and ``dsolve``
(Eq:To, Eq:kd, Eq:tpoutt, Definition 1 def:no-jerk, Eq:gen11-Eq:gen12). Every step checks
what it derived and raises ``RuntimeError`` if SymPy produced something else.

Symbols are ``real=True``, the project's convention, so ``T_m``, ``T_o``, ``t``, ``I_m``,
``I_out``, ``c_m`` and ``c_o`` are the same objects as in ``gearsym.model`` and in the
topology files. Angles are functions of ``t``; ``omega_out`` and ``omega_v`` are the shaft
and wheel speeds ``theta_out'`` and ``theta_v'``, introduced to solve for them.

The paper does not state the air density or gravity; gearsym uses ``AIR_DENSITY`` = 1.2
kg/m^3 and ``GRAVITY`` = 9.81 m/s^2.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import sympy as sp

AIR_DENSITY = 1.2  # kg/m^3, not given in the paper
GRAVITY = 9.81  # m/s^2, not given in the paper

_real = {"real": True}
# Vehicle (Eq:forces)
m, r_w, A_f, C_d, C_r = sp.symbols("m r_w A_f C_d C_r", **_real)
rho, g, alpha, v = sp.symbols("rho g alpha v", **_real)
# Driveline (Eq:gen1-Eq:gen3)
I_m, I_out, I_v = sp.symbols("I_m I_out I_v", **_real)
c_m, c_o, k, d = sp.symbols("c_m c_o k d", **_real)
T_m, T_in, T_out, T_o, T_v = sp.symbols("T_m T_in T_out T_o T_v", **_real)
# No-jerk trajectory: prescribed acceleration, initial speed, time; omega_0 is an
# arbitrary initial output-shaft speed, used for the general solution.
a_r, v_0, t, omega_0 = sp.symbols("a_r v_0 t omega_0", **_real)

theta_m = sp.Function("theta_m", **_real)(t)
theta_out = sp.Function("theta_out", **_real)(t)
theta_v = sp.Function("theta_v", **_real)(t)
omega_out = sp.Function("omega_out", **_real)(t)
omega_v = sp.Function("omega_v", **_real)(t)

#: The equivalent vehicle inertia on the wheel coordinate, I_v = m r_w^2 (section 2.1).
EQUIVALENT_INERTIA = sp.Eq(I_v, m * r_w**2)


def _require(condition: bool, what: str) -> None:
    if not condition:
        raise RuntimeError(f"gearsym.driveline: derivation check failed: {what}")


def _d(f: sp.Expr, n: int = 1) -> sp.Expr:
    return sp.Derivative(f, (t, n))


def _tidy(expr: sp.Expr, keys: Iterable[sp.Expr]) -> sp.Expr:
    """``expr`` collected on ``keys`` with each coefficient factored (same value, checked)."""
    parts = sp.collect(sp.expand(expr), list(keys), evaluate=False)
    tidy = sp.Add(*(key * sp.factor(coeff) for key, coeff in parts.items()))
    _require(sp.expand(tidy - expr) == 0, f"rearranging {expr}")
    return tidy


def road_load() -> sp.Expr:
    """T_v, the road-load torque on the wheel, as an expression in v (Eq:forces).

    The aerodynamic drag, tire rolling resistance and gravity forces, projected on the wheel
    coordinate through the wheel radius: ``T_v = r_w (F_aero + F_tire + F_slope)``.
    """
    forces = {
        "aero": rho * A_f * C_d * v**2 / 2,
        "tire": m * g * C_r * sp.cos(alpha),
        "slope": m * g * sp.sin(alpha),
    }
    return r_w * sp.Add(*forces.values())


def _coupling_torque() -> sp.Expr:
    """Torque the lumped driveline stiffness k and damping d pass from output shaft to wheel."""
    return k * (theta_out - theta_v) + d * (_d(theta_out) - _d(theta_v))


def _free_bodies() -> tuple[tuple[str, sp.Symbol, sp.Expr, tuple[sp.Expr, ...]], ...]:
    """(body, inertia, angle, external torques) for the three rotating bodies (fig. 1)."""
    coupling = _coupling_torque()
    return (
        ("motor", I_m, theta_m, (T_m, -c_m * _d(theta_m), -T_in)),
        ("output shaft", I_out, theta_out, (T_out, -c_o * _d(theta_out), -coupling)),
        ("vehicle", I_v, theta_v, (coupling, -T_v)),
    )


def driveline_equations() -> tuple[sp.Eq, sp.Eq, sp.Eq]:
    """The equations of motion Eq:gen1, Eq:gen2, Eq:gen3: ``I theta'' = sum of torques``.

    Each body's equation is Newton's law for rotation over its free-body torques; the
    spring-damper torque acts with opposite signs on the output shaft and the vehicle.
    """
    motor, shaft, vehicle = (sp.Eq(inertia * _d(angle, 2), sp.Add(*torques))
                             for _, inertia, angle, torques in _free_bodies())
    return motor, shaft, vehicle


@dataclass(frozen=True)
class NoJerkReduction:
    """The no-jerk reduction of the driveline model, every field derived.

    constraint          theta_v'' = a_r/r_w and theta_v' = (a_r t + v_0)/r_w (its integral)
    to_equation         Eq:To, Eq:gen3 with T_o = I_v theta_v'' + T_v substituted
    kd_equation         Eq:kd, the time derivative of Eq:To (T_o constant)
    ode                 Eq:kd with the constraint, as a linear ODE in omega_out = theta_out'
    solution            its ``dsolve`` solution with omega_out(0) = v_0/r_w
    omega_out           the right-hand side of ``solution`` (Eq:tpoutt)
    general_solution    the ``dsolve`` solution with omega_out(0) = omega_0 (depends on k, d)
    twist               Eq:To along the solution: the shaft wind-up theta_out - theta_v
    output_torque       Definition 1: T_o = I_v a_r/r_w + T_v
    output_torque_vehicle  the same with I_v = m r_w^2 and T_v from Eq:forces
    reduced             Eq:gen11, Eq:gen12
    """

    constraint: tuple[sp.Eq, sp.Eq]
    to_equation: sp.Eq
    kd_equation: sp.Eq
    ode: sp.Eq
    solution: sp.Eq
    omega_out: sp.Expr
    general_solution: sp.Eq
    twist: sp.Eq
    output_torque: sp.Eq
    output_torque_vehicle: sp.Expr
    reduced: tuple[sp.Eq, sp.Eq]


def _no_k_d(expr: sp.Basic) -> bool:
    return not ({k, d} & expr.free_symbols)


@functools.cache
def no_jerk_reduction() -> NoJerkReduction:
    """Impose the no-jerk constraint on Eq:gen1-Eq:gen3 and solve (section 2.1).

    Steps: theta_v'' = a_r/r_w is integrated with theta_v'(0) = v_0/r_w; Eq:gen3 with
    T_v = T_o - I_v theta_v'' is solved for T_o (Eq:To); Eq:To is differentiated with T_o
    constant (Eq:kd); the constraint and omega_out = theta_out' turn Eq:kd into a first-order
    linear ODE, solved by ``dsolve`` with omega_out(0) = v_0/r_w (Eq:tpoutt), in which k and
    d drop out; Definition 1 and Eq:gen11-Eq:gen12 follow by substitution.
    """
    gen1, gen2, gen3 = driveline_equations()

    # The no-jerk constraint and its integral.
    accel = a_r / r_w
    wheel = sp.dsolve(sp.Eq(_d(omega_v), accel), omega_v, ics={omega_v.subs(t, 0): v_0 / r_w})
    wheel_speed = sp.factor(wheel.rhs)
    constraint = (sp.Eq(_d(theta_v, 2), accel), sp.Eq(_d(theta_v), wheel_speed))

    # Eq:To: T_o = I_v theta_v'' + T_v, i.e. T_v = T_o - I_v theta_v'', into Eq:gen3.
    solved = sp.solve(gen3.subs(T_v, T_o - I_v * _d(theta_v, 2)), T_o)
    _require(len(solved) == 1, f"Eq:gen3 has one solution for T_o, got {solved}")
    to_equation = sp.Eq(T_o, sp.collect(sp.expand(solved[0]), [k, d]))
    _require(sp.expand(to_equation.rhs - _coupling_torque()) == 0,
             "Eq:To is T_o = k(theta_out - theta_v) + d(theta_out' - theta_v')")

    # Eq:kd: T_o is constant (a symbol), so its time derivative is zero.
    kd_equation = sp.Eq(sp.diff(to_equation.lhs, t), sp.diff(to_equation.rhs, t))
    _require(kd_equation.lhs == 0, "d T_o/dt = 0")

    # The constraint, and omega_out = theta_out', in Eq:kd (exact structural match).
    on_trajectory = {
        _d(theta_v, 2): constraint[0].rhs,
        _d(theta_v): constraint[1].rhs,
        _d(theta_out, 2): _d(omega_out),
        _d(theta_out): omega_out,
    }
    kd_on = kd_equation.rhs.xreplace(on_trajectory)
    _require(not kd_on.atoms(sp.Function) - {omega_out},
             f"Eq:kd depends only on omega_out after substitution, got {kd_on}")
    rate = sp.solve(kd_on, _d(omega_out))
    _require(len(rate) == 1, "Eq:kd is linear in omega_out'")
    forcing, feedback = sp.expand(rate[0]).as_independent(omega_out)
    ode = sp.Eq(_d(omega_out) - feedback, _tidy(forcing, [k]))

    solution = sp.dsolve(ode, omega_out, ics={omega_out.subs(t, 0): v_0 / r_w})
    omega_out_t = sp.factor(solution.rhs)
    _require(_no_k_d(omega_out_t), f"k and d drop out of omega_out(t), got {omega_out_t}")
    _require(sp.simplify(ode.lhs.subs(omega_out, omega_out_t).doit() - ode.rhs) == 0,
             "omega_out(t) satisfies the ODE")
    general = sp.dsolve(ode, omega_out, ics={omega_out.subs(t, 0): omega_0})
    decays = sorted(general.rhs.atoms(sp.exp), key=sp.default_sort_key)
    general_solution = sp.Eq(general.lhs, _tidy(general.rhs, decays))

    # Along the solution, Eq:To fixes the shaft wind-up.
    speeds = {_d(theta_out): omega_out_t, _d(theta_v): constraint[1].rhs}
    held = to_equation.xreplace(speeds)
    wound = sp.solve(held, theta_out)
    _require(len(wound) == 1, "Eq:To fixes theta_out - theta_v on the no-jerk trajectory")
    twist = sp.Eq(theta_out - theta_v, sp.expand(wound[0] - theta_v))

    # Definition 1: T_o = I_v theta_v'' + T_v on the trajectory.
    output_torque = sp.Eq(T_o, (I_v * _d(theta_v, 2) + T_v).xreplace(on_trajectory))
    output_torque_vehicle = output_torque.rhs.xreplace(
        {EQUIVALENT_INERTIA.lhs: EQUIVALENT_INERTIA.rhs, T_v: road_load()})

    # Eq:gen11-12: the motor equation is untouched; Eq:To (0 = rhs - lhs) added to Eq:gen2
    # replaces the spring-damper torque by T_o.
    gen12 = sp.Eq(gen2.lhs, sp.expand(gen2.rhs + (to_equation.rhs - to_equation.lhs)))
    _require(_no_k_d(gen12), f"k and d drop out of Eq:gen12, got {gen12}")

    return NoJerkReduction(
        constraint=constraint,
        to_equation=to_equation,
        kd_equation=kd_equation,
        ode=ode,
        solution=sp.Eq(solution.lhs, omega_out_t),
        omega_out=omega_out_t,
        general_solution=general_solution,
        twist=twist,
        output_torque=output_torque,
        output_torque_vehicle=output_torque_vehicle,
        reduced=(gen1, gen12),
    )


_TORQUE_ARGS = (m, r_w, A_f, C_d, C_r, rho, g, alpha, v, a_r)


@functools.cache
def _output_torque_function() -> Callable[..., float]:
    expr = no_jerk_reduction().output_torque_vehicle
    _require(expr.free_symbols <= set(_TORQUE_ARGS), f"T_o in vehicle parameters, got {expr}")
    return sp.lambdify(_TORQUE_ARGS, expr, modules="math")


def output_torque(m: float, r_w: float, A_f: float, C_d: float, C_r: float, rho: float,
                  g: float, alpha: float, v: float, a_r: float) -> float:
    """T_o = m r_w a_r + T_v in N m (Definition 1 with I_v = m r_w^2 and Eq:forces), SI units.

    ``alpha`` is the road slope in radians, ``v`` the speed (m/s) at which the road load is
    taken constant, ``a_r`` the prescribed acceleration (m/s^2).
    """
    return float(_output_torque_function()(m, r_w, A_f, C_d, C_r, rho, g, alpha, v, a_r))


def _plain(expr: sp.Basic) -> sp.Basic:
    """Angles and speeds as plain symbols: theta_out(t) -> theta_out, its derivatives with
    primes (theta_out', theta_out''), for display only."""
    names = {}
    for f in (theta_m, theta_out, theta_v, omega_out, omega_v):
        name = f.func.__name__
        names[_d(f, 2)] = sp.Symbol(name + "''", **_real)
        names[_d(f)] = sp.Symbol(name + "'", **_real)
        names[f] = sp.Symbol(name, **_real)
    return expr.xreplace(names)


def _line(eq: sp.Eq) -> str:
    return f"{sp.sstr(_plain(eq.lhs))} = {sp.sstr(_plain(eq.rhs))}"


def _section(title: str, lines: Iterable[str]) -> list[str]:
    return [title] + [f"    {line}" for line in lines] + [""]


def describe() -> str:
    """The section 2.1 equations as derived, as plain ASCII text (``gearsym equations``)."""
    gen1, gen2, gen3 = driveline_equations()
    r = no_jerk_reduction()
    ode_label = "Output-shaft ODE, Eq:kd with the constraint and omega_out = theta_out':"
    out = [
        "Generic vehicle and driveline model (Beaudoin & Boulet, section 2.1), derived by",
        "gearsym. Notation: x' = dx/dt, x'' = d^2x/dt^2. Angles theta_m (motor), theta_out",
        "(transmission output shaft), theta_v (wheel, v = r_w theta_v'); omega_out =",
        "theta_out'. SI units; alpha is the road slope in radians.",
        "",
    ]
    out += _section("Road load on the wheel (Eq:forces):", [_line(sp.Eq(T_v, road_load()))])
    out += _section("Equations of motion (Eq:gen1, Eq:gen2, Eq:gen3):",
                    [_line(gen1), _line(gen2), _line(gen3), _line(EQUIVALENT_INERTIA)])
    out += _section("No-jerk constraint (a_r constant, T_v constant during the shift):",
                    [_line(c) for c in r.constraint])
    out += _section("Eq:To (Eq:gen3 with T_o = I_v*theta_v'' + T_v):", [_line(r.to_equation)])
    out += _section("Eq:kd (time derivative of Eq:To, T_o constant):", [_line(r.kd_equation)])
    out += _section(ode_label, [_line(r.ode)])
    out += _section("Solution with omega_out(0) = v_0/r_w (Eq:tpoutt):", [_line(r.solution)])
    out += _section("General solution with omega_out(0) = omega_0 (k and d stay):",
                    [_line(r.general_solution)])
    out += _section("Shaft wind-up on the no-jerk trajectory (Eq:To):", [_line(r.twist)])
    out += _section("No-jerk gearshift (Definition 1):",
                    [_line(sp.Eq(theta_out.diff(t), r.omega_out)), _line(r.constraint[1]),
                     _line(r.output_torque),
                     _line(sp.Eq(T_o, r.output_torque_vehicle))])
    out += _section("Reduced model (Eq:gen11, Eq:gen12):", [_line(e) for e in r.reduced])
    out += [f"Not given in the paper; gearsym uses rho = {AIR_DENSITY} kg/m^3 and "
            f"g = {GRAVITY} m/s^2."]
    return "\n".join(out) + "\n"
