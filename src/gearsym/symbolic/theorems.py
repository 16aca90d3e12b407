"""The no-jerk theorems, built by SymPy on the reduced model of a single-transition shift.

The link after :mod:`gearsym.model`. Every shift of every topology reduces to the same C-form
(Eq:DBTcom1-2), so the theorems are derived once, on that form with symbolic coefficients,

    I_in  w_in'  = C1 X + C2 Y + C3 T_A + C4 T_B
    I_out w_out' = C5 X + C6 Y + C7 T_A + C8 T_B,
    X = T_m - d11 w_in - d12 w_out,   Y = -T_o/F - d21 w_in - d22 w_out,

by solving it for the two quantities each gearshift phase leaves free, exactly as the paper's
planetary adaptations do (section 4.2). :func:`shift_constants` gives, for one shift of one
topology, the closed forms to substitute: C1..C8 from the model, the damping matrix D, the
final drive F, the gear ratios r_A, r_B (input/output speed with the off-going, resp.
on-coming, element locked) and the slip gains k_A, k_B (``slip = k (w_in - r w_out)``).

``T_A`` is the element only gear A engages (off-going), ``T_B`` the one only gear B engages
(on-coming). The no-jerk output (Definition def:no-jerk) enters through ``w_out``, ``dw_out``
and the wheel load ``T_o``. docs/theorems.md has the derivations and the paper's slips.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from .model import ShiftModel

_R = {"real": True}
C1, C2, C3, C4, C5, C6, C7, C8 = COEFFS = sp.symbols("C1:9", **_R)
I_in, I_out, F = sp.symbols("I_in I_out F", positive=True)
d11, d12, d21, d22 = sp.symbols("d11 d12 d21 d22", **_R)
r_A, r_B, k_A, k_B = sp.symbols("r_A r_B k_A k_B", **_R)
CONSTANTS = (*COEFFS, I_in, I_out, d11, d12, d21, d22, F, r_A, r_B, k_A, k_B)

w_in, w_out, dw_in, dw_out = sp.symbols("w_in w_out dw_in dw_out", **_R)
T_m, T_o, T_A, T_B, t = sp.symbols("T_m T_o T_A T_B t", **_R)
w_in0, w_out0, a_out = sp.symbols("w_in0 w_out0 a_out", **_R)  # w_out(t) = w_out0 + a_out t


def equations() -> tuple[sp.Expr, sp.Expr]:
    """The generic C-form as two residuals that vanish on the motion."""
    X = T_m - d11 * w_in - d12 * w_out
    Y = -T_o / F - d21 * w_in - d22 * w_out
    return (C1 * X + C2 * Y + C3 * T_A + C4 * T_B - I_in * dw_in,
            C5 * X + C6 * Y + C7 * T_A + C8 * T_B - I_out * dw_out)


def solve_for(unknowns: tuple[sp.Symbol, sp.Symbol],
              known: dict[sp.Symbol, sp.Expr] | None = None) -> dict[str, sp.Expr]:
    """Solve the (linear) C-form for two unknowns after substituting ``known``."""
    eqs = [sp.expand(e.xreplace(known or {})) for e in equations()]
    sol = sp.solve(eqs, list(unknowns), dict=True)
    if len(sol) != 1:
        raise ArithmeticError(f"the C-form cannot be solved for {unknowns}")
    return {str(u): sp.factor(sol[0][u]) for u in unknowns}


@dataclass(frozen=True)
class Condition:
    """A sign condition a sufficiency proof relies on: ``expr > 0`` must hold."""

    name: str
    expr: sp.Expr
    meaning: str


class phi1(sp.Function):
    """``(exp(x) - 1)/x``, continued by 1 at x = 0 (entire)."""

    is_real = True

    @classmethod
    def eval(cls, x):
        if x.is_zero:
            return sp.Integer(1)
        return None

    def _eval_rewrite_as_exp(self, x, **kwargs):
        return (sp.exp(x) - 1) / x


class phi2(sp.Function):
    """``(exp(x) - 1 - x)/x**2``, continued by 1/2 at x = 0 (entire)."""

    is_real = True

    @classmethod
    def eval(cls, x):
        if x.is_zero:
            return sp.Rational(1, 2)
        return None

    def _eval_rewrite_as_exp(self, x, **kwargs):
        return (sp.exp(x) - 1 - x) / x**2


@dataclass(frozen=True)
class Sync:
    """Theorem 3's inertia phase: on-coming element open, T_m constant, w_out linear in t.

    ``omega_in`` is w_in(t) in closed form (Eq:thm3tpm generalised), written with the entire
    functions phi1, phi2 so that it holds for every decay rate ``k >= 0``, undamped included.
    Synchronisation with gear B is ``f(t) = 0`` with

        f(t) = f0 + f1 t phi1(-k t) + f2 t^2 phi2(-k t)

    (f0 = f(0), f1 = f'(0), f2 = f''(0) + k f'(0)); for k = 0 it is the quadratic
    f0 + f1 t + f2 t^2/2. For k > 0 it is ``c0 + c1 t + c2 exp(-k t)`` (Eq:thm3,
    Eq:thm3adapt), with ``c0, c1, c2`` given in f0, f1, f2, k by ``lambert`` (the symbols
    ``F0, F1, F2, K``), and its roots are ``t = W_b(z)/k - c0/c1``,
    ``z = -(k c2/c1) exp(k c0/c1)``, on the Lambert W branches b = 0 and b = -1.
    """

    omega_in: sp.Expr
    f0: sp.Expr
    f1: sp.Expr
    f2: sp.Expr
    k: sp.Expr
    lambert: dict[str, sp.Expr]


F0, F1, F2, K = sp.symbols("f0 f1 f2 k", real=True)


@dataclass(frozen=True)
class Theorems:
    """The closed forms of every phase, in the generic C-form constants.

    - ``stuck_A``, ``stuck_B``: T_m and the element torque with gear A (resp. B) engaged.
    - ``theorem1``: T_m, T_B and P_m at the end of the torque phase with the input still at
      gear-A speed and T_A = 0 (Eq:Pttr and its planetary adaptation).
    - ``open_B``: w_in' and T_A with the on-coming element open (T_B = 0): the speed phase of
      Theorem 2, the inertia phase of Theorem 3.
    - ``transfer``: w_in' and T_B for a given T_A (torque phase of Theorem 2).
    - ``released_A``: w_in' and T_B with T_A = 0 (inertia phase after an upshift's transfer).
    - ``vertices``: Theorem 3's inertia phase with the on-coming element free to slip: the
      vertices of the admissible actuations' polygon (the output equation holding, T_m at a
      bound ``T_m``, T_A and T_B at zero or of their slip's sign): ``open`` (T_B = 0: T_A and
      w_in'), ``early`` (T_A = 0: T_B and w_in'), ``held`` (T_A = T_B = 0: T_m and w_in').
    """

    stuck_A: dict[str, sp.Expr]
    stuck_B: dict[str, sp.Expr]
    theorem1: dict[str, sp.Expr]
    open_B: dict[str, sp.Expr]
    transfer: dict[str, sp.Expr]
    released_A: dict[str, sp.Expr]
    vertices: dict[str, sp.Expr]
    sync: Sync
    conditions: tuple[Condition, ...]


@cache
def theorems() -> Theorems:
    """Derive every theorem expression on the generic C-form (done once, cached)."""
    in_A = {w_in: r_A * w_out, dw_in: r_A * dw_out}
    in_B = {w_in: r_B * w_out, dw_in: r_B * dw_out}
    stuck_A = solve_for((T_m, T_A), {**in_A, T_B: 0})
    stuck_B = solve_for((T_m, T_B), {**in_B, T_A: 0})
    end = solve_for((T_m, T_B), {**in_A, T_A: 0})
    theorem1 = {**end, "P_m": sp.factor(r_A * w_out * end["T_m"])}
    open_B = solve_for((dw_in, T_A), {T_B: 0})
    transfer = solve_for((dw_in, T_B))
    released_A = {k: sp.factor(v.xreplace({T_A: 0})) for k, v in transfer.items()}
    on_early = solve_for((dw_in, T_A))  # on-coming torque given, off-going modulated
    # on-coming torque given, off-going at zero (the held-torque law's bound), motor modulated
    on_early_held = solve_for((dw_in, T_m), {T_A: 0})
    # Orientation (docs/theorems.md): T_A, T_B and k_A, k_B are in the file's a/b; a
    # friction element's torque has the sign of its slip, so sign(k) turns a derivative with
    # respect to the file's torque into one with respect to the torque the element transmits
    # in the physical direction of the phase (input above gear-A speed for the off-going,
    # input below gear-B speed for the on-coming element). Every condition is then
    # invariant under swapping a and b.
    s_A, s_B = sp.sign(k_A), sp.sign(k_B)
    conditions = (
        Condition("power_peaks_at_release",
                  sp.factor(-sp.diff(theorem1_power_in(T_A), T_A) / (r_A * w_out)) * s_A,
                  "-sign(k_A) (C3 - C4 C7/C8)/(C1 - C4 C5/C8) > 0: the motor power of the "
                  "torque phase is largest when the off-going element, which transmits "
                  "torque in its locking direction, is released, T_A = 0 (Theorem 1 "
                  "sufficiency, section 4.2.1)"),
        Condition("transfer_slows_input", sp.factor(sp.diff(transfer["dw_in"], T_A)) * s_A,
                  "sign(k_A) d(w_in')/dT_A > 0: handing torque from the off-going element "
                  "(which transmits it in the direction of its slip, input above gear-A "
                  "speed) to the on-coming one decelerates the input, so Delta_S < Delta_M "
                  "(Theorem 2)"),
        Condition("motor_drives_input_B_open", sp.factor(sp.diff(open_B["dw_in"], T_m)),
                  "d(w_in')/dT_m > 0 with the on-coming element open: the motor can drive the "
                  "speed phase (Theorem 2) and the inertia phase (Theorem 3)"),
        Condition("early_on_coming_slows_input",
                  sp.factor(sp.diff(on_early["dw_in"], T_B)) * s_B,
                  "sign(k_B) d(w_in')/dT_B > 0: engaging the on-coming element before "
                  "synchronisation, where its slip and so its torque have the sign of -k_B "
                  "(input below gear-B speed), only slows the input (Theorem 3 sufficiency)"),
        # Scaled by C5^2 > 0 (the derivative has C5 in its denominator) so that it stays
        # finite where the motor torque does not move the off-going torque (C5 = 0, the dct:
        # there nothing is held, the condition is 0 and never consulted).
        Condition("early_on_coming_slows_held_input",
                  sp.factor(sp.diff(on_early_held["dw_in"], T_B) * C5**2) * s_B,
                  "sign(k_B) d(w_in')/dT_B > 0 with T_A = 0 and T_m modulated: where the "
                  "held-torque law holds the motor below T_max so that the off-going element "
                  "does not drive, engaging the on-coming element early (its torque of the "
                  "sign of -k_B) and raising the motor torque to keep T_A = 0 still slows the "
                  "input, so Theorem 3's 'never synchronises' covers it (scaled by C5^2 > 0; "
                  "0 where T_m does not move T_A and nothing is held)"),
    )
    held = solve_for((dw_in, T_m), {T_A: 0, T_B: 0})
    vertices = {"T_A_open": open_B["T_A"], "dw_in_open": open_B["dw_in"],
                "T_B_early": released_A["T_B"], "dw_in_early": released_A["dw_in"],
                "T_m_held": held["T_m"], "dw_in_held": held["dw_in"]}
    return Theorems(stuck_A, stuck_B, theorem1, open_B, transfer, released_A, vertices,
                    _sync(open_B["dw_in"]), conditions)


def theorem1_power_in(T_off: sp.Expr) -> sp.Expr:
    """Motor power in the torque phase at gear-A speed for an off-going torque T_off
    (Eq:Pmax and its planetary adaptation)."""
    sol = solve_for((T_m, T_B), {w_in: r_A * w_out, dw_in: r_A * dw_out, T_A: T_off})
    return r_A * w_out * sol["T_m"]


def _sync(dw_in_open: sp.Expr) -> Sync:
    """Solve the inertia-phase ODE and bring synchronisation with gear B to a form regular in
    the decay rate k (and to Lambert form for k > 0).

    With w_out linear in t the ODE is ``w_in' = p + q t - k w_in``; it is solved by ``dsolve``
    on those three symbols for k > 0 and for k = 0, the regular form is checked against both
    (and against the limit k -> 0 of the first), then p, q and k are substituted.
    """
    W = sp.Function("W", real=True)
    p, q = sp.symbols("p q", real=True)
    k = sp.Symbol("k", positive=True)
    rhs = sp.expand(dw_in_open.xreplace({w_out: w_out0 + a_out * t, dw_out: a_out}))
    k_expr = sp.factor(-sp.diff(rhs, w_in))  # decay rate of the homogeneous solution
    q_expr = sp.factor(sp.diff(rhs, t))
    p_expr = sp.factor(rhs.xreplace({t: 0, w_in: 0}))
    if sp.expand(p_expr + q_expr * t - k_expr * w_in - rhs) != 0:
        raise ArithmeticError("the inertia-phase ODE is not linear with constant coefficients")
    damped = sp.dsolve(sp.Eq(W(t).diff(t), p + q * t - k * W(t)), W(t),
                       ics={W(0): w_in0}).rhs
    undamped = sp.dsolve(sp.Eq(W(t).diff(t), p + q * t), W(t), ics={W(0): w_in0}).rhs
    f = damped - r_B * (w_out0 + a_out * t)  # zero at synchronisation with gear B
    f0 = sp.factor(f.subs(t, 0))
    f1 = sp.factor(sp.diff(f, t).subs(t, 0))
    f2 = sp.factor((sp.diff(f, t, 2) + k * sp.diff(f, t)).subs(t, 0))
    regular = f0 + f1 * t * phi1(-k * t) + f2 * t**2 * phi2(-k * t)
    if sp.simplify((regular - f).rewrite(sp.exp)) != 0:
        raise ArithmeticError("the regular form of the inertia phase does not match dsolve")
    k0 = regular.subs(k, 0)
    for other in (undamped - r_B * (w_out0 + a_out * t), sp.limit(f, k, 0)):
        if sp.expand(k0 - other) != 0:
            raise ArithmeticError("the undamped inertia phase is not the limit k -> 0")
    c1 = F2 / K
    c2 = (F2 / K - F1) / K
    c0 = F0 - c2
    lam = {"c0": c0, "c1": c1, "c2": c2, "z": -(K * c2 / c1) * sp.exp(K * c0 / c1)}
    if sp.simplify((c0 + c1 * t + c2 * sp.exp(-K * t)
                    - regular.xreplace({f0: F0, f1: F1, f2: F2, k: K})
                    .xreplace({k: K})).rewrite(sp.exp)
                   .xreplace({F0: f0, F1: f1, F2: f2, K: k})) != 0:
        raise ArithmeticError("the inertia-phase solution is not c0 + c1 t + c2 exp(-k t)")
    w1 = sp.factor(sp.diff(damped, t).subs(t, 0))
    w2 = sp.factor((sp.diff(damped, t, 2) + k * sp.diff(damped, t)).subs(t, 0))
    omega = w_in0 + w1 * t * phi1(-k * t) + w2 * t**2 * phi2(-k * t)
    if sp.simplify((omega - damped).rewrite(sp.exp)) != 0:
        raise ArithmeticError("the regular form of w_in(t) does not match dsolve")
    values = {p: p_expr, q: q_expr, k: k_expr}
    f0, f1, f2 = (sp.factor(sp.expand(c.xreplace(values))) for c in (f0, f1, f2))
    w1, w2 = (sp.factor(sp.expand(c.xreplace(values))) for c in (w1, w2))
    omega = w_in0 + w1 * t * phi1(-k_expr * t) + w2 * t**2 * phi2(-k_expr * t)
    return Sync(omega, f0, f1, f2, k_expr, lam)


def shift_constants(sm: ShiftModel) -> dict[sp.Symbol, sp.Expr]:
    """The generic C-form constants of one shift, as closed forms in its topology's parameters.
    """
    top = sm.topology

    def ratio_and_gain(element: str) -> tuple[sp.Expr, sp.Expr]:
        e = top.element(element)
        sa, sb = (sm.speed.get(x, (sp.Integer(0), sp.Integer(0))) for x in (e.a, e.b))
        s_in, s_out = sa[0] - sb[0], sa[1] - sb[1]  # slip = omega_a - omega_b
        return sp.factor(-s_out / s_in), sp.factor(s_in)

    (rA, kA), (rB, kB) = ratio_and_gain(sm.element_a), ratio_and_gain(sm.element_b)
    D = sm.damping_matrix
    values = dict(zip(COEFFS, (sm.coefficients[f"C{i}"] for i in range(1, 9))))
    values.update({I_in: top.input.inertia, I_out: top.output.inertia, d11: D[0, 0],
                   d12: D[0, 1], d21: D[1, 0], d22: D[1, 1], F: top.final_drive,
                   r_A: rA, r_B: rB, k_A: kA, k_B: kB})
    return values
