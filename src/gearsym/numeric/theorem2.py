"""Theorem 2: an upshift off a friction element; a speed phase at the motor limit to Delta_M,
then a torque transfer that must end with Delta_S >= 0 (Eq:Th2E1-Eq:Th2T2)."""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import GearsymError
from ..generated import cform
from .adapters import affine, conditions, failed_conditions, no_verdict
from .inertia_b import INERTIA_PREMISE, inertia_after, no_phase_reason
from .types import TRANSFER_PROFILES, Motor, Scenario, Shift, Verdict

#: Theorem 2's sign conditions (section 4.2.2; gearsym.generated.cform.CONDITIONS).
PREMISES = ("transfer_slows_input", "motor_drives_input_B_open")
#: The premise under which the rate-limited transfer is proved the best admissible one
#: (docs/theorem2.md): the on-coming torque of the transfer does not depend on w_in or T_m
#: (``premise_failed`` where a shift fails it and no transfer suffices).
BEST_PREMISE = "on_coming_torque_independent_of_input"


@dataclass(frozen=True)
class Theorem2Model:
    """Affine phase maps of one shift and scenario, sampled from the generated functions.

    Speed phase (T_B = 0): w_in' = a0 + a_w w_in + a_o w_out + a_T T_m, and the off-going
    torque T_A = b0 + b_w w_in + b_o w_out + b_T T_m that keeps the output on its no-jerk
    trajectory. Torque phase: w_in' = c0 + c_w w_in + c_o w_out + c_T T_m + c_A T_A.
    """

    sh: Shift
    sc: Scenario
    motor: Motor
    ramp_rate: float  # largest dT_m/dt the clutch torque-rate limit allows, N m/s
    speed: tuple[float, np.ndarray]
    torque_A: tuple[float, np.ndarray]
    transfer: tuple[float, np.ndarray]
    dTdt_max: float = math.inf  # N m/s, every element's torque-rate limit

    def w_out(self, t):
        return self.sc.w_out0 + self.sc.a_out * t

    def T_m(self, t, w):
        if math.isinf(self.ramp_rate):  # uncoupled (C5 = 0): the motor torque may jump
            return self.motor.T_avail(w)
        return min(self.T_ramp(t, w), self.motor.T_avail(w))

    def T_ramp(self, t, w):
        """The motor's ramp in a coupled model: the rising torque that moves the speed phase's
        T_A at exactly dTdt_max (T_A follows T_m at -C5/C7, toward zero in the dbt, away from
        it where -C5/C7 has T_A's sign, and drifts a little with w_in and w_out through the
        damping)."""
        c0, g = self.torque_A
        w0 = self.sh.consts["r_A"] * self.sc.w_out0
        T_A0 = c0 + g[0] * w0 + g[1] * self.sc.w_out0 + g[2] * self.sc.T_m0
        T_A = T_A0 + math.copysign(self.dTdt_max, g[2]) * t
        return (T_A - c0 - g[0] * w - g[1] * self.w_out(t)) / g[2]

    def dw_speed(self, t, w):
        c0, g = self.speed
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w)

    def T_A(self, t, w):
        c0, g = self.torque_A
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w)

    def dw_transfer(self, t, w, T_A):
        c0, g = self.transfer
        return c0 + g[0] * w + g[1] * self.w_out(t) + g[2] * self.T_m(t, w) + g[3] * T_A

    def dw_held(self, t, w, T_A):
        """dw_transfer with the motor speed limit kept: at w_max the motor torque is held
        below the limit so that the speed does not rise further (Batch.dw_held)."""
        d = self.dw_transfer(t, w, T_A)
        return 0.0 if w >= self.motor.w_max and d > 0 else d

    def delta(self, t, w):
        return w - self.sh.consts["r_A"] * self.w_out(t)

    def held_torque(self, t, w):
        """The off-going torque in the direction it transmits, sign(k_A) T_A: Eq:T1 keeps it
        >= 0 while the element slips (Delta_M > 0); it reaches 0 where the element releases."""
        return math.copysign(1.0, self.sh.consts["k_A"]) * self.T_A(t, w)

    @functools.cached_property
    def batch(self):
        """This model as a one-point :class:`.theorem2_batch.Batch` (the rate-limited transfer
        is integrated by the batch code for ``check`` and ``map`` alike)."""
        from .theorem2_batch import Batch

        sc = self.sc
        return Batch(self.sh, self.motor, self.dTdt_max, np.array([sc.w_out0], float),
                     np.array([sc.a_out], float), np.array([sc.T_o], float),
                     np.array([sc.T_m0], float))


def integrate(phase: str, *args, **kwargs):
    """solve_ivp with LSODA, which turns to a stiff method where a light shaft with strong
    damping makes a phase stiff (RK45 would take billions of steps: a hang); a failure
    (that LSODA also reports as a warning) is an error."""
    message = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            sol = solve_ivp(*args, method="LSODA", **kwargs)
            if not sol.success:
                message = sol.message
        except ValueError as e:  # LSODA's steps collapsed (times no longer increasing)
            message = str(e)
    if message is not None:
        raise GearsymError(f"the {phase} cannot be integrated at these values "
                           f"({message}); the shaft dynamics are too stiff (a very light "
                           "shaft with strong damping).")
    return sol


def theorem2_model(sh: Shift, sc: Scenario, motor: Motor, dTdt_max: float) -> Theorem2Model:
    fixed = {"dw_out": sc.a_out, "T_o": sc.T_o}
    speed = affine(cform.open_B, sh.consts, "dw_in", ("w_in", "w_out", "T_m"), fixed)
    torque_A = affine(cform.open_B, sh.consts, "T_A", ("w_in", "w_out", "T_m"), fixed)
    transfer = affine(cform.transfer, sh.consts, "dw_in", ("w_in", "w_out", "T_m", "T_A"),
                      fixed)
    # In the speed phase T_A follows T_m with gain dT_A/dT_m (-C5/C7): a motor torque step
    # would be a clutch torque step (section 4.2.2), so T_m ramps within the rate limit.
    gain = abs(torque_A[1][2])
    ramp = math.inf if gain < 1e-12 else dTdt_max / gain
    return Theorem2Model(sh, sc, motor, ramp, speed, torque_A, transfer, dTdt_max)


def speed_phase(m: Theorem2Model, target: float | None, t_max: float = 20.0):
    """Integrate the speed phase from gear-A speed until Delta_M = target, the motor speed
    limit, Delta_M stops growing, or the off-going torque falls to zero (``"released"``: in a
    coupled model, C5 != 0, T_A follows T_m, and Eq:T1 forbids it to pass zero while the
    element slips; at zero the element hands over with nothing left to transfer).
    Returns (t1, w_in(t1), reason)."""
    w0 = m.sh.consts["r_A"] * m.sc.w_out0

    def rhs(t, y):
        return [m.dw_speed(t, y[0])]

    def reach(t, y):
        return m.delta(t, y[0]) - target

    def limit(t, y):
        return y[0] - m.motor.w_max

    def stall(t, y):  # d(Delta_M)/dt = 0 after the start
        return m.dw_speed(t, y[0]) - m.sh.consts["r_A"] * m.sc.a_out if t > 1e-9 else 1.0

    def released(t, y):
        return m.held_torque(t, y[0])

    events = [limit, stall, released] + ([reach] if target is not None else [])
    for e in events:
        e.terminal = True
    limit.direction, stall.direction, released.direction = 1, -1, -1
    if target is not None:
        reach.direction = 1
        if target <= 0:
            return 0.0, w0, "target"
    sol = integrate("Theorem 2 speed phase", rhs, (0.0, t_max), [w0], events=events,
                    rtol=1e-9, atol=1e-9, max_step=0.05)
    names = ["speed limit", "stall", "released"] + (["target"] if target is not None else [])
    for name, te, ye in zip(names, sol.t_events, sol.y_events):
        if len(te):
            return float(te[0]), float(ye[0][0]), name
    return float(sol.t[-1]), float(sol.y[0, -1]), "time"


PROFILES = TRANSFER_PROFILES


def released_at(held_torque, motor: Motor):
    """Whether the off-going torque in its direction (``held_torque``) has fallen to zero:
    within :data:`.theorem2_batch.RELEASED` of T_max (the speed phase's ``released`` event
    locates the zero far better)."""
    from .theorem2_batch import RELEASED

    return held_torque <= RELEASED * motor.T_max


def transfer_phase(m: Theorem2Model, t1: float, w1: float, t_tr: float,
                   profile: str = "linear") -> tuple[float, float]:
    """Torque transfer from (t1, w1), the motor held at its speed limit. ``"linear"``: T_A
    ramped linearly to zero over t_tr (the paper's figures); ``"rate-limited"``: the best
    admissible transfer, T_A falling at the largest rate every element's limit allows
    (:func:`.theorem2_batch.rate_limited_transfer`; docs/theorem2.md). Returns (Delta_S,
    smallest Delta_M during the transfer)."""
    if profile == "rate-limited":
        return rate_limited(m, t1, w1, t_tr)[:2]
    T_A1 = m.T_A(t1, w1)
    if released_at(m.held_torque(t1, w1), m.motor):  # nothing left to transfer
        return float(m.delta(t1, w1)), float(m.delta(t1, w1))
    path = held_path(m, lambda t: T_A1 * (1 - (t - t1) / t_tr), t1, w1, t1 + t_tr, t_tr / 20)
    ts = np.linspace(t1, t1 + t_tr, 41)
    deltas = m.delta(ts, path(ts))
    return float(deltas[-1]), float(deltas.min())


def held_path(m: Theorem2Model, T_A, t1: float, w1: float, t2: float, max_step: float):
    """w_in(t) on [t1, t2] of the transfer with off-going torque ``T_A(t)``, the motor at its
    limit and held at the speed limit (w_in' = 0 while the limit torque would raise it),
    integrated piecewise between the events where the hold starts and ends (a discontinuous
    right-hand side would make the solver crawl). Returns a vectorised w_in(t)."""
    w_lim = m.motor.w_max
    pieces: list[tuple[float, float, object]] = []
    t, w = t1, w1
    for _ in range(64):
        if t >= t2:
            break
        if w >= w_lim and m.dw_transfer(t, w, T_A(t)) > 1e-12:
            w_held = w

            def release(tt, y, w_held=w_held):
                return m.dw_transfer(tt, w_held, T_A(tt))

            release.terminal, release.direction = True, -1
            sol = integrate("Theorem 2 torque-transfer phase", lambda tt, y: [0.0], (t, t2),
                            [w], events=[release], rtol=1e-9, atol=1e-9, max_step=max_step)
            end = float(sol.t[-1])
            pieces.append((t, end, w_held))
            t = end
            continue

        def hit(tt, y):
            return y[0] - w_lim

        hit.terminal, hit.direction = True, 1
        sol = integrate("Theorem 2 torque-transfer phase",
                        lambda tt, y: [m.dw_transfer(tt, y[0], T_A(tt))], (t, t2), [w],
                        events=[hit], rtol=1e-9, atol=1e-9, dense_output=True,
                        max_step=max_step)
        end = float(sol.t[-1])
        pieces.append((t, end, sol.sol))
        t, w = end, (w_lim if len(sol.t_events[0]) else float(sol.y[0, -1]))
    if t < t2:  # the hold chattered: the rest at the limit
        pieces.append((t, t2, min(w, w_lim)))

    def at(ts):
        ts = np.atleast_1d(np.asarray(ts, float))
        out = np.empty_like(ts)
        for k, tt in enumerate(ts):
            for a, b, f in pieces:
                if tt <= b or (a, b, f) == pieces[-1]:
                    out[k] = f if isinstance(f, float) else float(f(min(max(tt, a), b))[0])
                    break
        return out

    return at


def rate_limited(m: Theorem2Model, t1: float, w1: float, t_tr: float
                 ) -> tuple[float, float, float]:
    """The rate-limited transfer from (t1, w1): (Delta_S, smallest Delta_M, duration s)."""
    ds, low, dur = rate_limited_many(m, [t1], [w1], t_tr)
    return float(ds[0]), float(low[0]), float(dur[0])


def rate_limited_many(m: Theorem2Model, t1s, w1s, t_tr: float):
    """The rate-limited transfer from several starts at once (the batch code on copies of
    this one point): arrays (Delta_S, smallest Delta_M, duration s)."""
    from .theorem2_batch import rate_limited_transfer

    n = len(t1s)
    return rate_limited_transfer(m.batch, np.zeros(n, dtype=np.int64),
                                 np.asarray(t1s, float), np.asarray(w1s, float), t_tr)


def delta_s(m: Theorem2Model, delta_m: float, t_tr: float,
            profile: str = "linear") -> tuple[float, float]:
    """(Delta_S, smallest Delta_M during the transfer) for a torque transfer started at
    Delta_M (Theorem 2). No jerk needs the smallest to stay >= 0: the off-going element must
    not reverse its torque."""
    t1, w1, _ = speed_phase(m, delta_m)
    return transfer_phase(m, t1, w1, t_tr, profile)


def theorem2_search(m: Theorem2Model, t_tr: float, samples: int = 17,
                    profile: str = "linear"):
    """The largest reachable Delta_M and the smallest sufficient one (Theorem 2).

    Delta_S is not monotone in Delta_M where the speed phase stalls (the last rad/s take long
    while the output speeds up and the power-limited torque falls), so every reachable
    Delta_M counts: the transfer's smallest Delta_M is sampled on ``samples`` points of
    [0, Delta_M_max] and the first sufficient one refined by brentq. The speed phase is
    integrated once (dense output); each candidate transfer starts from it.
    Returns (Delta_M_max, Delta_M_required or None, Delta_S from Delta_M_max, speed-phase
    duration, what ended it).
    """
    t_max, w_max, stop = speed_phase(m, None)
    dm_max = max(m.delta(t_max, w_max), 0.0)
    tol = 1e-9 * (1 + abs(dm_max))
    w0 = m.sh.consts["r_A"] * m.sc.w_out0
    if t_max > 0:
        dense = integrate("Theorem 2 speed phase", lambda t, y: [m.dw_speed(t, y[0])],
                          (0.0, t_max), [w0], dense_output=True, rtol=1e-9, atol=1e-9,
                          max_step=0.05).sol
    else:
        def dense(t):
            return np.array([w0])

    def start(x: float) -> tuple[float, float]:  # first time the speed phase reaches x
        if x <= 0 or t_max <= 0:
            return 0.0, w0
        if x >= dm_max:
            return t_max, w_max
        t1 = brentq(lambda t: m.delta(t, dense(t)[0]) - x, 0.0, t_max, xtol=1e-12)
        return t1, float(dense(t1)[0])

    def low(x: float) -> float:
        return transfer_phase(m, *start(x), t_tr, profile)[1]

    xs = np.linspace(0.0, dm_max, samples) if dm_max > 0 else np.zeros(1)
    if profile == "rate-limited":  # every candidate in one call of the batch code
        def lows_at(points):
            st = [start(x) for x in points]
            return rate_limited_many(m, [a for a, _ in st], [b for _, b in st], t_tr)[1]

        ds, lo, _ = rate_limited_many(m, [t_max] + [start(x)[0] for x in xs],
                                      [w_max] + [start(x)[1] for x in xs], t_tr)
        ds_max, lows = float(ds[0]), [float(v) for v in lo[1:]]
        first = next((i for i, v in enumerate(lows) if v >= -tol), None)
        if first is None or first == 0:
            return dm_max, (None if first is None else 0.0), ds_max, t_max, stop
        a, c = float(xs[first - 1]), float(xs[first])
        while c - a > 1e-4:  # the first sufficient Delta_M, 8 points a round
            pts = np.linspace(a, c, 10)[1:-1]
            ok = np.flatnonzero(lows_at(pts) >= -tol)
            k = int(ok[0]) if len(ok) else len(pts)
            a, c = (float(pts[k - 1]) if k > 0 else a), (float(pts[k]) if k < len(pts) else c)
        return dm_max, c, ds_max, t_max, stop
    ds_max = transfer_phase(m, t_max, w_max, t_tr, profile)[0]
    lows = [low(x) for x in xs]
    first = next((i for i, lo in enumerate(lows) if lo >= -tol), None)
    if first is None:
        required = None
    elif first == 0:
        required = 0.0
    else:
        required = brentq(low, xs[first - 1], xs[first], xtol=1e-4)
    return dm_max, required, ds_max, t_max, stop


def theorem2(sh: Shift, sc: Scenario, motor: Motor, t_tr: float, dTdt_max: float,
             profile: str = "rate-limited") -> Verdict:
    """Theorem 2: exists Delta_M >= 0 reachable at the motor limit with Delta_S >= 0
    (Eq:Th2E1-Eq:Th2T2), over every admissible transfer inside the window t_tr (``profile``
    ``"rate-limited"``, the best one) or the paper's linear ramp over t_tr (``"linear"``)."""
    if profile not in PROFILES:
        raise GearsymError(f"--transfer-profile {profile!r}: expected one of "
                           f"{', '.join(PROFILES)}.")
    v = Verdict(sh.arch, sh.name, None, "2", "")
    cond = conditions(sh)
    v.conditions = cond
    if sc.T_A0 * sh.consts["k_A"] <= 0:
        v.reason = ("no verdict: the off-going element would have to slip against its torque "
                    "to raise the motor speed (sign of T_A k_A), outside Theorem 2's strategy.")
        return v
    failed = failed_conditions(cond, PREMISES)
    if failed:
        return no_verdict(v, failed)
    m = theorem2_model(sh, sc, motor, dTdt_max)
    dm_max, required, ds_max, t_max, stop = theorem2_search(m, t_tr, profile=profile)
    v.feasible = required is not None
    t1 = None if required is None else speed_phase(m, required)[0]
    v.values = {"delta_m_max_rad_s": dm_max, "delta_m_required_rad_s": required,
                "delta_s_rad_s": ds_max, "speed_phase_s": t_max, "transfer_start_s": t1,
                "speed_phase_end": stop, "motor_ramp_rate_Nm_s": m.ramp_rate,
                "transfer_time_s": t_tr, "transfer_profile": profile}
    why = {"speed limit": "the motor speed limit", "stall": "Delta_M stops growing",
           "time": "the integration horizon",
           "released": "the off-going element releases"}[stop]
    if profile == "linear":
        shape = f"a {t_tr:g} s linear torque transfer"
        duration = t_tr
    else:
        t1, w1 = ((t_max, w_max_of(m, t_max, dm_max)) if required is None
                  else speed_phase(m, required)[:2])
        duration = rate_limited(m, t1, w1, t_tr)[2]
        v.values["transfer_duration_s"] = duration
        shape = (f"the fastest torque transfer the rate limit dTdt_max = {dTdt_max:g} N m/s "
                 f"allows ({duration:.3g} s, the off-going torque falling at the limit)")
    if v.feasible and stop == "released":
        v.reason = (f"raising the motor torque within dTdt_max releases the off-going element "
                    f"at Delta_M = {dm_max:.3g} rad/s: its torque follows the motor's in this "
                    "coupled model and falls to zero while it slips (Eq:T1), so the on-coming "
                    f"element takes over from there; {shape} started from Delta_M = "
                    f"{required:.1f} rad/s (the smallest that suffices) also ends with "
                    "Delta_S >= 0, the motor within its speed limit.")
    elif v.feasible:
        v.reason = (f"raising the motor speed at the motor limit reaches Delta_M = "
                    f"{dm_max:.1f} rad/s ({why}); {shape} started from Delta_M = "
                    f"{required:.1f} rad/s (the smallest that suffices) ends with "
                    "Delta_S >= 0, the motor within its speed limit.")
    elif profile == "linear":
        v.reason = (f"at the motor limit Delta_M reaches only {dm_max:.1f} rad/s ({why}); "
                    f"{shape} from any reachable Delta_M reverses the off-going torque (from "
                    f"the largest it ends at Delta_S = {ds_max:.1f} rad/s). Another transfer "
                    "shape may avoid the jerk: this is the paper's ramp, not a limit of the "
                    "hardware (without --transfer-profile linear gearsym decides over every "
                    "admissible transfer).")
    elif duration > t_tr * (1 + 1e-12):
        v.reason = (f"the off-going torque cannot fall to zero inside the transfer window "
                    f"t_tr = {t_tr:g} s within the rate limit dTdt_max = {dTdt_max:g} N m/s "
                    f"on every element (the fastest transfer takes {duration:.3g} s): no "
                    "admissible transfer exists, jerk is unavoidable.")
    elif best_is_proved(m.sh):
        v.reason = (f"at the motor limit Delta_M reaches only {dm_max:.1f} rad/s ({why}); "
                    f"even {shape}, the best admissible one, reverses the off-going torque "
                    f"from every reachable Delta_M (from the largest it ends at Delta_S = "
                    f"{ds_max:.1f} rad/s, the motor held at its speed limit): jerk is "
                    "unavoidable.")
    else:  # not proved unavoidable: no verdict, so that --method auto asks the oracle
        v.feasible = None
        v.values["premise_failed"] = BEST_PREMISE
        v.reason = (f"no verdict: at the motor limit Delta_M reaches only {dm_max:.1f} rad/s "
                    f"({why}) and {shape} reverses the off-going torque from every reachable "
                    f"Delta_M (from the largest it ends at Delta_S = {ds_max:.1f} rad/s), but "
                    "here the on-coming torque depends on the input speed or the motor torque "
                    f"(premise {BEST_PREMISE} fails), where docs/theorem2.md does not prove "
                    "this transfer the best one: jerk is not proved unavoidable.")
    if v.feasible:
        _inertia(v, m, *speed_phase(m, required)[:2], t_tr, profile)
    return v


def _inertia(v: Verdict, m: Theorem2Model, t1: float, w1: float, t_tr: float,
             profile: str) -> None:
    """The rate-limited inertia phase after the transfer from (t1, w1) (:mod:`.inertia_b`),
    from the motor torque the transfer ends with: its duration in the verdict (check judges
    gear B at its end), no verdict where none is found."""
    from .theorem2_batch import transfer_end

    at = np.zeros(1, np.int64)
    t_end, _, M0 = transfer_end(m.batch, at, [t1], [w1], t_tr, profile)
    d = float(inertia_after(m.batch, at, [m.sc.T_o], t_end, M0)[0])
    if np.isfinite(d):
        v.values["inertia_duration_s"] = d
        return
    v.feasible = None
    v.values["inertia_duration_s"] = None
    v.values["premise_failed"] = INERTIA_PREMISE
    v.reason = no_phase_reason(v.reason)


def best_is_proved(sh: Shift) -> bool:
    """Whether docs/theorem2.md's proof that the rate-limited transfer is the best admissible
    one covers this shift: the on-coming torque of the transfer does not depend on w_in or
    T_m (the fall rate is then one constant)."""
    _, g = affine(cform.transfer, sh.consts, "T_B", ("w_in", "w_out", "T_m", "T_A"))
    return abs(g[0]) < 1e-12 and abs(g[2]) < 1e-12


def w_max_of(m: Theorem2Model, t: float, delta_m: float) -> float:
    """The input speed at time t where Delta_M = delta_m."""
    return delta_m + m.sh.consts["r_A"] * m.w_out(t)
