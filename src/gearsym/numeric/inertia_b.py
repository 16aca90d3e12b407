"""The inertia phase after the off-going element opens: the fastest one whose on-coming torque
stays within dTdt_max, batched (docs/theorem2.md, "Gear B after the inertia phase";
docs/theorem1.md, the same after Theorem 1's torque phase).

The off-going element is open (T_A = 0: Theorem 2's friction element after its transfer,
Theorem 1's one-way element freewheeling as the input falls below gear-A speed) and the
on-coming one slips, its torque T_B = b0 + bg . (w_in, w_out, T_m, 0) following the output
equation; the input obeys the transfer's map at T_A = 0. The motor torque moves at most at
R = dTdt_max / |dT_B/dT_m| (the on-coming torque within its rate limit): down from its start
value M0 at rate R for tau, then up at rate R until it is back at gear B's torque G(t) -- the
lock-up, the on-coming torque continuous through it. tau is the one for which the input
reaches gear-B speed r_B w_out exactly then; the motor torque never goes below -T_avail(w).
The phase starts at gear-A speed from the motor torque M0 it takes over, continuous into the
phase since T_B follows it: Theorem 2's when its transfer ends (Delta_S of the smallest
sufficient Delta_M, which is ~0; M0 the transfer's end torque,
:func:`.theorem2_batch.transfer_end`), Theorem 1's when its torque phase ends (M0 its motor
torque there).
"""

from __future__ import annotations

import math

import numpy as np

from .gear_b import gear_B_batch
from .ode import rk4
from .theorem2_batch import Batch

#: The premise that an inertia phase within dTdt_max brings the motor to gear-B speed
#: (``premise_failed`` where a feasible construction has none; Theorems 1 and 2).
INERTIA_PREMISE = "rate_limited_inertia_phase_exists"

#: fixed RK4 steps of one inertia phase, and the bisection rounds on tau
STEPS = 120
ROUNDS = 40
TAU_MAX = 2.0  # s: a dip half-length beyond which no inertia phase is sought


def rate_limited_inertia(b: Batch, idx: np.ndarray, t0, G0, G1, M0=None) -> np.ndarray:
    """Duration (s) of the rate-limited inertia phase from gear-A speed at t0 for the points
    ``idx`` (gear B's motor torque G0 + G1 (t - t0); the motor torque starts at M0, default
    G0); nan where none is found (the motor cannot bring the input to gear-B speed within
    the limits). Where the on-coming torque does not depend on the motor torque (R
    unbounded) the motor torque jumps to -T_avail(w) and back at the lock-up: the phase at
    -T_avail(w) throughout."""
    b = b.take(idx)
    t0, G0, G1 = (np.asarray(x, float) for x in (t0, G0, G1))
    M0 = G0 if M0 is None else np.asarray(M0, float)
    gain = abs(b.bg[2])
    R = math.inf if gain < 1e-12 else b.dTdt_max / gain
    r_B = b.sh.consts["r_B"]
    w0 = b.r_A * b.w_out(None, t0)
    g = b.tg

    # a dip shorter than tau_0 would turn back above G: the down-ramp first crosses G there
    with np.errstate(divide="ignore", invalid="ignore"):
        tau_0 = (np.zeros_like(t0) if math.isinf(R) else
                 np.where(R + G1 > 0, np.maximum(M0 - G0, 0.0) / (R + G1), 0.0))

    def end(tau):  # the up-ramp M0 - 2 R tau + R s meets G0 + G1 s (R unbounded: tau)
        if math.isinf(R):
            return tau
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(R > G1, (2 * R * tau - (M0 - G0)) / (R - G1), np.inf)

    def residual(tau):
        s_e = end(tau)
        h = np.where(np.isfinite(s_e), s_e, 0.0) / STEPS

        def f(s, w):
            if math.isinf(R):
                return b.tp0 + b.tp1 * (t0 + s) + g[0] * w - g[2] * b.T_avail(w)
            T = np.where(s <= tau, M0 - R * s, M0 - 2 * R * tau + R * s)
            T = np.maximum(T, -b.T_avail(w))
            return b.tp0 + b.tp1 * (t0 + s) + g[0] * w + g[2] * T

        w, s = w0.copy(), np.zeros_like(w0)
        # a stiff model (a light, stiff shaft) can overflow the fixed steps: its residual is
        # then nan, "no phase found", so no verdict rather than a guess
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(STEPS):
                w = rk4(f, s, w, h)
                s = s + h
            out = w - r_B * b.w_out(None, t0 + s)
        return np.where(np.isfinite(s_e), out, np.nan), s_e

    lo, hi = tau_0.copy(), tau_0 + 0.01
    for _ in range(int(math.log2(TAU_MAX / 0.01)) + 1):  # widen until the input undershoots
        f_hi = residual(hi)[0]
        grow = f_hi > 0
        if not grow.any():
            break
        hi = np.where(grow, tau_0 + 2 * (hi - tau_0), hi)
    f_hi = residual(hi)[0]
    found = f_hi <= 0
    for _ in range(ROUNDS):
        mid = (lo + hi) / 2
        below = residual(mid)[0] <= 0
        hi, lo = np.where(below, mid, hi), np.where(below, lo, mid)
    return np.where(found, end(hi), np.nan)


def inertia_after(b: Batch, idx: np.ndarray, T_o, t0, M0=None) -> np.ndarray:
    """:func:`rate_limited_inertia` from t0 with gear B's motor torque G(t) of
    :func:`.gear_b.gear_B_batch` (affine in t along Definition 1's trajectory), the motor
    torque starting at M0 (default G(t0))."""
    w_out0, a_out, T_o = b.w_out0[idx], b.a_out[idx], np.asarray(T_o, float)
    G0, G1 = (gear_B_batch(b.sh, b.motor, w_out0, a_out, T_o, t)["T_m"]
              for t in (np.asarray(t0, float), np.asarray(t0, float) + 1.0))
    return rate_limited_inertia(b, idx, t0, G0, G1 - G0, M0)


def no_phase_reason(reason: str) -> str:
    """A feasible verdict's reason, turned into the no verdict where no inertia phase is
    found (``premise_failed``: :data:`INERTIA_PREMISE`)."""
    return ("no verdict: " + reason.rstrip(".") + "; but no inertia phase with the on-coming "
            "torque within dTdt_max (the motor torque moving at dTdt_max / |dT_B/dT_m|) "
            "brings the motor to gear-B speed after it, so gear B's end of the shift is not "
            "established.")
