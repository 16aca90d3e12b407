"""The braking downshift of the paper's scenario 3 (``"regen"``).

A braking downshift (motor braking in gear A, ``0 < r_A < r_B``) is judged phase by phase in
the order that braking allows (issue 15 item 6): the torque phase first, at gear-A speed,
then the inertia phase up to gear-B speed, and gear B at the speed and torque of the shift's
end, when the vehicle has slowed. A braking upshift checks gear A at the start and gear B at
the end of its construction (:data:`UPSHIFT_INERTIA`, then the torque phase), when the
vehicle has slowed too; other braking shifts (reverse gears) check both gears at the start
speed.
"""

from __future__ import annotations

import numpy as np

from ..generated import cform
from .adapters import call
from .ode import cross, dopri, next_step
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict

RTOL, ATOL = 1e-10, 1e-9  # the inertia phase's tolerances (theorem3.HELD_RTOL, HELD_ATOL)
MAX_STEP = 0.05  # s
HORIZON = 60.0  # s after the start, beyond which the input never synchronises (a wait too)
#: Dormand-Prince steps (accepted or rejected) of one point's inertia phase: the horizon at
#: MAX_STEP needs 1,200; past this many the point is not decided (cause "not decided"), never
#: a hang (issue 19 item 5; theorem3.HELD_MAX_STEPS, the C's GEARSYM_MAX_STEPS).
MAX_STEPS = 20_000
SLACK = 1e-9  # relative slack of the torque limits (check's 100 % demand has the same)
#: s, the braking upshift's inertia phase (numeric/trajectory.py braking_inertia: the
#: on-coming element slips too and takes what the motor cannot), before its torque phase
UPSHIFT_INERTIA = 0.25

#: Why a braking downshift is decided as it is (``regen_batch``'s ``cause``), in check's
#: order: the first that fails decides.
CAUSES = {
    "": "feasible",
    "one-way": "a one-way element would carry negative torque",
    "gear A speed": "gear A over the motor speed limit at the start",
    "gear A torque": "gear A over the motor torque/power limit at the start",
    "premise": "the off-going element carries torque in the direction of its slip (no verdict)",
    "transfer drives": "the slipping on-coming element would drive in the torque phase",
    "transfer torque": "the motor over its limit in the torque phase",
    "transfer speed": "the motor over its speed limit in the torque phase",
    "clutch rate": "the torque phase over the clutch torque-rate limit",
    "inertia drives": "the slipping on-coming element would drive in the inertia phase",
    "never": "the motor never reaches gear-B speed before the vehicle stops or within 60 s",
    "speed": "the motor would reach its speed limit before gear-B speed comes down to it",
    "hold torque": "the motor over its limit while it waits at its speed limit",
    "hold drives": "the slipping on-coming element would drive while the motor waits",
    "gear B torque": "gear B over the motor torque/power limit at the shift's end",
    "sync time": "synchronisation slower than --max-sync-time",
    "not decided": "the inertia phase's integration spent its step budget (no verdict)",
}


def forward_downshift(sh: Shift) -> bool:
    """Whether the braking shift is a forward downshift (0 < r_A < r_B), the shift that
    :func:`regen_batch` judges phase by phase."""
    return 0 < sh.consts["r_A"] < sh.consts["r_B"]


def shift_end(sh: Shift, t_tr: float) -> float:
    """When a braking shift other than a forward downshift ends in gear B (s): an upshift
    after its inertia phase and torque phase, t_tr + :data:`UPSHIFT_INERTIA`; 0 otherwise
    (gear B judged at the start)."""
    return t_tr + UPSHIFT_INERTIA if sh.upshift else 0.0


def _gains(sh: Shift, a_out, T_o):
    """The torque phase's end and the inertia phase, the off-going element released (T_A = 0)
    and the on-coming one slipping: w_in' and T_B affine in (w_in, w_out, T_m), from the
    exact gains of ``cform.transfer_affine`` with the scenario's a_out and T_o folded into the
    offsets. Returns (d0, dw, do, dT) and (b0, bw, bo, bT)."""
    g = call(cform.transfer_affine, sh.consts)
    d = (g["dw_in"] + g["dw_in/dw_out"] * a_out + g["dw_in/T_o"] * T_o,
         g["dw_in/w_in"], g["dw_in/w_out"], g["dw_in/T_m"])
    b = (g["T_B"] + g["T_B/dw_out"] * a_out + g["T_B/T_o"] * T_o,
         g["T_B/w_in"], g["T_B/w_out"], g["T_B/T_m"])
    return d, b


def _limits(motor: Motor, w, T_m):
    avail = motor.T_avail(w)
    return avail, np.abs(T_m) > avail * (1 + SLACK)


def regen_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o, T_m0, T_A0,
                t_tr: float = DEFAULT_TRANSFER_TIME, dTdt_max: float = DEFAULT_DTDT_MAX,
                max_sync_time: float | None = None) -> dict:
    """Scenario 3's premises over arrays of scenarios (the one logic of ``check`` and the
    map): the torques the one-way elements carry, and the motor's torque, power and speed
    limits, which bind braking as they bind driving, |T_m| <= T_avail(w) = min(T_max,
    P_max/w).

    A forward braking downshift (:func:`forward_downshift`) is judged along its construction
    (docs/theorems.md, "Scenario 3"): (1) the torque phase at gear-A speed over ``t_tr``,
    T_A ramped from T_A0 to 0 while the on-coming element, slipping below gear-B speed,
    takes the braking torque (it must carry torque of its slip's sign, sign(k_B) T_B <= 0,
    and the ramps stay within ``dTdt_max``); (2) the inertia phase with T_A = 0, the motor at
    the largest torque within T_avail(w) that keeps sign(k_B) T_B <= 0, integrated until
    w_in = r_B w_out(t); if the motor reaches its speed limit first, (3) it waits there,
    the on-coming element still slipping, until gear-B speed has come down to it; (4) gear B
    at the speed and torque of the shift's end, and where it is over its limit there, at a
    later end at a lower speed where it is not (:func:`_later_end`). The inertia phase
    cannot come first: the off-going element would have to slip upwards carrying torque
    against its slip (sign(k_A) T_A0 < 0); where it does not, the braking check gives no verdict
    (``cause`` "premise"). The motor torque's steps between phases are not rate-limited
    (Assumption 1 limits the clutches; the paper's Theorem 3 adaptation neglects them too).

    Returns ``T_B`` (on-coming torque in gear B at the start speed, N m), ``one_way`` (the
    least torque a one-way element carries, N m, inf if none), per gear ``A`` (at the start)
    and ``B`` (at the shift's end: :func:`shift_end` for other shifts, with ``t_end``,
    ``stops`` where the vehicle stops first and ``one_way_locks`` where an upshift's
    off-going one-way element would have to slip the way it locks; the synchronisation for
    forward downshifts, nan where it has none) the dicts ``w`` (motor speed, rad/s), ``T_m``
    (required), ``avail`` (available), ``over_speed`` and ``over_torque``, ``feasible``,
    ``no_verdict``, and for forward downshifts ``cause`` (a key of :data:`CAUSES`),
    ``t_s`` (sync time, s, nan where none), ``w_sync``, ``T_m_transfer`` and
    ``T_B_transfer`` (at the end of the torque phase), ``clutch_rate`` (N m/s), ``t_wait``
    (s, when the motor reached its speed limit, nan if it did not), ``T_m_hold`` (the
    larger |T_m| while it waits there), ``w_hold`` (rad/s, the speed it waits at for a later
    end, nan if none) and ``margin`` / ``margin_unit`` of the deciding limit.
    """
    w_out0, a_out, T_o, T_m0, T_A0 = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (w_out0, a_out, T_o, T_m0, T_A0)))
    start = call(cform.stuck_B, sh.consts, {"w_out": w_out0, "dw_out": a_out, "T_o": T_o})
    one_way = np.full(np.shape(start["T_B"]), np.inf)
    if sh.off_kind.startswith("one-way"):
        one_way = np.minimum(one_way, T_A0)
    if sh.on_kind.startswith("one-way"):
        one_way = np.minimum(one_way, start["T_B"])
    out = {"T_B": start["T_B"], "one_way": one_way}
    ok = one_way >= 0
    w_A = sh.consts["r_A"] * w_out0
    avail_A, over_A = _limits(motor, w_A, T_m0)
    out["A"] = {"w": w_A, "T_m": T_m0, "avail": avail_A, "over_speed": w_A > motor.w_max,
                "over_torque": over_A}
    if not forward_downshift(sh):
        # gear B at the shift's end: braking, the slower output needs more motor torque
        # where the damping's share falls (the torque-limited region gains no headroom)
        t_end = shift_end(sh, t_tr)
        w_out = w_out0 + a_out * t_end
        end = call(cform.stuck_B, sh.consts, {"w_out": w_out, "dw_out": a_out, "T_o": T_o})
        w = sh.consts["r_B"] * w_out
        avail, over = _limits(motor, w, end["T_m"])
        out["B"] = {"w": w, "T_m": end["T_m"], "avail": avail, "over_speed": w > motor.w_max,
                    "over_torque": over}
        # the vehicle stops before the shift ends: its slips would reverse
        out["stops"] = (t_end > 0) & (w_out <= 0) & (a_out < 0)
        # a braking upshift off a one-way element: T_A0 < 0 it cannot carry (above); else
        # (sign(k_A) T_A0 <= 0 with T_A0 >= 0: k_A < 0) the input falling to gear-B speed
        # drives its slip positive, the way it locks (Eq:torqueOWC), so it never lets go
        out["one_way_locks"] = np.full(np.shape(ok), sh.upshift and sh.off_one_way) & (
            one_way >= 0)
        out["t_end"] = t_end
        for g in ("A", "B"):
            ok = ok & ~out[g]["over_speed"] & ~out[g]["over_torque"]
        ok = ok & ~out["stops"] & ~out["one_way_locks"]
        out["feasible"] = ok
        out["no_verdict"] = np.zeros(ok.shape, dtype=bool)
        return out
    out.update(_downshift(sh, motor, w_out0, a_out, T_o, T_m0, T_A0, t_tr, dTdt_max,
                          max_sync_time, one_way, out["A"]))
    return out


def _downshift(sh, motor, w_out0, a_out, T_o, T_m0, T_A0, t_tr, dTdt_max, max_sync_time,
               one_way, A) -> dict:
    """:func:`regen_batch` for a forward downshift: the construction, cause by cause."""
    c = sh.consts
    r_A, r_B, w_max = c["r_A"], c["r_B"], motor.w_max
    s_A, s_B = np.sign(c["k_A"]), np.sign(c["k_B"])
    (d0, dw, do, dT), (b0, bw, bo, bT) = _gains(sh, a_out, T_o)
    shape = w_out0.shape
    cause = np.full(shape, "", dtype="<U16")
    margin, unit = np.full(shape, np.nan), np.full(shape, "", dtype="<U8")

    def fail(mask, name, m=None, u=""):
        new = mask & (cause == "")
        cause[new] = name
        if m is not None:
            margin[new] = np.broadcast_to(m, shape)[new]
            unit[new] = u

    fail(one_way < 0, "one-way", one_way, "N m")
    fail(A["over_speed"], "gear A speed", w_max - A["w"], "rad/s")
    fail(A["over_torque"], "gear A torque", A["avail"] - np.abs(T_m0), "N m")
    fail((s_A * T_A0 >= 0) | (dT <= 0), "premise")
    # (1) the torque phase at gear-A speed: its end, T_A = 0 and w_in' = r_A w_out'
    w_out1 = w_out0 + a_out * t_tr
    w1 = r_A * w_out1
    T_m1 = (r_A * a_out - d0 - dw * w1 - do * w_out1) / dT
    T_B1 = b0 + bw * w1 + bo * w_out1 + bT * T_m1
    fail(s_B * T_B1 > SLACK * (1 + np.abs(b0)), "transfer drives", -s_B * T_B1, "N m")
    w_top = r_A * np.maximum(w_out0, w_out1)  # T_m is linear along the phase, T_avail falls
    fail(w_top > w_max, "transfer speed", w_max - w_top, "rad/s")
    avail1 = motor.T_avail(w_top)
    need = np.maximum(np.abs(T_m0), np.abs(T_m1))
    fail(need > avail1 * (1 + SLACK), "transfer torque", avail1 - need, "N m")
    rate = np.maximum(np.abs(T_A0), np.abs(T_B1)) / t_tr
    fail(rate > dTdt_max * (1 + SLACK), "clutch rate", dTdt_max - rate, "N m/s")
    # (2) the inertia phase, for the scenarios still standing
    t_s, t_wait = np.full(shape, np.nan), np.full(shape, np.nan)
    live = np.flatnonzero(cause.ravel() == "")
    if len(live):
        t_end, why = _inertia(sh, motor, t_tr, *(np.ravel(np.broadcast_to(x, shape))[live]
                                                 for x in (w_out0, a_out, T_o, w1)))
        t_s.ravel()[live[why == "sync"]] = t_end[why == "sync"]
        t_wait.ravel()[live[why == "cap"]] = t_end[why == "cap"]
        for name in ("never", "inertia drives", "not decided"):
            bad = np.zeros(shape, dtype=bool)
            bad.ravel()[live[why == name]] = True
            fail(bad, name)
    # (3) waiting at the speed limit until gear-B speed comes down to it (a_out < 0)
    capped = np.isfinite(t_wait)
    fail(capped & ~(a_out < 0), "speed", w_max - r_B * w_out0, "rad/s")
    T_hold = np.full(shape, np.nan)
    wait = capped & (cause == "")
    if wait.any():
        with np.errstate(divide="ignore", invalid="ignore"):
            t_h = (w_max / r_B - w_out0) / a_out
            hold = [-(d0 + dw * w_max + do * (w_out0 + a_out * t)) / dT for t in (t_wait, t_h)]
            T_hold = np.maximum(np.abs(hold[0]), np.abs(hold[1]))
            avail_h = motor.T_avail(w_max)
            fail(wait & (T_hold > avail_h * (1 + SLACK)), "hold torque", avail_h - T_hold,
                 "N m")
            for t, T in zip((t_wait, t_h), hold):
                T_Bh = b0 + bw * w_max + bo * (w_out0 + a_out * t) + bT * T
                fail(wait & (s_B * T_Bh > SLACK * (1 + np.abs(b0))), "hold drives",
                     -s_B * T_Bh, "N m")
            t_s = np.where(wait, t_h, t_s)
    # (4) gear B at the shift's end; where it is over its limit there and the vehicle slows,
    # a later end at a lower speed (the motor waiting at w* = r_B w_out(t*))
    def gear_B(w_out):
        T = call(cform.stuck_B, c, {"w_out": w_out, "dw_out": a_out, "T_o": T_o})["T_m"]
        return T, (*_limits(motor, r_B * w_out, T),)

    w_hold = np.full(shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        T_Bend, (avail_B, over_B) = gear_B(w_out0 + a_out * t_s)
        later = (cause == "") & over_B & (a_out < 0)
        if later.any():
            t_later, w_hold = _later_end(sh, motor, later, gear_B, w_out0, a_out, t_s, w1, t_tr,
                                         (d0, dw, do, dT), (b0, bw, bo, bT))
            t_s = np.where(np.isfinite(w_hold), t_later, t_s)
            t_wait = np.where(np.isfinite(w_hold), np.nan, t_wait)
            T_Bend, (avail_B, over_B) = gear_B(w_out0 + a_out * t_s)
        beyond = t_s > HORIZON  # a wait beyond the horizon: as the integration's, never
        fail(beyond, "never")
        if beyond.any():
            t_s = np.where(beyond, np.nan, t_s)
            T_Bend, (avail_B, over_B) = gear_B(w_out0 + a_out * t_s)
        w_out_s = w_out0 + a_out * t_s
        w_s = r_B * w_out_s
        endB = {"T_m": T_Bend}
        fail(over_B, "gear B torque", avail_B - np.abs(endB["T_m"]), "N m")
        if max_sync_time is not None:
            fail(t_s > max_sync_time, "sync time", max_sync_time - t_s, "s")
    ok = cause == ""
    with np.errstate(invalid="ignore"):
        slack = np.minimum(A["avail"] - np.abs(T_m0), avail_B - np.abs(endB["T_m"]))
    margin = np.where(ok, slack, margin)
    unit = np.where(ok, "N m", unit)
    B = {"w": w_s, "T_m": endB["T_m"], "avail": avail_B, "over_speed": w_s > w_max * (1 + SLACK),
         "over_torque": over_B}
    return {"B": B, "feasible": ok, "no_verdict": (cause == "premise") | (cause == "not decided"),
            "cause": cause,
            "t_s": t_s, "w_sync": w_s, "T_m_transfer": T_m1, "T_B_transfer": T_B1,
            "clutch_rate": rate, "t_wait": t_wait, "T_m_hold": T_hold, "w_hold": w_hold,
            "margin": margin, "margin_unit": unit}


BISECTIONS = 60  # of the later end's speed (as many in gearsym_boundary.c)


def _later_end(sh, motor, where, gear_B, w_out0, a_out, t_s, w1, t_tr, d, b):
    """Where gear B is over its limit at the earliest end ``t_s`` (``where``, the vehicle
    slowing): a later end t* at a lower output speed w_out* in [w1 / r_B, w_out(t_s)], the
    motor driven up to w* = r_B w_out* and waiting there (its torque holding w_in' = 0, the
    on-coming element still slipping) until gear-B speed comes down to it. w_out* bisected
    (:data:`BISECTIONS` times) between the lowest speed, where gear B must be within its
    limit, and w_out(t_s); the hold torque and the sign of T_B, linear in time, checked on
    [t_tr, t*], which holds the wait. Returns (t*, w*), nan where there is none."""
    (d0, dw, do, dT), (b0, bw, bo, bT) = d, b
    r_B, s_B = sh.consts["r_B"], np.sign(sh.consts["k_B"])
    shape = where.shape
    good = np.where(where, w1 / r_B, np.nan)  # w_out*: gear B within its limit there
    bad = np.where(where, w_out0 + a_out * t_s, np.nan)
    ok = where & ~gear_B(good)[1][1] & (good < bad)
    for _ in range(BISECTIONS):
        mid = 0.5 * (good + bad)
        passes = ~gear_B(mid)[1][1]
        good, bad = np.where(passes, mid, good), np.where(passes, bad, mid)
    t_star = (good - w_out0) / a_out
    w_star = r_B * good
    for t in (np.broadcast_to(t_tr, shape), t_star):
        w_out = w_out0 + a_out * t
        T_h = -(d0 + dw * w_star + do * w_out) / dT
        T_B = b0 + bw * w_star + bo * w_out + bT * T_h
        ok &= ~(np.abs(T_h) > motor.T_avail(w_star) * (1 + SLACK))
        ok &= ~(s_B * T_B > SLACK * (1 + np.abs(b0)))
    return np.where(ok, t_star, np.nan), np.where(ok, w_star, np.nan)


def inertia_torque(law, motor: Motor, s_B: float, t, w, w_out0, a_out):
    """The inertia phase's motor torque: the largest within T_avail(w) that keeps the
    slipping on-coming element's torque of its slip's sign, sign(k_B) T_B <= 0, with
    T_B = b0 + bw w_in + bo w_out(t) + bT T_m (``law`` = (b0, bw, bo, bT)). Returns (T_m,
    admissible): not admissible where no motor torque within its limits keeps it so."""
    b0, bw, bo, bT = law
    avail = motor.T_avail(w)
    p = s_B * (b0 + bw * w + bo * (w_out0 + a_out * t))
    q = s_B * bT
    tol = SLACK * (1 + np.abs(b0))
    if q > 0:
        hi = np.minimum(avail, -p / q)
        return hi, hi >= -avail - tol
    if q < 0:
        return avail, -p / q <= avail + tol
    return avail, p <= tol


def inertia_law(sh: Shift, motor: Motor, sc: Scenario):
    """The inertia phase's motor torque of one scenario as a function ``T_m(t, w_in)`` (t from
    the shift's start): :func:`inertia_torque`, the law :func:`regen_batch` judges the
    braking downshift along (the witness's construction, ``trajectory.braking_downshift``)."""
    _, law = _gains(sh, sc.a_out, sc.T_o)
    s_B = np.sign(sh.consts["k_B"])

    def T_m_of(t: float, w: float) -> float:
        return float(inertia_torque(law, motor, s_B, t, w, sc.w_out0, sc.a_out)[0])

    return T_m_of


def _inertia(sh: Shift, motor: Motor, t_tr: float, w_out0, a_out, T_o, w1):
    """The inertia phase for flat arrays of scenarios, from w_in = w1 at t = t_tr: Dormand-
    Prince with a step per point (numeric/ode.py; the tolerances and step rule of the
    held-torque phase, theorem3.held_torque_batch), under :func:`inertia_torque`. Returns
    (t, why): why is "sync" (w_in reached r_B w_out(t) at t), "cap" (the motor reached its
    speed limit at t first), "never" (the vehicle stopped or the horizon passed first),
    "inertia drives" (no admissible torque) or "not decided" (:data:`MAX_STEPS` steps spent
    first)."""
    (d0, dw, do, dT), (b0, bw, bo, bT) = _gains(sh, a_out, T_o)
    s_B, r_B, w_max = np.sign(sh.consts["k_B"]), sh.consts["r_B"], motor.w_max
    n = len(w_out0)
    d0, b0 = np.broadcast_to(d0, (n,)), np.broadcast_to(b0, (n,))

    def torque(j, t, w):
        return inertia_torque((b0[j], bw, bo, bT), motor, s_B, t, w, w_out0[j], a_out[j])

    def rhs(j, t, w):
        return d0[j] + dw * w + do * (w_out0[j] + a_out[j] * t) + dT * torque(j, t, w)[0]

    with np.errstate(divide="ignore", invalid="ignore"):
        stop = np.where(a_out < 0, -w_out0 / a_out, np.inf)
    horizon = np.minimum(HORIZON, stop)
    everyone = np.arange(n)
    t = np.full(n, float(t_tr))
    w = np.array(w1, dtype=float)
    why = np.full(n, "", dtype="<U16")
    t_end = np.full(n, np.nan)
    why[~torque(everyone, t, w)[1]] = "inertia drives"
    why[(t >= horizon - 1e-12) & (why == "")] = "never"
    d = rhs(everyone, t, w)
    h = np.full(n, 1e-3)
    active = why == ""
    steps = 0  # every active point takes one step attempt a round
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        while active.any():
            if steps >= MAX_STEPS:
                why[active] = "not decided"
                break
            steps += 1
            live = np.flatnonzero(active)
            tt, ww, dd = t[live], w[live], d[live]
            hh = np.minimum(np.minimum(h[live], MAX_STEP), horizon[live] - tt)
            w_new, d_new, err = dopri(lambda ts, ws, j=live: rhs(j, ts, ws), tt, ww, dd, hh,
                                      RTOL, ATOL)
            h[live] = next_step(hh, err)
            broken = ~np.isfinite(err)
            why[live[broken]] = "never"
            active[live[broken]] = False
            acc = err <= 1.0
            live, tt, ww, dd, hh = live[acc], tt[acc], ww[acc], dd[acc], hh[acc]
            w_new, d_new = w_new[acc], d_new[acc]
            t_new = tt + hh
            ra = r_B * a_out[live]
            gap0 = ww - r_B * (w_out0[live] + a_out[live] * tt)
            gap1 = w_new - r_B * (w_out0[live] + a_out[live] * t_new)
            s_sync = np.where((gap0 < 0) & (gap1 >= 0),
                              cross(gap0, dd - ra, gap1, d_new - ra, hh, 0.0), np.inf)
            s_cap = np.where((ww < w_max) & (w_new >= w_max),
                             cross(ww, dd, w_new, d_new, hh, w_max), np.inf)
            synced = np.isfinite(s_sync) & (s_sync <= s_cap)
            capped = np.isfinite(s_cap) & ~synced
            t_end[live[synced]] = (tt + s_sync * hh)[synced]
            why[live[synced]] = "sync"
            t_end[live[capped]] = (tt + s_cap * hh)[capped]
            why[live[capped]] = "cap"
            rest = ~synced & ~capped
            adm = torque(live, t_new, w_new)[1]
            why[live[rest & ~adm]] = "inertia drives"
            over = rest & adm & (t_new >= horizon[live] - 1e-12)
            why[live[over]] = "never"
            t[live], w[live], d[live] = t_new, w_new, d_new
            active[live[~rest | ~adm | over]] = False
    return t_end, why


def regen(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
          dTdt_max: float = DEFAULT_DTDT_MAX, max_sync_time: float | None = None) -> Verdict:
    """Scenario 3: with the motor braking, a one-way element cannot carry the negative
    torque; friction elements are not limited (section 3.2, Table 4), but the motor's limits
    bind (:func:`regen_batch`), in a forward downshift along the construction that braking
    allows, gear B judged at the shift's end."""
    v = Verdict(sh.arch, sh.name, None, "regen", "")
    b = regen_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, sc.T_m0, sc.T_A0, t_tr, dTdt_max,
                    max_sync_time)
    gears = sh.name.split(":")
    states = [(name, float(b[g]["w"]), float(b[g]["T_m"]), float(b[g]["avail"]),
               bool(b[g]["over_speed"]), bool(b[g]["over_torque"]))
              for name, g in zip(gears, ("A", "B"))]
    v.values = {"off_going_torque_Nm": sc.T_A0, "on_coming_torque_Nm": float(b["T_B"]),
                "motor_torque_Nm": sc.T_m0}
    if "cause" in b:
        t_s = float(b["t_s"])
        v.values.update({"strategy": "torque phase, then inertia phase",
                         "transfer_time_s": t_tr, "sync_time_s": t_s,
                         "sync_speed_rad_s": float(b["w_sync"]),
                         "motor_torque_transfer_end_Nm": float(b["T_m_transfer"]),
                         "on_coming_torque_transfer_end_Nm": float(b["T_B_transfer"]),
                         "clutch_torque_rate_Nm_s": float(b["clutch_rate"])})
        if np.isfinite(b["t_wait"]):
            v.values["speed_limit_reached_s"] = float(b["t_wait"])
        if np.isfinite(b["w_hold"]):
            v.values["motor_waits_at_rad_s"] = float(b["w_hold"])
        if not np.isfinite(t_s):
            states = states[:1]  # no shift's end, no gear-B state
    v.values["motor_limits"] = [{"gear": g, "motor_speed_rad_s": w,
                                 "motor_torque_required_Nm": T_m,
                                 "motor_torque_available_Nm": avail,
                                 "motor_power_required_W": abs(T_m) * w,
                                 "motor_power_available_W": avail * w}
                                for g, w, T_m, avail, _, _ in states]
    if "cause" in b:
        return _downshift_reason(v, sh, sc, motor, b, gears, states, t_tr, dTdt_max,
                                 max_sync_time)
    bad = [(sh.off, sc.T_A0) if sh.off_kind.startswith("one-way") and sc.T_A0 < 0 else None,
           (sh.on, float(b["T_B"])) if sh.on_kind.startswith("one-way") and b["T_B"] < 0
           else None]
    bad = [x for x in bad if x]
    over_speed = [(g, w) for g, w, _, _, fast, _ in states if fast]
    over_torque = [(g, T_m, avail) for g, _, T_m, avail, _, over in states if over]
    t_end = float(b["t_end"])
    at_end = {gears[1]: f" at the shift's end ({t_end:.3f} s)"} if t_end > 0 else {}
    if t_end > 0:
        v.values.update({"strategy": "inertia phase, then torque phase",
                         "inertia_time_s": UPSHIFT_INERTIA, "transfer_time_s": t_tr,
                         "shift_end_s": t_end})
    if bad:
        v.feasible = False
        v.reason = _one_way_reason(bad)
    elif bool(b["one_way_locks"]):
        v.feasible = False
        v.reason = (f"the motor brakes, and the off-going element {sh.off} is a one-way "
                    f"element: as the input falls to gear-{gears[1]} speed its slip would turn "
                    "the way it locks (it carries torque only stuck), so it never lets go: no "
                    "no-jerk shift is possible.")
    elif bool(b["stops"]):
        v.feasible = False
        v.reason = (f"the vehicle stops before the shift would end ({t_end:.3f} s: the "
                    f"inertia phase, then the torque phase at gear-{gears[1]} speed): no "
                    "no-jerk shift is possible.")
    elif over_speed:
        g, w = over_speed[0]
        v.feasible = False
        v.reason = (f"in gear {g}{at_end.get(g, '')} the motor would exceed its speed limit "
                    f"({w:.1f} > {motor.w_max:.1f} rad/s).")
    elif over_torque:
        g, T_m, avail = over_torque[0]
        v.feasible = False
        v.reason = _torque_reason(g, T_m, avail, at_end.get(g, ""))
    else:
        v.feasible = True
        v.reason = (f"the motor brakes within its limits in gear {gears[0]} at the start "
                    f"({abs(states[0][2]):.1f} of {states[0][3]:.1f} N m) and in gear "
                    f"{gears[1]}{at_end.get(gears[1], ' at the start speed')} "
                    f"({abs(states[1][2]):.1f} of {states[1][3]:.1f} N m), and every element "
                    "that carries torque is a friction element (paper, scenario 3).")
    return v


def _one_way_reason(bad) -> str:
    return (f"the motor brakes, so {bad[0][0]} would have to carry {bad[0][1]:.1f} N m; a "
            "one-way element carries no negative torque: no no-jerk shift is possible.")


def _torque_reason(g: str, T_m: float, avail: float, when: str = "") -> str:
    return (f"the motor brakes with {T_m:.1f} N m in gear {g}{when}, beyond the "
            f"{avail:.1f} N m its torque and power limits allow at that speed: "
            "no no-jerk shift is possible.")


def _downshift_reason(v: Verdict, sh: Shift, sc: Scenario, motor: Motor, b: dict, gears,
                      states, t_tr: float, dTdt_max: float, max_sync_time) -> Verdict:
    """The sentence of a forward braking downshift, from :func:`regen_batch`'s ``cause``."""
    cause = str(b["cause"])
    a, g_b = gears
    t_s, w_s = float(b["t_s"]), float(b["w_sync"])
    v.feasible = None if cause in ("premise", "not decided") else cause == ""
    if cause == "one-way":
        bad = [(sh.off, sc.T_A0) if sh.off_one_way and sc.T_A0 < 0 else None,
               (sh.on, float(b["T_B"])) if sh.on_one_way and b["T_B"] < 0 else None]
        v.reason = _one_way_reason([x for x in bad if x])
    elif cause == "gear A speed":
        v.reason = (f"in gear {a} the motor would exceed its speed limit ({states[0][1]:.1f} > "
                    f"{motor.w_max:.1f} rad/s).")
    elif cause == "gear A torque":
        v.reason = _torque_reason(a, states[0][2], states[0][3], " at the start")
    elif cause == "premise":
        v.reason = ("no verdict: the motor brakes, but the off-going element carries torque in "
                    "the direction it would slip as the motor speeds up to gear-B speed, so "
                    "the inertia phase could come first (Theorem 3's order), which the braking "
                    "check does not decide.")
    elif cause in ("transfer drives", "inertia drives", "hold drives"):
        phase = {"transfer drives": "the torque phase", "inertia drives": "the inertia phase",
                 "hold drives": "the wait at the speed limit"}[cause]
        v.reason = (f"in {phase} the on-coming element {sh.on}, slipping below gear-{g_b} "
                    "speed, would have to drive the input instead of braking it, which a "
                    "friction element cannot: no no-jerk shift by the braking construction.")
    elif cause == "transfer speed":
        v.reason = (f"in the torque phase the motor would exceed its speed limit in gear {a} "
                    f"(> {motor.w_max:.1f} rad/s).")
    elif cause == "transfer torque":
        v.reason = (f"in the torque phase at gear-{a} speed the motor would need "
                    f"{float(b['T_m_transfer']):.1f} N m, beyond its torque and power limits: "
                    "no no-jerk shift is possible.")
    elif cause == "clutch rate":
        v.reason = (f"handing the braking torque over in t_tr = {t_tr:g} s needs "
                    f"{float(b['clutch_rate']) / 1e3:.1f} kN m/s, over the clutch torque-rate "
                    f"limit of {dTdt_max / 1e3:.1f} kN m/s.")
    elif cause == "not decided":
        v.values["not_decided_after_steps"] = MAX_STEPS
        v.reason = (f"not decided: the inertia phase took {MAX_STEPS} integration steps "
                    f"without reaching gear-{g_b} speed, the speed limit or the {HORIZON:g} s "
                    "horizon (a stiff phase), so gearsym gives no verdict rather than "
                    "integrate without bound.")
    elif cause == "never":
        v.reason = (f"the motor never reaches gear-{g_b} speed before the vehicle stops or "
                    f"within {HORIZON:g} s: no no-jerk downshift.")
    elif cause == "speed":
        v.reason = (f"the motor would reach its speed limit ({motor.w_max:.1f} rad/s) before "
                    f"gear-{g_b} speed, which does not come down while the vehicle does not "
                    "slow: no no-jerk downshift.")
    elif cause == "hold torque":
        v.reason = (f"waiting at its speed limit for gear-{g_b} speed to come down, the motor "
                    f"would need {float(b['T_m_hold']):.1f} N m, beyond "
                    f"{motor.T_avail(motor.w_max):.1f} N m: no no-jerk downshift.")
    elif cause == "gear B torque":
        v.reason = _torque_reason(g_b, states[1][2], states[1][3],
                                  f" at the shift's end ({t_s:.3f} s, {w_s:.1f} rad/s)")
    elif cause == "sync time":
        v.reason = f"the motor synchronises after {t_s:.3f} s, longer than {max_sync_time} s."
    else:
        wait = (f", after waiting at its speed limit from {float(b['t_wait']):.3f} s"
                if np.isfinite(b["t_wait"]) else "")
        if np.isfinite(b["w_hold"]):
            wait = (f", after waiting at {float(b['w_hold']):.1f} rad/s for the vehicle to slow "
                    f"to where gear {g_b} is within the motor's limits")
        v.reason = (f"the on-coming element takes the braking torque at gear-{a} speed within "
                    f"t_tr = {t_tr:g} s, then the motor synchronises with gear {g_b} after "
                    f"t_s = {t_s:.3f} s at {w_s:.1f} rad/s{wait}; the motor brakes within its "
                    f"limits in gear {a} at the start ({abs(states[0][2]):.1f} of "
                    f"{states[0][3]:.1f} N m) and in gear {g_b} at the end "
                    f"({abs(states[1][2]):.1f} of {states[1][3]:.1f} N m) (paper, scenario 3).")
    return v
