"""Theorem 3: a power-on downshift; the inertia phase under the largest admissible motor
torque synchronises (Eq:thm3, Eq:thm3adapt by Lambert W where the motor stays at T_max;
integrated at T_avail(w), held where the off-going element would drive, elsewhere)."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..generated import cform
from ..runtime import sync_residual, sync_time
from .adapters import affine, call, conditions, failed_conditions, no_verdict
from .ode import dopri, first_zero, hermite, next_step
from .types import Motor, Scenario, Shift, Verdict
from .vertex_law import applies as vertex_applies
from .vertex_law import pick, vertex_law

#: Theorem 3's sign conditions (section 4.2.3; gearsym.generated.cform.CONDITIONS).
PREMISES = ("motor_drives_input_B_open", "early_on_coming_slows_input")
#: The premise of Theorem 3's necessity where the held-torque law holds the motor at the
#: off-going element's zero torque: there an early on-coming torque might let the motor
#: torque rise (docs/theorem3.md, "Early on-coming torque on coupled models").
HELD_PREMISE = "early_on_coming_slows_held_input"


_BLOCK = 32768  # scenarios at a time: temporaries stay in cache, few Python-level calls


def _plan(sh: Shift, motor: Motor) -> dict:
    """The per-shift part of Theorem 3 at T_m = T_max, once: the sync coefficients' gains in
    (w_out0, a_out, T_o) and the off-going torque's along the inertia phase, all exact
    from SymPy (``cform.*_affine``)."""
    g = call(cform.sync_coefficients_affine, sh.consts)
    r_A, r_B = sh.consts["r_A"], sh.consts["r_B"]
    p = {}
    for c in ("f0", "f1", "f2"):
        p[c] = (g[c] + g[f"{c}/T_m"] * motor.T_max, g[f"{c}/w_in0"] * r_A + g[f"{c}/w_out0"],
                g[f"{c}/a_out"], g[f"{c}/T_o"])
    p["k"] = g["k"]
    # sign * T_A(t) = alpha + beta t + gamma f(t) on the inertia phase (_brakes_along)
    sign = np.sign(sh.consts["k_A"])  # w_in rises above gear-A speed: slip has sign(k_A)
    T0, ga = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"),
                    {"dw_out": 0.0, "T_o": 0.0})
    gd = affine(cform.open_B, sh.consts, "T_A", ("dw_out", "T_o"),
                {"w_in": 0.0, "w_out": 0.0, "T_m": 0.0})[1]
    p["alpha"] = (sign * (T0 + ga[2] * motor.T_max), sign * (ga[0] * r_B + ga[1]),
                  sign * gd[0], sign * gd[1])
    p["gamma"] = sign * ga[0]
    return p


def _affine_in(gains: tuple, xs: tuple) -> np.ndarray:
    """gains[0] + sum(gains[i + 1] xs[i]), skipping the exact zeros SymPy gave (f0 is
    (r_A - r_B) w_out0 alone, f2 proportional to a_out)."""
    out = np.full(xs[0].shape, gains[0])
    for g, x in zip(gains[1:], xs):
        if g:
            out += g * x
    return out


def _closed_form_block(p: dict, w_out0, a_out, T_o):
    """Theorem 3's closed form at T_max on a block: f0, f1, f2, t_s (nan where it never
    synchronises) and whether the off-going element only brakes along it."""
    f = [_affine_in(p[c], (w_out0, a_out, T_o)) for c in ("f0", "f1", "f2")]
    t = sync_time(*f, p["k"])
    synced = np.flatnonzero(np.isfinite(t))
    admissible = np.ones(t.shape, dtype=bool)
    if len(synced):
        x = [v[synced] for v in (*f, w_out0, a_out, T_o, t)]
        admissible[synced] = _brakes_along(p, *x)
    return f, t, admissible


def early_on_coming_may_help(sh: Shift) -> bool:
    """Whether, where the held-torque law holds the motor at the off-going element's zero
    torque, an early on-coming torque could speed the input: the shift fails
    :data:`HELD_PREMISE` and its on-coming element is a friction one (a slipping one-way
    element carries no torque, Eq:torqueOWC)."""
    return not sh.on_kind.startswith("one-way") and not conditions(sh)[HELD_PREMISE] > 0


def theorem3_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o,
                   max_sync_time: float | None = None) -> dict:
    """Theorem 3 over arrays of scenarios, from gear-A speed, with the largest admissible
    motor torque through the inertia phase.

    The one admissibility logic of Theorem 3 (``check``, ``trajectory``, the figures, the
    map). The paper's closed form at T_m = T_max (Eq:thm3adapt) decides where its premises
    provably hold along it (``closed_form``): the motor stays torque limited (the output
    does not slow down, so the motor speed stays below the sync speed w_sync, and
    T_max w_sync <= P_max) and the off-going friction element only brakes (``admissible``).
    Elsewhere the inertia phase is integrated (:func:`held_torque_batch`) under
    :func:`held_torque_law`, the largest admissible torque at every instant:
    T_avail(w) = min(T_max, P_max/w) (power-limited above the corner speed), lowered where
    the off-going element would otherwise have to drive. Where T_max itself never
    synchronises nothing does (T_avail <= T_max; docs/theorem3.md).

    Returns arrays ``t_s`` (s, nan where the motor never synchronises),
    ``t_s_closed_form`` (at T_max), ``w_sync`` (rad/s), ``w_peak`` (the highest motor speed
    of the inertia phase), ``feasible`` (what ``check`` says is feasible), ``no_verdict``
    (``check`` gives none: ``drives`` or ``undecided``, the held-torque integration spent
    its :data:`HELD_MAX_STEPS` steps), ``closed_form``, ``torque_limited`` (the motor at
    T_max throughout: the paper's premise), ``admissible`` (T_max keeps the off-going
    element braking), ``held_torque`` (N m, the motor torque at the start where the
    integrated law starts below T_max, else nan), ``drives`` (no torque the law allows keeps
    the off-going element braking along the phase: the premise that fails) and ``applies``,
    the per-shift sign conditions :func:`theorem3` decides with (where False, ``check``
    gives no verdict whatever the arrays say), ``held_at_zero`` (the integrated law held the
    motor at the off-going element's zero torque somewhere) and ``faster_possible`` (there,
    and the shift fails :data:`HELD_PREMISE`: an early on-coming torque may synchronise
    sooner, so an infeasible outcome, or one slower than ``max_sync_time``, is not proved)
    and ``early``: those points decided instead by the vertex law (the on-coming element
    free to slip, :mod:`.vertex_law`, where it applies), the fastest inertia phase there;
    where it does not apply such a point is no verdict, counted in ``no_verdict``. The closed
    form runs in blocks that stay in cache.
    """
    applies = not failed_conditions(conditions(sh), PREMISES)
    p = _plan(sh, motor)
    args = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (w_out0, a_out, T_o)))
    shape = args[0].shape
    flat = [np.ravel(x) for x in args]
    n = flat[0].size
    co = {c: np.empty(n) for c in ("f0", "f1", "f2")}
    t_closed = np.empty(n)
    admissible = np.empty(n, dtype=bool)
    r_B = sh.consts["r_B"]
    with np.errstate(all="ignore"):
        for i in range(0, n, _BLOCK):
            j = slice(i, i + _BLOCK)
            f, t_closed[j], admissible[j] = _closed_form_block(p, *(x[j] for x in flat))
            co["f0"][j], co["f1"][j], co["f2"][j] = f
        synced = np.isfinite(t_closed)
        w_closed = r_B * (flat[0] + flat[1] * t_closed)
        torque_limited = ~synced | ((flat[1] >= 0) & (motor.T_max * w_closed <= motor.P_max))
    closed = ~synced | (admissible & torque_limited)
    if p["k"] < 0:  # sync_time's closed form is for k >= 0: integrate (docs/theorem3.md)
        closed[:] = False
    t_s, w_peak = t_closed.copy(), w_closed.copy()
    held, drives = np.full(n, np.nan), np.zeros(n, dtype=bool)
    undecided, at_zero = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    rest = np.flatnonzero(~closed)
    if len(rest):  # the largest admissible torque, integrated for those points together
        out = held_torque_batch(sh, motor, *(x[rest] for x in flat), full=True)
        t_s[rest], w_peak[rest], drives[rest] = out["t_s"], out["w_peak"], ~out["brakes"]
        undecided[rest] = out["undecided"]
        at_zero[rest] = out["held_at_zero"]
        drives[rest] &= ~out["undecided"]
        held[rest] = np.where(out["T_start"] < motor.T_max, out["T_start"], np.nan)
    with np.errstate(invalid="ignore"):
        w_sync = np.where(np.isfinite(t_s), r_B * (flat[0] + flat[1] * t_s), np.nan)
        w_peak = np.where(np.isfinite(t_s), np.maximum(w_peak, w_sync), np.nan)
        feasible = np.isfinite(t_s) & ~drives & (w_peak <= motor.w_max)
    # Where the law held the motor at the off-going element's zero torque and an early
    # on-coming torque would then speed the input, the law is not the fastest phase: its
    # "infeasible" (no sync, over speed, too slow) is not proved; its "feasible" stands.
    # There the vertex law (the on-coming element free to slip) decides where it applies.
    faster = at_zero & ~drives & ~undecided & early_on_coming_may_help(sh)
    slow = np.zeros(n, dtype=bool) if max_sync_time is None else t_s > max_sync_time
    early = faster & (~feasible | slow)
    if early.any() and vertex_applies(sh):
        e = np.flatnonzero(early)
        out = held_torque_batch(sh, motor, *(x[e] for x in flat), full=True, early=True)
        t_s[e], drives[e], undecided[e] = out["t_s"], ~out["brakes"], out["undecided"]
        drives[e] &= ~out["undecided"]
        held[e] = np.where(out["T_start"] < motor.T_max, out["T_start"], np.nan)
        with np.errstate(invalid="ignore"):
            w_sync[e] = np.where(np.isfinite(t_s[e]), r_B * (flat[0][e] + flat[1][e] * t_s[e]),
                                 np.nan)
            w_peak[e] = np.where(np.isfinite(t_s[e]), np.maximum(out["w_peak"], w_sync[e]),
                                 np.nan)
        feasible[e] = np.isfinite(t_s[e]) & ~drives[e] & (w_peak[e] <= motor.w_max)
        faster[e] = False
    else:
        early[:] = False

    def out_(x):
        x = x.reshape(shape)
        return x if x.shape else x[()]
    co = {c: out_(v) for c, v in co.items()}
    co["k"] = p["k"] + 0 * co["f0"]
    return {"t_s": out_(t_s), "t_s_closed_form": out_(t_closed), "w_sync": out_(w_sync),
            "w_peak": out_(w_peak), "feasible": out_(feasible),
            "no_verdict": out_(drives | undecided | faster & ~feasible),
            "undecided": out_(undecided), "faster_possible": out_(faster),
            "held_at_zero": out_(at_zero), "early": out_(early),
            "closed_form": out_(closed), "torque_limited": out_(torque_limited),
            "admissible": out_(admissible), "held_torque": out_(held),
            "drives": out_(drives), "applies": applies, "coefficients": co}


def _brakes_along(p: dict, f0, f1, f2, w_out0, a_out, T_o, t_s):
    """Whether the slipping off-going friction element only brakes (its torque has the sign
    of its slip) along the closed-form inertia phase at T_max, on [0, t_s] (t_s finite).

    On the inertia phase w_in(t) = r_B w_out(t) + f(t) (``runtime.sync_residual``), and the
    off-going torque of ``open_B`` is affine in w_in and w_out, so
    h(t) = sign * T_A(t) = alpha + beta t + gamma f(t). Its second derivative
    gamma (f2 - k f1) exp(-k t) has one sign, so its minimum on [0, t_s] is at an end or at
    its one stationary point, where f'(t) = -beta/gamma; f'(t) = f1 + u E(t) with
    u = f2 - k f1 and E(t) = (1 - exp(-k t))/k, so t* = -log1p(-k y)/k, y = (-beta/gamma -
    f1)/u (t* = y at k = 0). Regular in k >= 0: no damping is no special case.
    """
    k, gamma = p["k"], p["gamma"]
    a0, a_w, a_a, a_T = p["alpha"]
    alpha = a0 + a_w * w_out0 + a_a * a_out + a_T * T_o
    beta = a_w * a_out
    # f(0) = f0, and f(t_s) = 0 at the root: only the stationary point needs f itself
    lowest = np.minimum(alpha + gamma * f0, alpha + beta * t_s)
    u = f2 - k * f1
    if gamma != 0:
        y = (-beta / gamma - f1) / np.where(u != 0, u, np.nan)
        ky = k * y
        t_star = np.where(np.abs(ky) < 1e-8, y * (1 + ky / 2),
                          -np.log1p(-ky) / (k if k != 0 else 1.0))
        inside = np.flatnonzero((t_star > 0) & (t_star < t_s))
        if len(inside):
            a_, b_, ts = alpha[inside], beta[inside], t_star[inside]
            at_star = a_ + b_ * ts + gamma * sync_residual(f0[inside], f1[inside], f2[inside],
                                                           k, ts)[0]
            lowest[inside] = np.minimum(lowest[inside], at_star)
    return lowest >= -1e-9 * (1 + np.abs(alpha))


#: The premise of the strategy that the motor torque cannot restore (``premise_failed``).
BRAKES = "off_going_element_brakes"


def theorem3(sh: Shift, sc: Scenario, motor: Motor,
             max_sync_time: float | None = None) -> Verdict:
    """Theorem 3: the inertia phase under the largest admissible motor torque synchronises
    with gear B within the motor's speed limit (Eq:thm3adapt, Lambert W, where the motor
    stays at T_max; integrated at T_avail(w) elsewhere: :func:`theorem3_batch`)."""
    v = Verdict(sh.arch, sh.name, None, "3", "")
    cond = conditions(sh)
    v.conditions = cond
    failed = failed_conditions(cond, PREMISES)  # theorem3_batch's ``applies``
    if failed:  # no inertia phase to integrate
        return no_verdict(v, failed)
    b = theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, max_sync_time)
    co = b["coefficients"]
    early = bool(b["early"])
    closed = float(b["t_s_closed_form"])
    t_s = None if not np.isfinite(b["t_s"]) else float(b["t_s"])
    adapted = not bool(b["admissible"])
    by_closed_form = bool(b["closed_form"])
    v.values = {"sync_time_s": t_s,
                "inertia_phase": ("torque limit T_max throughout: closed form (Eq:thm3adapt)"
                                  if by_closed_form else "torque limit T_avail(w) (the largest "
                                  "admissible motor torque), integrated")}
    if early:
        v.values["inertia_phase"] = ("the largest input acceleration over the admissible "
                                     "actuations, the on-coming element free to slip (the "
                                     "vertex law), integrated")
    if bool(b["undecided"]):
        v.values["not_decided_after_steps"] = HELD_MAX_STEPS
        v.reason = (f"not decided: the inertia phase under the largest admissible motor torque "
                    f"took {HELD_MAX_STEPS} integration steps without reaching gear-B speed or "
                    f"the {HELD_HORIZON:g} s horizon (a stiff or switching phase: steps far "
                    "below a millisecond), so gearsym gives no verdict rather than integrate "
                    "without bound.")
        return v
    if bool(b["drives"]):
        v.values["premise_failed"] = BRAKES
        v.reason = ("no verdict: the premise that the slipping off-going friction element "
                    "only brakes (off_going_element_brakes, sign(k_A) T_A >= 0) fails along "
                    "the inertia phase under every motor torque the limits allow, so Theorem "
                    "3's strategy does not apply.")
        return v
    if not by_closed_form:
        v.values["sync_time_closed_form_s"] = closed if np.isfinite(closed) else None
    faster = bool(b["faster_possible"])
    if adapted and not (early and np.isnan(b["held_torque"])):  # (the vertex law at T_max)
        v.values["motor_torque_limited_to_Nm"] = float(b["held_torque"])
    if by_closed_form and t_s is not None:
        def f(t: float) -> float:
            return float(sync_residual(co["f0"], co["f1"], co["f2"], co["k"], t)[0])

        lo = 0.0 if f(0.0) != 0 else 1e-12
        try:  # the cross-check of the Lambert W branch: the first sign change of f
            v.values["sync_time_brentq_s"] = brentq(f, lo, t_s * (1 + 1e-9) + 1e-12,
                                                    xtol=1e-12)
        except ValueError:
            v.values["sync_time_brentq_s"] = None
    if faster and (t_s is None or float(b["w_peak"]) > motor.w_max):
        v.values["premise_failed"] = HELD_PREMISE
        v.reason = ("no verdict: with the on-coming element open and the motor held where the "
                    "off-going element only brakes, the motor "
                    + ("never synchronises" if t_s is None else
                       "synchronises only above its speed limit")
                    + f"; but an early on-coming torque lets the motor torque rise and speeds "
                    f"the input on this coupled model ({HELD_PREMISE} fails), so that does "
                    "not prove the shift impossible.")
        return v
    if t_s is None:
        v.feasible = False
        v.reason = ("at the torque limit the motor never reaches gear-B speed while the output "
                    "follows the no-jerk trajectory: no no-jerk downshift.")
        if early:
            v.reason = ("with the largest input acceleration any admissible actuation gives "
                        "(the motor within its limits, the off-going element only braking, "
                        "the on-coming one free to brake early: the vertex law) the input "
                        "never reaches gear-B speed while the output follows the no-jerk "
                        "trajectory: no no-jerk downshift.")
        elif adapted:
            v.reason = ("at T_max the off-going element would have to drive the input, which "
                        "a friction element cannot; with the motor torque held where it only "
                        "brakes, the motor never synchronises: no no-jerk downshift.")
        elif not by_closed_form:
            v.reason = ("with the largest torque its limits allow (T_max, P_max/w above the "
                        "corner speed) the motor never reaches gear-B speed while the output "
                        "follows the no-jerk trajectory: no no-jerk downshift.")
        return v
    w_sync, w_peak = float(b["w_sync"]), float(b["w_peak"])
    v.values["sync_speed_rad_s"] = w_sync
    if w_peak > w_sync:
        v.values["peak_motor_speed_rad_s"] = w_peak
    gear_b = sh.name.split(":")[1]
    if w_peak > motor.w_max:
        v.feasible = False
        v.reason = (f"the motor would synchronise only above its speed limit "
                    f"({w_peak:.1f} > {motor.w_max:.1f} rad/s).")
    elif max_sync_time is not None and t_s > max_sync_time:
        v.feasible = False
        v.reason = f"the motor synchronises after {t_s:.3f} s, longer than {max_sync_time} s."
    else:
        v.feasible = True
        v.reason = (f"at the torque limit the motor synchronises with gear {gear_b} after "
                    f"t_s = {t_s:.3f} s.")
        if early:
            v.reason = (f"the motor synchronises with gear {gear_b} after t_s = {t_s:.3f} s, "
                        "the on-coming element braking early where the off-going one would "
                        "otherwise hold the motor torque down (the vertex law: the largest "
                        "input acceleration of the admissible actuations).")
        elif adapted:
            v.reason = (f"the motor synchronises with gear {gear_b} after "
                        f"t_s = {t_s:.3f} s, with its torque held below T_max where the "
                        "off-going friction element would otherwise have to drive the input "
                        "(coupled model, beyond the paper's closed form).")
        elif not by_closed_form:
            v.reason = (f"with the largest torque its limits allow (T_max, P_max/w above the "
                        f"corner speed) the motor synchronises with gear {gear_b} after "
                        f"t_s = {t_s:.3f} s (inertia phase integrated: beyond the "
                        "torque-limited region of the paper's closed form).")
        if not by_closed_form and w_peak >= motor.w_max * (1 - 2 * HOLD_MARGIN):
            v.reason += (" The motor is held at its speed limit until the slowing output "
                         "brings gear-B speed down to it.")
    return v


def held_torque(T_A, w, gain: float, sign: float, motor: Motor):
    """The law of :func:`held_torque_law` itself, for scalars or arrays: T_max where the
    off-going torque at T_max, ``T_A``, has the sign of the slip (``sign``), else the torque
    that zeroes it, T_max - T_A / ``gain`` (gain = dT_A/dT_m; where it is 0 the motor torque
    does not move T_A and nothing is held); never above T_avail(w) = min(T_max, P_max/w),
    so power-limited above the corner speed."""
    if gain == 0:
        held = np.full(np.shape(T_A), motor.T_max)
    else:
        held = np.where(sign * T_A < 0, motor.T_max - T_A / gain, motor.T_max)
    out = np.minimum(held, motor.T_avail(w))
    return out if np.ndim(out) else float(out)


def held_torque_law(sh: Shift, motor: Motor, w_out0: float, a_out: float, T_o: float):
    """Theorem 3's inertia-phase motor torque law (the one ``check``, ``trajectory`` and the
    batch use): the largest admissible motor torque, T_avail(w) = min(T_max, P_max/w),
    lowered where it would make the off-going friction element carry torque against its slip
    (drive instead of brake; the torque then is the one that zeroes it), and, where the
    output slows down, the torque that holds the input at n_max once it gets there (the
    gear-B speed then comes down to it). Returns (T_m(t, w_in), w_in'(t, w_in)). Where the
    motor torque does not move the off-going torque (gain 0, the dct) the law is T_avail(w)
    and whether the element only brakes is a property of the trajectory
    (``held_torque_batch``'s ``brakes``)."""
    fixed = {"dw_out": a_out, "T_o": T_o}
    c0, g = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), fixed)
    d0, h = affine(cform.open_B, sh.consts, "dw_in", ("w_in", "w_out", "T_m"), fixed)
    sign = np.sign(sh.consts["k_A"])  # slip_A = k_A (w_in - r_A w_out), w_in above gear A

    w_cap = motor.w_max * (1 - HOLD_MARGIN)

    def T_m_of(t: float, w: float) -> float:
        T_A = c0 + g[0] * w + g[1] * (w_out0 + a_out * t) + g[2] * motor.T_max
        T = float(held_torque(T_A, w, g[2], sign, motor))
        if a_out < 0 and w >= w_cap and h[2] != 0:  # hold the input below n_max
            T_hold = -(d0 + h[0] * w + h[1] * (w_out0 + a_out * t)) / h[2]
            T = max(min(T, T_hold), -motor.T_avail(w))
        return T

    def dw_in(t: float, w: float) -> float:
        return d0 + h[0] * w + h[1] * (w_out0 + a_out * t) + h[2] * T_m_of(t, w)

    return T_m_of, dw_in


def held_torque_sync(sh: Shift, motor: Motor, w_out0: float, a_out: float, T_o: float,
                     horizon: float = 60.0):
    """The inertia phase under :func:`held_torque_law` for one scenario, integrated by SciPy
    (``solve_ivp``) from gear-A speed until gear-B speed: the independent reference that
    :func:`held_torque_batch` (what the checks run) and the C are tested against. Returns
    (t_s or None, the motor torque at the start)."""
    T_m_of, dw_in = held_torque_law(sh, motor, w_out0, a_out, T_o)
    r_A, r_B = sh.consts["r_A"], sh.consts["r_B"]

    def sync(t, y):
        return y[0] - r_B * (w_out0 + a_out * t)
    sync.terminal, sync.direction = True, 1

    sol = solve_ivp(lambda t, y: [dw_in(t, y[0])], (0.0, horizon), [r_A * w_out0],
                    events=[sync], rtol=1e-10, atol=1e-9, max_step=0.01)
    t_new = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    return t_new, T_m_of(0.0, r_A * w_out0)


HELD_RTOL, HELD_ATOL = 1e-10, 1e-9  # the scalar held_torque_sync's
#: Where the output slows down, the law holds the input at n_max (1 - HOLD_MARGIN) until the
#: gear-B speed comes down to it (docs/theorem3.md, "the speed limit").
HOLD_MARGIN = 1e-6
#: Largest step of the held-torque phase. The law's kinks (the corner speed, the off-going
#: torque reaching zero, the hold at n_max) are located by halving the step that crosses one
#: (down to HELD_KINK_STEP), so the step is limited only to sample the off-going torque's
#: sign (``brakes``) finely enough, at its ends and its midpoint; not at all where that
#: torque is affine in time (independent of w_in and T_m, as on the dct).
HELD_MAX_STEP = 0.5  # s
HELD_SYNC_STEP = 1e-3  # s, longest step the synchronisation is located in (its cubic: 1e-13)
HELD_KINK_STEP = 1e-7  # s, the shortest step halving stops at (its error is below atol)
HELD_MAX_KINKS = 64  # kinks located per point; past them (a chattering law) steps of:
HELD_CHATTER_STEP = 0.01  # s
HELD_HORIZON = 60.0  # s, beyond which the input never synchronises (held_torque_sync's too)
#: Dormand-Prince steps (accepted or rejected) one point's inertia phase may take: the horizon
#: takes a few hundred (the C's 10 ms steps 6,000); a point still integrating after this many
#: (a stiff phase, steps of nanoseconds) is not decided (``undecided``), never a hang (issue
#: 19 item 5). The C runtime's GEARSYM_MAX_STEPS is the same.
HELD_MAX_STEPS = 20_000


def held_torque_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o,
                      horizon: float = HELD_HORIZON, full: bool = False,
                      max_steps: int | None = None, early: bool = False):
    """:func:`held_torque_sync` for arrays of scenarios at once: the inertia phase under
    :func:`held_torque_law` (the largest admissible motor torque) from gear-A speed until
    gear-B speed, integrated for every point together (Dormand-Prince with a step per point,
    the crossing located on the step's Hermite interpolant).

    Returns (t_s, nan where it does not synchronise within the horizon; the motor torque at
    the start). With ``full`` a dict of those (``t_s``, ``T_start``) and, along the phase
    (at the start, every accepted step and the synchronisation), ``brakes`` (the off-going
    friction element's torque keeps the sign of its slip: Theorem 3's admissibility; false
    where no motor torque the law allows keeps it so), ``w_peak`` (the highest motor
    speed, rad/s) and ``undecided`` (the point spent ``max_steps`` Dormand-Prince steps,
    accepted or rejected, before it synchronised or reached the horizon: t_s nan, not
    decided) and ``held_at_zero`` (at one of those points the law held the motor below
    T_avail(w) at the torque that zeroes the off-going torque). With ``early`` the law is
    :func:`.vertex_law.vertex_law`'s instead (the on-coming element free to slip; where
    :func:`.vertex_law.applies`): ``brakes`` is then false where no actuation is admissible
    and ``held_at_zero`` is false."""
    names = ("w_in", "w_out", "T_m", "dw_out", "T_o")
    a0, ga = affine(cform.open_B, sh.consts, "T_A", names)
    d0, gd = affine(cform.open_B, sh.consts, "dw_in", names)
    w_out0, a_out, T_o = (np.ravel(np.asarray(x, dtype=float)) for x in
                          np.broadcast_arrays(w_out0, a_out, T_o))
    sign = np.sign(sh.consts["k_A"])  # slip_A = k_A (w_in - r_A w_out), w_in above gear A
    r_A, r_B, T_max = sh.consts["r_A"], sh.consts["r_B"], motor.T_max
    cA = a0 + ga[3] * a_out + ga[4] * T_o + ga[2] * T_max  # T_A at T_max, but for w_in, w_out
    cD = d0 + gd[3] * a_out + gd[4] * T_o

    w_cap = motor.w_max * (1 - HOLD_MARGIN)

    def off_going(j, t, w):  # (T_A at T_max, the law's motor torque)
        T_A = cA[j] + ga[0] * w + ga[1] * (w_out0[j] + a_out[j] * t)
        T = held_torque(T_A, w, ga[2], sign, motor)
        at = (a_out[j] < 0) & (w >= w_cap)  # slowing output: hold the input below n_max
        if at.any() and gd[2] != 0:
            T_hold = -(cD[j] + gd[0] * w + gd[1] * (w_out0[j] + a_out[j] * t)) / gd[2]
            T = np.where(at, np.maximum(np.minimum(T, T_hold), -motor.T_avail(w)), T)
        return T_A, T

    def branch(j, t, w):  # which expression the law's torque is: changes only at its kinks
        T_A = cA[j] + ga[0] * w + ga[1] * (w_out0[j] + a_out[j] * t)
        code = np.zeros(len(j), dtype=np.int8)  # T_max
        held = np.full(len(j), T_max)
        if ga[2] != 0:
            zeroes = sign * T_A < 0
            held = np.where(zeroes, T_max - T_A / ga[2], T_max)
            code[zeroes] = 1  # the torque that zeroes T_A
        power = motor.P_max < T_max * w
        avail = np.where(power, motor.P_max / np.where(power, w, 1.0), T_max)
        code[(avail < held) & power] = 2  # P_max / w
        code[(avail < held) & ~power] = 0
        T = np.minimum(held, avail)
        at = (a_out[j] < 0) & (w >= w_cap)
        if at.any() and gd[2] != 0:
            T_hold = -(cD[j] + gd[0] * w + gd[1] * (w_out0[j] + a_out[j] * t)) / gd[2]
            code[at & (T_hold < T)] = 3  # holding n_max
            low = np.minimum(T, T_hold)
            code[at & (-avail > low) & power] = 4
            code[at & (-avail > low) & ~power] = 5
        return code

    def torque(j, t, w):
        return off_going(j, t, w)[1]

    def rhs(j, t, w):
        return cD[j] + gd[0] * w + gd[1] * (w_out0[j] + a_out[j] * t) + gd[2] * torque(j, t, w)

    def brake(j, t, w):  # sign * T_A under the law, its scale, the motor held at T_A = 0
        T_A, T = off_going(j, t, w)
        at_zero = (ga[2] != 0) & (sign * T_A < 0) & (T < motor.T_avail(w))
        T_A = T_A + ga[2] * (T - T_max)
        return sign * T_A, np.abs(T_A) + np.abs(ga[2] * T), at_zero

    if early:
        branch, torque, rhs, brake = _vertex_parts(sh, motor, w_out0, a_out, T_o, w_cap)
    # Where w_in' = F(t, w_in) under the law is nonincreasing in t and in w_in (every branch
    # of the law: T_max, P_max / w; the off-going torque independent of w_in and T_m, as on
    # the dct; the output not slowing down), F stays below max(F now, 0) once it is below
    # r_B w_out' (it can rise only while negative, and only up to 0): a motor behind gear-B
    # speed and slower than it then never synchronises, and the integration stops there.
    mono = ga[0] == 0 and ga[2] == 0 and gd[0] <= 0 and gd[2] >= 0 and not early
    hopeless = mono & (a_out >= 0) & (gd[1] * a_out <= 0)
    longest = horizon if ga[0] == 0 and ga[2] == 0 and not early else HELD_MAX_STEP
    n = len(w_out0)
    everyone = np.arange(n)
    w = r_A * w_out0
    T_start = torque(everyone, np.zeros(n), w)
    low, scale, at_zero = brake(everyone, np.zeros(n), w)
    w_peak = w.copy()
    t = np.zeros(n)
    d = rhs(everyone, t, w)
    h = np.full(n, 1e-3)
    t_s = np.full(n, np.nan)
    active = np.ones(n, dtype=bool)
    max_steps = HELD_MAX_STEPS if max_steps is None else max_steps
    steps = 0  # every active point takes one step attempt a round
    undecided = np.zeros(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        code = branch(everyone, t, w)
        kinks = np.zeros(n, dtype=np.int32)
        while active.any():
            if steps >= max_steps:  # the budget spent: not decided
                undecided[active] = True
                break
            steps += 1
            live = np.flatnonzero(active)
            tt, ww, dd = t[live], w[live], d[live]
            cap = np.where(kinks[live] < HELD_MAX_KINKS, longest, HELD_CHATTER_STEP)
            hh = np.minimum(np.minimum(h[live], cap), horizon - tt)
            w_new, d_new, err = dopri(lambda ts, ws, j=live: rhs(j, ts, ws), tt, ww, dd, hh,
                                      HELD_RTOL, HELD_ATOL)
            h[live] = next_step(hh, err)
            active[live[~np.isfinite(err)]] = False  # the C's: it never synchronises
            acc = err <= 1.0
            # A step across a kink of the law is halved until it is short (its error, of the
            # order of the step squared times the jump in w'', is then far below atol).
            code_new = branch(live, tt + hh, w_new)
            across = acc & (code_new != code[live])
            halve = across & (hh > HELD_KINK_STEP) & (kinks[live] < HELD_MAX_KINKS)
            h[live[halve]] = hh[halve] / 2
            kinks[live[across & ~halve]] += 1
            acc &= ~halve
            # The crossing is located on the step's cubic interpolant: a long step across it
            # is cut to end just past it, so the interpolant is as accurate as at short steps.
            # A crossing that touches gear-B speed and turns back inside the step counts too
            # (a near-tangent synchronisation): its first zero on the cubic (first_zero).
            ra = r_B * a_out[live]
            gap0 = ww - r_B * (w_out0[live] + a_out[live] * tt)
            gap1 = w_new - r_B * (w_out0[live] + a_out[live] * (tt + hh))
            s = np.full(len(live), np.nan)
            s[acc] = first_zero(gap0[acc], dd[acc] - ra[acc], gap1[acc], d_new[acc] - ra[acc],
                                hh[acc])
            long_ = np.isfinite(s) & (hh > HELD_SYNC_STEP)
            if long_.any():
                h[live[long_]] = np.minimum(hh[long_] / 2, s[long_] * hh[long_]
                                            + HELD_SYNC_STEP / 2)
                acc &= ~long_
            code[live[acc]] = code_new[acc]
            live, tt, ww, dd, hh = live[acc], tt[acc], ww[acc], dd[acc], hh[acc]
            w_new, d_new, s, ra, gap1 = w_new[acc], d_new[acc], s[acc], ra[acc], gap1[acc]
            t_new = tt + hh
            synced = np.isfinite(s)
            t_end, w_end = t_new.copy(), w_new.copy()  # where the step's state is checked
            if synced.any():
                t_s[live[synced]] = t_end[synced] = tt[synced] + s[synced] * hh[synced]
                w_end[synced] = r_B * (w_out0[live[synced]] + a_out[live[synced]]
                                       * t_end[synced])
            b, sc, z = brake(live, t_end, w_end)
            low[live] = np.minimum(low[live], b)
            scale[live] = np.maximum(scale[live], sc)
            at_zero[live] |= z
            half = (t_end - tt) / hh / 2  # the step's midpoint (to the sync where it syncs)
            b, sc, z = brake(live, tt + half * hh, hermite(ww, dd, w_new, d_new, hh, half))
            low[live] = np.minimum(low[live], b)
            scale[live] = np.maximum(scale[live], sc)
            at_zero[live] |= z
            w_peak[live] = np.maximum(w_peak[live], w_end)
            t[live], w[live], d[live] = t_new, w_new, d_new
            # Behind and falling further behind for good (see ``hopeless``): the rest of the
            # phase only adds the off-going torque at the horizon, affine in t there.
            lost = hopeless[live] & ~synced & (gap1 < 0) & (
                d_new < ra - 1e-9 * (1 + np.abs(ra)))
            if lost.any():
                b, sc, _ = brake(live[lost], np.full(lost.sum(), horizon), w_new[lost])
                low[live[lost]] = np.minimum(low[live[lost]], b)
                scale[live[lost]] = np.maximum(scale[live[lost]], sc)
            active[live[synced | lost | (t_new >= horizon - 1e-12)]] = False
    if not full:
        return t_s, T_start
    return {"t_s": t_s, "T_start": T_start, "brakes": low >= -1e-9 * (1 + scale),
            "w_peak": w_peak, "undecided": undecided, "held_at_zero": at_zero}


def _vertex_parts(sh: Shift, motor: Motor, w_out0, a_out, T_o, w_cap: float):
    """``held_torque_batch``'s law under the vertex law (:mod:`.vertex_law`): the largest
    w_in' over the admissible actuations, and where the output slows down the hold below
    n_max once there (w_in' = 0 where the polygon reaches it: between its lowest and largest
    rates, a convex set). Returns its (branch, torque, rhs, brake)."""
    law = vertex_law(sh)

    def state(j, t, w):
        ev = law.evaluate(motor, w, w_out0[j] + a_out[j] * t, a_out[j], T_o[j])
        best = pick(ev, ev["best"], "dw_in")
        at = (a_out[j] < 0) & (w >= w_cap)
        rate = np.where(at, np.maximum(np.minimum(best, 0.0), ev["lowest"]), best)
        return ev, rate, at & (best > 0)

    def branch(j, t, w):  # the vertex, P_max / w, the hold: changes only at the law's kinks
        ev, _, hold = state(j, t, w)
        return (ev["best"] + 8 * (motor.P_max < motor.T_max * w) + 16 * hold).astype(np.int8)

    def torque(j, t, w):
        ev, _, _ = state(j, t, w)
        return pick(ev, ev["best"], "T_m")

    def rhs(j, t, w):
        ev, rate, _ = state(j, t, w)
        # an empty polygon is ``brake``'s (-inf at the step's checks): any finite rate here
        return np.where(ev["any"], rate, ev["dw_in"][0])

    def brake(j, t, w):  # sign * T_A at the law's vertex (>= 0 by construction), its scale
        ev, _, _ = state(j, t, w)
        T_A = pick(ev, ev["best"], "T_A")
        low = np.where(ev["any"], np.maximum(law.sign_A * T_A, 0.0), -np.inf)  # within TOL
        return low, np.abs(T_A) + np.abs(pick(ev, ev["best"], "T_m")), np.zeros(len(j), bool)

    return branch, torque, rhs, brake
