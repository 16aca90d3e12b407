"""Theorem 2 for many scenarios at once (Eq:Th2E1-Eq:Th2T2): the speed phase at the motor
limit and the torque transfer integrated for every point together.

The scalar solver (:mod:`.theorem2`) integrates one scenario with ``solve_ivp``. Here the
speed phase is advanced for every point of a batch in the same NumPy operations by the same
Dormand-Prince pair, with a step size per point, and the transfers by fixed RK4 steps; each
point keeps its own events (motor speed limit, stall of Delta_M, the integration horizon, the
start of each candidate transfer), located inside a step on the cubic Hermite interpolant.
The search is the scalar one, point by point: 17 candidate Delta_M evenly on
[0, Delta_M_max], the first whose transfer keeps Delta_M >= 0 refined to the smallest
sufficient one (here by the Illinois method instead of brentq). ``docs/envelope.md`` gives the
agreement with the scalar solver.
"""

from __future__ import annotations

import math

import numpy as np

from ..generated import cform
from .adapters import affine, call
from .ode import cross, dopri, hermite, next_step, rk4
from .types import Motor, Shift

#: The transfer takes ``TRANSFER_STEPS`` fixed RK4 steps (its 41 sample points are the scalar
#: solver's).
TRANSFER_STEPS = 80
#: an off-going torque within this share of T_max of zero has released (theorem2.RELEASED)
RELEASED = 1e-6
HORIZON = 20.0  # s, the scalar speed_phase's t_max
SAMPLES = 17


def _gains(sh: Shift, fn, output: str, variables: tuple[str, ...]) -> np.ndarray:
    return affine(fn, sh.consts, output, variables, {"dw_out": 0.0, "T_o": 0.0})[1]


class Batch:
    """The affine phase maps of one shift over arrays of scenarios (see Theorem2Model)."""

    def __init__(self, sh: Shift, motor: Motor, dTdt_max: float, w_out0, a_out, T_o, T_m0):
        self.sh, self.motor = sh, motor
        self.r_A = sh.consts["r_A"]
        self.k_sign = math.copysign(1.0, sh.consts["k_A"])
        self.w_out0, self.a_out = np.asarray(w_out0, float), np.asarray(a_out, float)
        self.T_m0 = np.asarray(T_m0, float)
        state = {"w_in": 0.0, "w_out": 0.0, "T_m": 0.0, "dw_out": self.a_out, "T_o": T_o}
        ob = call(cform.open_B, sh.consts, state)
        tr = call(cform.transfer, sh.consts, state | {"T_A": 0.0})
        self.s0, self.sg = ob["dw_in"], _gains(sh, cform.open_B, "dw_in", ("w_in", "w_out", "T_m"))
        self.a0, self.ag = ob["T_A"], _gains(sh, cform.open_B, "T_A", ("w_in", "w_out", "T_m"))
        self.t0 = tr["dw_in"]
        self.tg = _gains(sh, cform.transfer, "dw_in", ("w_in", "w_out", "T_m", "T_A"))
        # The on-coming torque of the transfer, T_B = b0 + bg . (w_in, w_out, T_m, T_A): its
        # rate binds the rate-limited transfer (every element within dTdt_max).
        self.b0 = tr["T_B"]
        self.bg = _gains(sh, cform.transfer, "T_B", ("w_in", "w_out", "T_m", "T_A"))
        self.dTdt_max = dTdt_max
        gain = abs(self.ag[2])
        self.ramp = math.inf if gain < 1e-12 else dTdt_max / gain

        self._fold()
        # the speed phase's T_A in gear A (at t = 0, w_in = r_A w_out0, T_m = T_m0)
        self.TA0 = self.ap0 + self.ag[0] * self.r_A * self.w_out0 + self.ag[2] * self.T_m0

    def _fold(self):
        """Per-point constants of the right-hand sides, w_out(t) folded in."""
        g, h, k = self.sg, self.ag, self.tg
        self.sp0, self.sp1 = self.s0 + g[1] * self.w_out0, g[1] * self.a_out
        self.ap0, self.ap1 = self.a0 + h[1] * self.w_out0, h[1] * self.a_out
        self.tp0, self.tp1 = self.t0 + k[1] * self.w_out0, k[1] * self.a_out
        q = self.bg
        self.bp0, self.bp1 = self.b0 + q[1] * self.w_out0, q[1] * self.a_out

    _PER_POINT = ("w_out0", "a_out", "T_m0", "s0", "a0", "t0", "sp0", "sp1", "ap0", "ap1",
                  "tp0", "tp1", "b0", "bp0", "bp1", "TA0")

    def take(self, idx) -> Batch:
        """The same maps for the points ``idx`` only (so the right-hand sides index
        nothing)."""
        sub = object.__new__(Batch)
        sub.__dict__.update(self.__dict__)
        for name in self._PER_POINT:
            setattr(sub, name, getattr(self, name)[idx])
        return sub

    def _at(self, name, idx):
        a = getattr(self, name)
        return a if idx is None else a[idx]

    def T_avail(self, w):
        m = self.motor  # P_max / w is huge for w <= 0, so T_max holds there
        return np.minimum(m.T_max, m.P_max / np.maximum(w, 1e-300))

    def T_m(self, idx, t, w):
        avail = self.T_avail(w)
        if math.isinf(self.ramp):
            return avail
        return np.minimum(self.T_ramp(idx, t, w), avail)

    def T_ramp(self, idx, t, w):
        """The motor's ramp in a coupled model: the rising torque that moves T_A of the speed
        phase from its gear-A value at exactly dTdt_max (Theorem2Model.T_ramp)."""
        h = self.ag
        T_A = self._at("TA0", idx) + math.copysign(self.dTdt_max, h[2]) * t
        return (T_A - self._at("ap0", idx) - self._at("ap1", idx) * t - h[0] * w) / h[2]

    def dT_ramp(self, idx, dw):
        """d/dt of :meth:`T_ramp` where the input accelerates at ``dw``."""
        h = self.ag
        return (math.copysign(self.dTdt_max, h[2]) - self._at("ap1", idx) - h[0] * dw) / h[2]

    def w_out(self, idx, t):
        return self._at("w_out0", idx) + self._at("a_out", idx) * t

    def dw_speed(self, idx, t, w):
        g = self.sg
        return (self._at("sp0", idx) + self._at("sp1", idx) * t + g[0] * w
                + g[2] * self.T_m(idx, t, w))

    def T_A(self, idx, t, w):
        g = self.ag
        return (self._at("ap0", idx) + self._at("ap1", idx) * t + g[0] * w
                + g[2] * self.T_m(idx, t, w))

    def dw_transfer(self, idx, t, w, T_A):
        g = self.tg
        return (self._at("tp0", idx) + self._at("tp1", idx) * t + g[0] * w
                + g[2] * self.T_m(idx, t, w) + g[3] * T_A)

    def delta(self, idx, t, w):
        return w - self.r_A * self.w_out(idx, t)

    def held_torque(self, idx, t, w):
        """sign(k_A) T_A of the speed phase, >= 0 while the off-going element slips (Eq:T1);
        0 where it releases (Theorem2Model.held_torque)."""
        return self.k_sign * self.T_A(idx, t, w)

    def dw_held(self, idx, t, w, T_A):
        """The transfer's input acceleration with the motor speed limit kept: at w_max the
        motor torque is held below T_avail so that w_in' = 0 where the limit torque would
        raise the speed further (as the speed phase stops at the limit). Returns (w_in',
        held mask)."""
        free = self.dw_transfer(idx, t, w, T_A)
        held = (w >= self.motor.w_max) & (free > 0)
        return np.where(held, 0.0, free), held

    def transfer_T_m(self, idx, t, w, T_A):
        """The motor torque of the transfer at (t, w, T_A): at its limit (still ramping in a
        coupled model), or held below it at the speed limit, where w_in' = 0 fixes it
        (:meth:`dw_held`)."""
        free = self.T_m(idx, t, w)
        g = self.tg
        with np.errstate(divide="ignore", invalid="ignore"):
            held = -(self._at("tp0", idx) + self._at("tp1", idx) * t + g[0] * w
                     + g[3] * T_A) / g[2]
        return np.where(self.dw_held(idx, t, w, T_A)[1], held, free)

    def fall_rate(self, idx, t, w, T_A, sign):
        """The largest rate at which |T_A| may fall (N m/s) with |dT_A/dt| <= dTdt_max and
        |dT_B/dt| <= dTdt_max: dT_B/dt = q + p dT_A/dt along the transfer, where q is the
        drift of T_B through w_out, w_in and T_m (the motor at its limit, or held at the
        speed limit) and p its gain in T_A."""
        return self.fall(idx, t, w, T_A, sign)[0]

    def fall(self, idx, t, w, T_A, sign):
        """(:meth:`fall_rate`, the input acceleration :meth:`dw_held` gives there)."""
        R = self.dTdt_max
        g, q_ = self.tg, self.bg
        dw, held = self.dw_held(idx, t, w, T_A)
        m = self.motor
        power = m.P_max < m.T_max * w
        w_p = np.where(power, w, 1.0)  # power-limited: w > P_max / T_max > 0
        dTm_free = np.where(power, -m.P_max / w_p ** 2, 0.0) * dw
        if math.isfinite(self.ramp):  # T_m still ramping up to the limit (coupled models)
            ramping = self.T_ramp(idx, t, w) < self.T_avail(w)
            dTm_free = np.where(ramping, self.dT_ramp(idx, dw), dTm_free)
        # (a gain that is exactly zero contributes nothing, even against an infinite rate)
        q_free = (self._at("bp1", idx) + (q_[0] * dw if q_[0] else 0.0)
                  + (q_[2] * dTm_free if q_[2] else 0.0))
        # held: T_m = -(tp0 + tp1 t + g0 w + g3 T_A) / g2 with w' = 0
        q_held = self._at("bp1", idx) - (q_[2] * self._at("tp1", idx) / g[2] if q_[2] else 0.0)
        p = np.where(held, q_[3] - (q_[2] * g[3] / g[2] if q_[2] else 0.0), q_[3])
        q = np.where(held, q_held, q_free)
        gs = p * sign
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = np.where(gs > 0, (q + R) / gs, (q - R) / gs)
        r = np.where(np.abs(gs) < 1e-12, R, np.minimum(R, hi))
        r = np.where(np.isnan(r), 1e-9 * R, r)  # a drift beyond numbers: no admissible fall
        return np.clip(r, 1e-9 * R, R), dw


RTOL, ATOL = 1e-9, 1e-9  # the scalar solver's
MAX_STEP = 0.05  # s, the scalar solver's


def speed_phase(b: Batch, idx: np.ndarray, thresholds: np.ndarray | None = None,
                t0=None, w0=None, until_last: bool = False):
    """Integrate the speed phase of points ``idx`` (adaptive Dormand-Prince, a step size per
    point) from gear-A speed (or per-point ``t0``, ``w0``) until the motor speed limit, the
    stall of Delta_M, the release of the off-going element (its torque falls to zero) or the
    horizon (the scalar ``speed_phase`` with no target).

    Returns (t_end, w_end, reason code 0 speed limit / 1 stall / 2 time / 3 last threshold /
    4 released)
    and, with ``thresholds`` (shape (len(idx), K), increasing Delta_M values per point), the
    first time at which Delta_M reaches each (nan where it does not); ``until_last`` stops
    each point at its last threshold.
    """
    n = len(idx)
    r_A, w_lim = b.r_A, b.motor.w_max
    t = np.zeros(n) if t0 is None else np.array(t0, float, copy=True)
    w = r_A * b.w_out0[idx] if w0 is None else np.array(w0, float, copy=True)
    d = b.dw_speed(idx, t, w)
    a_r_all = r_A * b.a_out[idx]
    t_end, w_end = t.copy(), w.copy()
    code = np.full(n, 2, dtype=np.int8)
    K = 0 if thresholds is None else thresholds.shape[1]
    t_hit = np.full((n, K), np.nan)
    next_k = np.zeros(n, dtype=np.int64)
    if K:  # thresholds at or below the start are reached at once
        dl = w - r_A * b.w_out(idx, t)
        at_once = thresholds <= dl[:, None]
        t_hit[at_once] = np.broadcast_to(t[:, None], (n, K))[at_once]
        next_k = at_once.sum(axis=1)
    # Delta_M falling at the start ends the phase at once (the scalar event fires at
    # t = 1e-9), unless the motor torque is still ramping up: then it dips and recovers, and
    # the stall event is armed once Delta_M grows.
    falling = (d - a_r_all <= 0) if t0 is None else np.zeros(n, bool)
    stalled = falling & (b.T_m(idx, t, w) >= b.T_avail(w) - 1e-12)
    armed = ~falling
    code[stalled] = 1
    done = stalled | ((next_k >= K) if (until_last and K) else False)
    code[done & ~stalled] = 3
    live = np.flatnonzero(~done)
    h = np.full(n, 1e-3)
    for _ in range(1_000_000):
        if not len(live):
            break
        cur = live
        ii = idx[live]
        tt, ww, dd = t[live], w[live], d[live]
        hh = np.minimum(np.minimum(h[live], MAX_STEP), HORIZON - tt)

        sub = b.take(ii)

        def f(ts, ws, sub=sub):
            return sub.dw_speed(None, ts, ws)

        w_new, d_new, err = dopri(f, tt, ww, dd, hh, RTOL, ATOL)
        h[live] = next_step(hh, err)
        acc = err <= 1.0
        if not acc.any():
            continue
        if not acc.all():
            sub = sub.take(acc)
        live, ii, tt, ww, dd, hh = live[acc], ii[acc], tt[acc], ww[acc], dd[acc], hh[acc]
        w_new, d_new = w_new[acc], d_new[acc]
        t_new = tt + hh
        a_r = a_r_all[live]
        stall_prev, stall_new = dd - a_r, d_new - a_r
        lim_prev, lim_new = ww - w_lim, w_new - w_lim
        with np.errstate(divide="ignore", invalid="ignore"):
            s_lim = np.where((lim_prev < 0) & (lim_new >= 0),
                             cross(ww, dd, w_new, d_new, hh, w_lim), np.inf)
            s_stall = np.where(armed[live] & (stall_prev > 0) & (stall_new <= 0),
                               stall_prev / (stall_prev - stall_new), np.inf)
        st = np.flatnonzero(np.isfinite(s_stall))
        if len(st):  # the stall time to the interpolant's accuracy: regula falsi on the RHS
            s_stall[st] = _stall_root(lambda ts, ws, j=st, q=sub: q.dw_speed(j, ts, ws), tt[st],
                                      ww[st], dd[st], w_new[st], d_new[st], hh[st], a_r[st])
        # the release: the off-going torque (its own sign) falls through zero in the step
        held_prev, held_new = sub.held_torque(None, tt, ww), sub.held_torque(None, t_new, w_new)
        s_rel = np.full(len(live), np.inf)
        rl = np.flatnonzero((held_prev > 0) & (held_new <= 0))
        if len(rl):
            s_rel[rl] = _root(lambda ts, ws, j=rl, q=sub: q.held_torque(j, ts, ws), tt[rl],
                              ww[rl], dd[rl], w_new[rl], d_new[rl], hh[rl], held_prev[rl],
                              held_new[rl])
        s_time = np.where(t_new >= HORIZON - 1e-12, 1.0, np.inf)
        # Still falling when the ramp has reached the motor limit: a stall from the start.
        dead = ~armed[live] & (stall_new <= 0) & (sub.T_m(None, t_new, w_new)
                                                  >= b.T_avail(w_new) - 1e-12)
        armed[live] |= stall_new > 0
        s = np.minimum(np.minimum(np.minimum(s_lim, s_stall), s_time), s_rel)
        ended = np.isfinite(s)
        if K:
            dl_prev = ww - r_A * sub.w_out(None, tt)
            dl_new = w_new - r_A * sub.w_out(None, t_new)
            stop = np.where(ended, s, 1.0)
            for _ in range(K):  # each pass records at most one threshold per point
                k = np.minimum(next_k[live], K - 1)
                x = thresholds[live, k]
                can = (next_k[live] < K) & (dl_new >= x)
                if not can.any():
                    break
                c = np.flatnonzero(can)
                sx = cross(dl_prev[c], stall_prev[c], dl_new[c], stall_new[c], hh[c], x[c])
                hit = np.zeros(len(live), bool)
                hit[c] = sx <= stop[c]
                if not hit.any():
                    break
                sx_full = np.zeros(len(live))
                sx_full[c] = sx
                sx = sx_full
                rows = live[hit]
                t_hit[rows, k[hit]] = tt[hit] + sx[hit] * hh[hit]
                next_k[rows] += 1
            if until_last:
                last = ~ended & (next_k[live] >= K)
                ended = ended | last
                s = np.where(last, 1.0, s)
        if dead.any():
            rows = live[dead]
            t_end[rows], code[rows] = (0.0 if t0 is None else t0[rows]), 1
            w_end[rows] = r_A * b.w_out0[idx[rows]] if w0 is None else w0[rows]
            ended = ended & ~dead
            done[rows] = True
        if ended.any():
            e = ended
            se = np.clip(s[e], 0.0, 1.0)
            rows = live[e]
            t_end[rows] = tt[e] + se * hh[e]
            interp = hermite(ww[e], dd[e], w_new[e], d_new[e], hh[e], se)
            by_limit = s_lim[e] <= np.minimum(np.minimum(s_stall[e], s_time[e]), s_rel[e])
            w_end[rows] = np.where(by_limit & np.isfinite(s_lim[e]), w_lim, interp)
            by_release = np.isfinite(s_rel[e]) & ~by_limit & (s_rel[e] <= np.minimum(
                s_stall[e], s_time[e]))
            code[rows] = np.where(np.isfinite(s_lim[e]) & by_limit, 0,
                                  np.where(by_release, 4,
                                           np.where(s_stall[e] <= s_time[e], 1,
                                                    np.where(np.isfinite(s_time[e]), 2, 3))))
        keep = ~ended
        rows = live[keep]
        t[rows], w[rows], d[rows] = t_new[keep], w_new[keep], d_new[keep]
        done[live[ended]] = True
        live = cur[~done[cur]]
    if thresholds is None:
        return t_end, w_end, code
    return t_end, w_end, code, t_hit


def _stall_root(f, t, w0, d0, w1, d1, h, a_r):
    """Fraction of the step where dDelta_M/dt = f(t, w) - r_A a_out, on the Hermite
    interpolant of w, falls to zero (Illinois regula falsi, bracket [0, 1])."""
    return _root(lambda ts, ws: f(ts, ws) - a_r, t, w0, d0, w1, d1, h, d0 - a_r, d1 - a_r)


def _root(g_tw, t, w0, d0, w1, d1, h, flo, fhi):
    """Fraction of the step where g_tw(t, w), on the Hermite interpolant of w (values w0, w1,
    slopes d0, d1), falls from ``flo`` to ``fhi`` through zero (Illinois regula falsi,
    bracket [0, 1])."""
    lo, hi = np.zeros(len(t)), np.ones(len(t))

    def g(s):
        return g_tw(t + s * h, hermite(w0, d0, w1, d1, h, s))

    s = lo
    for _ in range(8):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(flo != fhi, lo - flo * (hi - lo) / (fhi - flo), 0.5 * (lo + hi))
        s = np.clip(s, lo, hi)
        fs = g(s)
        left = np.sign(fs) == np.sign(flo)
        lo, flo, fhi = np.where(left, s, lo), np.where(left, fs, flo), np.where(left, fhi * 0.5,
                                                                                fhi)
        hi, fhi = np.where(left, hi, s), np.where(left, fhi, fs)
        flo = np.where(left, flo, flo * 0.5)
    return s


def transfer_phase(b: Batch, idx: np.ndarray, t1, w1, t_tr: float):
    """The torque transfer of duration t_tr from (t1, w1) for points ``idx``, T_A ramped to
    zero, the motor held at its speed limit (:meth:`Batch.dw_held`). Returns (Delta_S,
    smallest Delta_M on the scalar solver's 41 sample times)."""
    b = b.take(idx)
    t, w, low, done = _linear(b, t1, w1, t_tr)
    start = b.delta(None, np.asarray(t1, float), np.asarray(w1, float))
    return np.where(done, start, b.delta(None, t, w)), np.where(done, start, low)


def _linear(b: Batch, t1, w1, t_tr: float):
    """The RK4 steps of :func:`transfer_phase` on the taken batch ``b``: (end time, end speed,
    smallest Delta_M on the 41 sample times, released before the transfer)."""
    T_A1 = b.T_A(None, t1, w1)
    # released in the speed phase: nothing left to transfer (theorem2.transfer_phase)
    done = b.k_sign * T_A1 <= RELEASED * b.motor.T_max
    T_A1 = np.where(done, 0.0, T_A1)
    h = t_tr / TRANSFER_STEPS
    every = TRANSFER_STEPS // 40
    slope = T_A1 / t_tr

    def f(tt, ww):
        return b.dw_held(None, tt, ww, T_A1 - slope * (tt - t1))[0]

    w, t = np.asarray(w1, float), np.asarray(t1, float)
    cap = np.maximum(w, b.motor.w_max)  # a start above the limit (decided before) stays put
    low = b.delta(None, t, w)
    for step in range(1, TRANSFER_STEPS + 1):
        w = np.minimum(rk4(f, t, w, h), cap)
        t = t1 + step * h
        if step % every == 0:
            low = np.minimum(low, b.delta(None, t, w))
    return t, w, low, done


def rate_limited_transfer(b: Batch, idx: np.ndarray, t1, w1, t_tr: float,
                          steps: int = TRANSFER_STEPS):
    """The best admissible torque transfer from (t1, w1) for points ``idx``: T_A falls from
    its speed-phase value to zero at the largest rate that keeps every element within
    dTdt_max (:meth:`Batch.fall_rate`), the motor at its limit (held at the speed limit).
    Integrated in T_A itself (fixed RK4 steps from T_A(t1) to 0), so the transfer ends
    exactly at T_A = 0. docs/theorem2.md proves it keeps Delta_M largest at every time.

    Returns (Delta_S, smallest Delta_M on the steps, duration s). A transfer that cannot end
    inside the window t_tr counts as reversed: its smallest Delta_M is returned as at most
    -1 - (duration - t_tr).
    """
    b = b.take(idx)
    t1, w1 = np.asarray(t1, float), np.asarray(w1, float)
    T_A1 = b.T_A(None, t1, w1)
    sign = np.where(T_A1 < 0, -1.0, 1.0)
    du = -T_A1 / steps

    def f(u, y):  # y = (t, w); d/dT_A of both: dt/dT_A = -1/(sign r)
        t, w = y
        r, dw = b.fall(None, t, w, u, sign)
        dt = -1.0 / (sign * r)
        return np.stack([dt, dw * dt])

    y = np.stack([t1, w1])
    cap = np.maximum(w1, b.motor.w_max)  # a start above the limit (decided before) stays put
    low = b.delta(None, y[0], y[1])
    u = T_A1.copy()
    with np.errstate(all="ignore"):  # an absurdly stiff shaft overflows: a transfer of inf
        y, low = _fall(f, y, u, du, steps, cap, low, b)
    duration = y[0] - t1
    late = ~(duration <= t_tr * (1 + 1e-12))  # nan (overflow) too
    low = np.where(late, np.minimum(low, -1.0 - (duration - t_tr)), low)
    return b.delta(None, y[0], y[1]), low, duration


def transfer_end(b: Batch, idx: np.ndarray, t1, w1, t_tr: float,
                 profile: str = "rate-limited"):
    """Where the torque transfer ``profile`` from (t1, w1) ends, for points ``idx``: (time,
    input speed, motor torque). T_A = 0 there and the motor torque is the transfer's own
    (:meth:`Batch.transfer_T_m`), the one with which Definition 1's output torque is kept
    at that state; the inertia phase starts from it (docs/theorem2.md, "Gear B after the
    inertia phase"). The linear transfer ends at t1 + t_tr (released in the speed phase
    too: T_A = 0 throughout, as the map's shift end counts it)."""
    t1, w1 = np.asarray(t1, float), np.asarray(w1, float)
    if profile == "linear":
        t, w = _linear(b.take(idx), t1, w1, t_tr)[:2]
    else:
        ds, _, duration = rate_limited_transfer(b, idx, t1, w1, t_tr)
        t = t1 + duration
        w = ds + b.r_A * b.w_out(idx, t)
    return t, w, b.transfer_T_m(idx, t, w, 0.0)


def _fall(f, y, u, du, steps, cap, low, b):
    """The RK4 steps of :func:`rate_limited_transfer` in T_A."""
    for _ in range(steps):
        k1 = f(u, y)
        k2 = f(u + du / 2, y + du / 2 * k1)
        k3 = f(u + du / 2, y + du / 2 * k2)
        k4 = f(u + du, y + du * k3)
        y = y + du / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        y[1] = np.minimum(y[1], cap)
        u = u + du
        low = np.minimum(low, b.delta(None, y[0], y[1]))
    return y, low


def transfer(b: Batch, idx: np.ndarray, t1, w1, t_tr: float, profile: str = "rate-limited"):
    """(Delta_S, smallest Delta_M) of the torque transfer ``profile`` (``"rate-limited"``,
    the best admissible one, or ``"linear"``, the paper's ramp over t_tr)."""
    if profile == "linear":
        return transfer_phase(b, idx, t1, w1, t_tr)
    return rate_limited_transfer(b, idx, t1, w1, t_tr)[:2]


def _start(b: Batch, idx, x, t_a, w_a):
    """First time and speed at which the speed phase, restarted from (t_a, w_a) below
    Delta_M = x, reaches x (points ``idx``)."""
    *_, hit = speed_phase(b, idx, x[:, None], t0=t_a, w0=w_a, until_last=True)
    t1 = hit[:, 0]
    return t1, x + b.r_A * b.w_out(idx, t1)


def search(b: Batch, idx: np.ndarray, t_tr: float, samples: int = SAMPLES,
           refine: bool = True, profile: str = "rate-limited") -> dict:
    """Theorem 2's search (the scalar ``theorem2_search``) for points ``idx``.

    Returns arrays ``delta_m_max``, ``delta_m_required`` (nan where none suffices),
    ``delta_s``, ``best_low`` (largest smallest-Delta_M over the candidates, rad/s),
    ``speed_phase_s``, ``speed_phase_end`` (0 speed limit, 1 stall, 2 time) and
    ``transfer_duration`` (s, of the transfer from the largest Delta_M). Without
    ``refine`` a sufficient Delta_M is the first sufficient candidate (the verdict is the
    same; only the figure is coarser). ``profile`` is the torque transfer (:func:`transfer`).
    """
    n = len(idx)
    t_max, w_max, code = speed_phase(b, idx)
    dm_max = np.maximum(b.delta(idx, t_max, w_max), 0.0)
    tol = 1e-9 * (1 + np.abs(dm_max))
    if profile == "linear":
        ds_max, _ = transfer_phase(b, idx, t_max, w_max, t_tr)
        duration = np.full(n, t_tr)
    else:
        ds_max, _, duration = rate_limited_transfer(b, idx, t_max, w_max, t_tr)
    w0 = b.r_A * b.w_out0[idx]
    _, low0 = transfer(b, idx, np.zeros(n), w0, t_tr, profile)
    lows = np.full((n, samples), -np.inf)
    lows[:, 0] = low0
    starts_t = np.zeros((n, samples))
    need = np.flatnonzero((low0 < -tol) & (dm_max > 0))
    if len(need):
        j = idx[need]
        fr = np.linspace(0.0, 1.0, samples)
        xs = dm_max[need, None] * fr[None, :]
        _, _, _, t_hit = speed_phase(b, j, xs[:, 1:-1])
        # A candidate the integration did not reach (round-off at the end) starts at the end.
        t_hit = np.where(np.isnan(t_hit), t_max[need, None], t_hit)
        t_c = np.concatenate([t_hit, t_max[need, None]], axis=1)
        starts_t[need, 1:] = t_c
        rows = np.repeat(j, samples - 1)
        wc = xs[:, 1:] + b.r_A * b.w_out(j[:, None], t_c)
        wc[:, -1] = w_max[need]
        _, lc = transfer(b, rows, t_c.ravel(), wc.ravel(), t_tr, profile)
        lows[need, 1:] = lc.reshape(len(need), samples - 1)
    ok = lows >= -tol[:, None]
    any_ok = ok.any(axis=1)
    first = np.where(any_ok, ok.argmax(axis=1), -1)
    required = np.where(any_ok, 0.0, np.nan)
    ref = np.flatnonzero(first > 0)
    if len(ref) and refine:
        required[ref] = _refine(b, idx, ref, first[ref], dm_max[ref], lows[ref], starts_t[ref],
                                t_tr, samples, profile=profile)
    return {"delta_m_max": dm_max, "delta_m_required": required, "delta_s": ds_max,
            "best_low": lows.max(axis=1), "speed_phase_s": t_max, "speed_phase_end": code,
            "transfer_duration": duration}


def _refine(b, idx, ref, first, dm_max, lows, starts_t, t_tr, samples, xtol: float = 1e-4,
            profile: str = "rate-limited"):
    """The root of the transfer's smallest Delta_M between the last insufficient and the
    first sufficient candidate (Illinois method), restarting the speed phase from the last
    insufficient candidate's start; the bracket's sufficient end, within ``xtol``."""
    j = idx[ref]
    k = np.arange(len(ref))
    step = dm_max / (samples - 1)
    a, c = (first - 1) * step, first * step
    fa, fc = lows[k, first - 1], lows[k, first]
    t_a = starts_t[k, first - 1]
    w_a = a + b.r_A * b.w_out(j, t_a)
    side = np.zeros(len(ref), dtype=np.int8)
    for _ in range(60):
        live = np.flatnonzero(np.abs(c - a) > xtol)
        if not len(live):
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            xl = np.where(fc[live] != fa[live],
                          c[live] - fc[live] * (c[live] - a[live]) / (fc[live] - fa[live]),
                          0.5 * (a[live] + c[live]))
        lo, hi = np.minimum(a[live], c[live]), np.maximum(a[live], c[live])
        xl = np.where((xl > lo) & (xl < hi), xl, 0.5 * (lo + hi))
        t1, w1 = _start(b, j[live], xl, t_a[live], w_a[live])
        fx = transfer(b, j[live], t1, w1, t_tr, profile)[1]
        same = np.sign(fx) == np.sign(fc[live])
        # Illinois: keep the bracket [a, c] with f(a) f(c) < 0
        rl = live
        upd_c = same
        a_new = np.where(upd_c, a[rl], c[rl])
        fa_new = np.where(upd_c, fa[rl] * np.where(side[rl] == 1, 0.5, 1.0), fc[rl])
        side[rl] = np.where(upd_c, 1, -1)
        a[rl], fa[rl] = a_new, fa_new
        c[rl], fc[rl] = xl, fx
        converged = fx == 0
        a[rl[converged]] = c[rl[converged]]
    # The sufficient end of the bracket (the larger smallest-Delta_M), not the last iterate:
    # the construction (its transfer's start and duration) is taken from it.
    return np.where(fc >= fa, c, a)
