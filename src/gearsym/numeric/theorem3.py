"""Theorem 3: a power-on downshift; the inertia phase at the torque limit synchronises
(Eq:thm3, Eq:thm3adapt, by Lambert W), with the held-torque phase on coupled models."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..generated import cform
from ..runtime import sync_residual, sync_time
from .adapters import affine, call, conditions, failed_conditions, no_verdict
from .ode import cross, dopri, next_step
from .types import Motor, Scenario, Shift, Verdict

#: Theorem 3's sign conditions (section 4.2.3; gearsym.generated.cform.CONDITIONS).
PREMISES = ("motor_drives_input_B_open", "early_on_coming_slows_input")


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


def theorem3_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o) -> dict:
    """Theorem 3 over arrays of scenarios, from gear-A speed at T_m = T_max.

    The one admissibility logic of Theorem 3 (``check``, ``trajectory``, the figures): the
    closed form at T_max (Eq:thm3adapt) where the off-going friction element only brakes
    along it (``admissible``), else the inertia phase under :func:`held_torque_law`.
    Returns arrays ``t_s`` (s, nan where the motor never synchronises), ``t_s_closed_form``,
    ``w_sync`` (rad/s), ``feasible`` (what ``check`` says is feasible), ``no_verdict``
    (``check`` gives none), ``torque_limited`` (T_max w <= P_max up to synchronisation: the
    theorem's premise), ``admissible``, ``held_torque`` (N m, the motor torque at the start
    where it is held below T_max, else nan), ``drives`` (no motor torque keeps the
    off-going element from driving) and ``applies``, the per-shift sign conditions
    :func:`theorem3` decides with (where False, ``check`` gives no verdict whatever the
    arrays say). The closed form runs in blocks that stay in cache.
    """
    applies = not failed_conditions(conditions(sh), PREMISES)
    p = _plan(sh, motor)
    args = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (w_out0, a_out, T_o)))
    shape = args[0].shape
    flat = [np.ravel(x) for x in args]
    n = flat[0].size
    co = {c: np.empty(n) for c in ("f0", "f1", "f2")}
    t_closed, t_s, w_sync = np.empty(n), np.empty(n), np.full(n, np.nan)
    admissible = np.empty(n, dtype=bool)
    feasible, no_verdict = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    torque_limited = np.ones(n, dtype=bool)  # the verdict where it never synchronises
    drives = np.zeros(n, dtype=bool)  # no motor torque keeps the element braking
    r_B = sh.consts["r_B"]

    def decide(j, t):  # the verdict where t_s = t (nan: never synchronises)
        t_s[j] = t
        k = np.flatnonzero(np.isfinite(t) & ~drives[j])  # synchronised: the motor's limits
        if len(k):
            jk, tk = (j.start + k if isinstance(j, slice) else j[k]), t[k]
            w_sync[jk] = w = r_B * (flat[0][jk] + flat[1][jk] * tk)
            torque_limited[jk] = tl = motor.T_max * w <= motor.P_max
            within_speed = w <= motor.w_max
            feasible[jk] = within_speed & tl
            no_verdict[jk] = within_speed & ~tl

    with np.errstate(all="ignore"):
        for i in range(0, n, _BLOCK):
            j = slice(i, i + _BLOCK)
            f, t_closed[j], admissible[j] = _closed_form_block(p, *(x[j] for x in flat))
            co["f0"][j], co["f1"][j], co["f2"][j] = f
            decide(j, t_closed[j])
    held = np.full(n, np.nan)
    inadmissible = np.flatnonzero(~admissible)
    # Where T_max would make the off-going friction element drive, the one admissible law
    # (held_torque_law) decides, integrated for those points together.
    t_held = np.full(len(inadmissible), np.nan)
    if len(inadmissible):
        out = held_torque_batch(sh, motor, *(x[inadmissible] for x in flat))
        if out is None:  # the motor torque never moves the off-going torque: no law
            drives[inadmissible] = True
        else:
            t_held, held[inadmissible] = out
    if len(inadmissible):
        w_sync[inadmissible] = np.nan  # decided again, from the defaults
        torque_limited[inadmissible], feasible[inadmissible] = True, False
        no_verdict[inadmissible] = drives[inadmissible]
        with np.errstate(invalid="ignore"):
            decide(inadmissible, t_held)

    def out(x):
        x = x.reshape(shape)
        return x if x.shape else x[()]
    co = {c: out(v) for c, v in co.items()}
    co["k"] = p["k"] + 0 * co["f0"]
    return {"t_s": out(t_s), "t_s_closed_form": out(t_closed), "w_sync": out(w_sync),
            "feasible": out(feasible), "no_verdict": out(no_verdict),
            "torque_limited": out(torque_limited), "admissible": out(admissible),
            "held_torque": out(held), "drives": out(drives), "applies": applies,
            "coefficients": co}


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


def theorem3(sh: Shift, sc: Scenario, motor: Motor,
             max_sync_time: float | None = None) -> Verdict:
    """Theorem 3: the inertia phase at T_max synchronises (Eq:thm3adapt, Lambert W)."""
    v = Verdict(sh.arch, sh.name, None, "3", "")
    cond = conditions(sh)
    v.conditions = cond
    failed = failed_conditions(cond, PREMISES)  # theorem3_batch's ``applies``
    if failed:  # no inertia phase to integrate
        return no_verdict(v, failed)
    b = theorem3_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    co = b["coefficients"]
    closed = float(b["t_s_closed_form"])
    t_s = None if not np.isfinite(b["t_s"]) else float(b["t_s"])
    adapted = not bool(b["admissible"])
    v.values = {"sync_time_s": t_s}
    if bool(b["drives"]):
        v.reason = ("no verdict: at T_max the off-going friction element would have to drive "
                    "the input, and the motor torque does not change its torque, so Theorem "
                    "3's strategy does not apply.")
        return v
    if adapted:
        v.values.update({"sync_time_closed_form_s": closed if np.isfinite(closed) else None,
                         "motor_torque_limited_to_Nm": float(b["held_torque"])})
    elif t_s is not None:
        def f(t: float) -> float:
            return float(sync_residual(co["f0"], co["f1"], co["f2"], co["k"], t)[0])

        lo = 0.0 if f(0.0) != 0 else 1e-12
        try:  # the cross-check of the Lambert W branch: the first sign change of f
            v.values["sync_time_brentq_s"] = brentq(f, lo, t_s * (1 + 1e-9) + 1e-12,
                                                    xtol=1e-12)
        except ValueError:
            v.values["sync_time_brentq_s"] = None
    if t_s is None:
        v.feasible = False
        v.reason = ("at the torque limit the motor never reaches gear-B speed while the output "
                    "follows the no-jerk trajectory: no no-jerk downshift.")
        if adapted:
            v.reason = ("at T_max the off-going element would have to drive the input, which "
                        "a friction element cannot; with the motor torque held where it only "
                        "brakes, the motor never synchronises: no no-jerk downshift.")
        return v
    w_sync = float(b["w_sync"])
    v.values["sync_speed_rad_s"] = w_sync
    if w_sync > motor.w_max:
        v.feasible = False
        v.reason = (f"the motor would synchronise only above its speed limit "
                    f"({w_sync:.1f} > {motor.w_max:.1f} rad/s).")
    elif motor.T_max * w_sync > motor.P_max:
        v.reason = (f"no verdict: the motor leaves the torque-limited region before "
                    f"synchronising (T_max w = {motor.T_max * w_sync / 1e3:.1f} kW > P_max), "
                    "so Theorem 3's closed form does not apply.")
    elif max_sync_time is not None and t_s > max_sync_time:
        v.feasible = False
        v.reason = f"the motor synchronises after {t_s:.3f} s, longer than {max_sync_time} s."
    else:
        v.feasible = True
        v.reason = (f"at the torque limit the motor synchronises with gear "
                    f"{sh.name.split(':')[1]} after t_s = {t_s:.3f} s.")
        if adapted:
            v.reason = (f"the motor synchronises with gear {sh.name.split(':')[1]} after "
                        f"t_s = {t_s:.3f} s, with its torque held below T_max where the "
                        "off-going friction element would otherwise have to drive the input "
                        "(coupled model, beyond the paper's closed form).")
    return v


def held_torque(T_A, w, gain: float, sign: float, motor: Motor):
    """The law of :func:`held_torque_law` itself, for scalars or arrays: T_max where the
    off-going torque at T_max, ``T_A``, has the sign of the slip (``sign``), else the torque
    that zeroes it, T_max - T_A / ``gain`` (gain = dT_A/dT_m); never above T_avail(w)."""
    held = np.where(sign * T_A < 0, motor.T_max - T_A / gain, motor.T_max)
    return np.minimum(held, motor.T_avail(w))


def held_torque_law(sh: Shift, motor: Motor, w_out0: float, a_out: float, T_o: float):
    """Theorem 3's inertia-phase motor torque law (the one ``check``, ``trajectory`` and the
    batch use): T_max, lowered where T_max would make the off-going friction element carry
    torque against its slip (drive instead of brake; the torque then is the one that zeroes
    it), and never above the motor limit T_avail(w). Returns (T_m(t, w_in), w_in'(t, w_in)),
    or None where the motor torque does not move the off-going torque."""
    fixed = {"dw_out": a_out, "T_o": T_o}
    c0, g = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), fixed)
    d0, h = affine(cform.open_B, sh.consts, "dw_in", ("w_in", "w_out", "T_m"), fixed)
    if g[2] == 0:
        return None
    sign = np.sign(sh.consts["k_A"])  # slip_A = k_A (w_in - r_A w_out), w_in above gear A

    def T_m_of(t: float, w: float) -> float:
        T_A = c0 + g[0] * w + g[1] * (w_out0 + a_out * t) + g[2] * motor.T_max
        return float(held_torque(T_A, w, g[2], sign, motor))

    def dw_in(t: float, w: float) -> float:
        return d0 + h[0] * w + h[1] * (w_out0 + a_out * t) + h[2] * T_m_of(t, w)

    return T_m_of, dw_in


def held_torque_sync(sh: Shift, motor: Motor, w_out0: float, a_out: float, T_o: float,
                     horizon: float = 60.0):
    """The inertia phase under :func:`held_torque_law` for one scenario, integrated by SciPy
    (``solve_ivp``) from gear-A speed until gear-B speed: the independent reference that
    :func:`held_torque_batch` (what the checks run) and the C are tested against. Returns
    None where the law does not exist, else (t_s or None, the motor torque at the start)."""
    law = held_torque_law(sh, motor, w_out0, a_out, T_o)
    if law is None:
        return None
    T_m_of, dw_in = law
    r_A, r_B = sh.consts["r_A"], sh.consts["r_B"]

    def sync(t, y):
        return y[0] - r_B * (w_out0 + a_out * t)
    sync.terminal, sync.direction = True, 1

    sol = solve_ivp(lambda t, y: [dw_in(t, y[0])], (0.0, horizon), [r_A * w_out0],
                    events=[sync], rtol=1e-10, atol=1e-9, max_step=0.01)
    t_new = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    return t_new, T_m_of(0.0, r_A * w_out0)


HELD_RTOL, HELD_ATOL = 1e-10, 1e-9  # the scalar held_torque_sync's
HELD_MAX_STEP = 0.05  # s
HELD_HORIZON = 60.0  # s, beyond which the input never synchronises (held_torque_sync's too)


def held_torque_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o,
                      horizon: float = HELD_HORIZON):
    """:func:`held_torque_sync` for arrays of scenarios at once: the inertia phase under
    :func:`held_torque_law` from gear-A speed until gear-B speed, integrated for every point
    together (Dormand-Prince with a step per point, the crossing located on the step's
    Hermite interpolant). Returns (t_s, nan where it does not synchronise within the
    horizon; the motor torque at the start), or None where the motor torque does not move
    the off-going torque (no law, for every scenario of the shift)."""
    names = ("w_in", "w_out", "T_m", "dw_out", "T_o")
    a0, ga = affine(cform.open_B, sh.consts, "T_A", names)
    d0, gd = affine(cform.open_B, sh.consts, "dw_in", names)
    if ga[2] == 0:
        return None
    w_out0, a_out, T_o = (np.ravel(np.asarray(x, dtype=float)) for x in
                          np.broadcast_arrays(w_out0, a_out, T_o))
    sign = np.sign(sh.consts["k_A"])  # slip_A = k_A (w_in - r_A w_out), w_in above gear A
    r_A, r_B, T_max = sh.consts["r_A"], sh.consts["r_B"], motor.T_max
    cA = a0 + ga[3] * a_out + ga[4] * T_o + ga[2] * T_max  # T_A at T_max, but for w_in, w_out
    cD = d0 + gd[3] * a_out + gd[4] * T_o

    def torque(j, t, w):
        T_A = cA[j] + ga[0] * w + ga[1] * (w_out0[j] + a_out[j] * t)
        return held_torque(T_A, w, ga[2], sign, motor)

    def rhs(j, t, w):
        return cD[j] + gd[0] * w + gd[1] * (w_out0[j] + a_out[j] * t) + gd[2] * torque(j, t, w)

    n = len(w_out0)
    everyone = np.arange(n)
    w = r_A * w_out0
    T_start = torque(everyone, np.zeros(n), w)
    t = np.zeros(n)
    d = rhs(everyone, t, w)
    h = np.full(n, 1e-3)
    t_s = np.full(n, np.nan)
    active = np.ones(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        while active.any():
            live = np.flatnonzero(active)
            tt, ww, dd = t[live], w[live], d[live]
            hh = np.minimum(np.minimum(h[live], HELD_MAX_STEP), horizon - tt)
            w_new, d_new, err = dopri(lambda ts, ws, j=live: rhs(j, ts, ws), tt, ww, dd, hh,
                                      HELD_RTOL, HELD_ATOL)
            h[live] = next_step(hh, err)
            acc = err <= 1.0
            live, tt, ww, dd, hh = live[acc], tt[acc], ww[acc], dd[acc], hh[acc]
            w_new, d_new = w_new[acc], d_new[acc]
            t_new = tt + hh
            ra = r_B * a_out[live]
            gap0 = ww - r_B * (w_out0[live] + a_out[live] * tt)
            gap1 = w_new - r_B * (w_out0[live] + a_out[live] * t_new)
            synced = (gap0 < 0) & (gap1 >= 0)
            if synced.any():
                s = cross(gap0[synced], dd[synced] - ra[synced], gap1[synced],
                          d_new[synced] - ra[synced], hh[synced], 0.0)
                t_s[live[synced]] = tt[synced] + s * hh[synced]
            t[live], w[live], d[live] = t_new, w_new, d_new
            active[live[synced | (t_new >= horizon - 1e-12)]] = False
    return t_s, T_start
