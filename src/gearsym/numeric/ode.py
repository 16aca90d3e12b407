"""Vectorised ODE steps for phases integrated for many scenarios at once (no SymPy).

A scalar state ``w`` per point, a step size per point: one Dormand-Prince 5(4) step with its
error norm, fixed RK4, and the cubic Hermite interpolant on which events inside a step are
located. Used by :mod:`.theorem2_batch` (speed phase, transfer) and :mod:`.theorem3` (the
held-torque inertia phase).
"""

from __future__ import annotations

import numpy as np

# Dormand-Prince 5(4): nodes, stages, and the error weights (fifth minus fourth order).
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
_A = ((), (1 / 5,), (3 / 40, 9 / 40), (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656))
_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)


def rk4(f, t, w, h):
    """One classical Runge-Kutta step of w' = f(t, w), per point."""
    k1 = f(t, w)
    k2 = f(t + h / 2, w + h / 2 * k1)
    k3 = f(t + h / 2, w + h / 2 * k2)
    k4 = f(t + h, w + h * k3)
    return w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def dopri(f, t, w, d, h, rtol: float, atol: float):
    """One Dormand-Prince step per point (``d`` = f(t, w)): new w, its slope, error norm
    (<= 1: accept)."""
    k = [d]
    for i in range(1, 6):
        k.append(f(t + _C[i] * h, w + h * sum(a * kk for a, kk in zip(_A[i], k))))
    w_new = w + h * sum(bb * kk for bb, kk in zip(_B, k) if bb)
    d_new = f(t + h, w_new)
    k.append(d_new)
    err = h * sum(e * kk for e, kk in zip(_E, k) if e)
    scale = atol + rtol * np.maximum(np.abs(w), np.abs(w_new))
    return w_new, d_new, np.abs(err) / scale


def next_step(h, err):
    """The next step size after a step of size h with error norm err."""
    return h * np.clip(0.9 * np.maximum(err, 1e-10) ** -0.2, 0.2, 5.0)


def hermite(w0, d0, w1, d1, h, s):
    """Cubic Hermite interpolant between two steps at fraction ``s`` of the step."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * w0 + (s3 - 2 * s2 + s) * h * d0
            + (-2 * s3 + 3 * s2) * w1 + (s3 - s2) * h * d1)


def cross(y0, d0, y1, d1, h, x):
    """Fraction of the step where the Hermite interpolant of an increasing y reaches x."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip(np.where(y1 > y0, (x - y0) / (y1 - y0), 0.0), 0.0, 1.0)
        for _ in range(4):  # Newton on the cubic
            y = hermite(y0, d0, y1, d1, h, s) - x
            s2 = s * s
            dy = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * h * d0
                  + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * h * d1)
            s = np.clip(np.where(np.abs(dy) > 0, s - y / dy, s), 0.0, 1.0)
    return s


def first_zero(y0, d0, y1, d1, h):
    """Fraction of the step where the Hermite interpolant of y (y0 < 0) first reaches 0; nan
    where it stays below 0 on the step. Where y1 >= 0 it is :func:`cross`'s; unlike that it
    also finds a y that touches 0 and turns back inside the step (y1 < 0, a near-tangent
    crossing): where the cubic's interior maximum is >= 0, the zero before it, by bisection
    (one zero there: y rises through it once)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(y1 >= 0, cross(y0, d0, y1, d1, h, 0.0), np.nan)
        back = np.flatnonzero(y1 < 0)
        if not len(back):
            return s
        y0b, d0b, y1b, d1b = y0[back], d0[back], y1[back], d1[back]
        hb = h[back] if np.ndim(h) else h
        c = hb * d0b
        a = 2 * y0b + c - 2 * y1b + hb * d1b  # y(s) = a s^3 + b s^2 + c s + y0
        b = -3 * y0b - 2 * c + 3 * y1b - hb * d1b
        disc = b * b - 3 * a * c  # y'(s) = 3a s^2 + 2b s + c, its roots without cancellation
        q = -(b + np.copysign(np.sqrt(np.maximum(disc, 0.0)), b))
        top = np.full(len(back), np.nan)
        for r in (q / (3 * a), c / q):
            top = np.where((disc >= 0) & (r > 0) & (r < 1) & (6 * a * r + 2 * b < 0), r, top)
        hit = np.flatnonzero(hermite(y0b, d0b, y1b, d1b, hb, top) >= 0)  # nan: False
    if len(hit):
        args = [v[hit] if np.ndim(v) else v for v in (y0b, d0b, y1b, d1b, hb)]
        lo, hi = np.zeros(len(hit)), top[hit]
        for _ in range(50):  # to ~1e-15 of the step
            mid = (lo + hi) / 2
            below = hermite(*args, mid) < 0
            lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
        s[back[hit]] = hi
    return s
