"""The hand-written numerics that generated code calls, shipped once (no SymPy).

Generated NumPy modules import :func:`broadcast` from here, and the numeric layer uses
:func:`sync_time` (Theorem 3, Eq:thm3adapt), :func:`torque_available` and the name mangling
of :func:`python_name` / :func:`source_name`. The C counterparts are ``gearsym_runtime.h``
and ``gearsym_runtime.c`` in this folder, copied next to every generated C source.
"""

from __future__ import annotations

import keyword
import re

import numpy as np

__all__ = ["IDENTIFIER", "broadcast", "python_name", "source_name", "sync_time",
           "torque_available"]

#: A name a topology may give a parameter (the generated code is safe for any of them).
IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_KEYWORD_PREFIX = "_kw_"


def python_name(name: str) -> str:
    """The Python identifier of a topology name: itself, or ``_kw_<name>`` for a keyword.

    Injective, since a topology name never starts with an underscore."""
    if not IDENTIFIER.match(name):
        raise ValueError(f"not an identifier: {name!r}")
    return _KEYWORD_PREFIX + name if keyword.iskeyword(name) else name


def source_name(arg: str) -> str:
    """Inverse of :func:`python_name`: the topology name of a generated argument."""
    return arg[len(_KEYWORD_PREFIX):] if arg.startswith(_KEYWORD_PREFIX) else arg


def broadcast(out: dict, *args) -> dict:
    """Every output as a float array of the arguments' broadcast shape (floats for scalars)."""
    shape = np.broadcast_shapes(*(np.shape(a) for a in (*out.values(), *args)))
    if not shape:
        return {k: float(v) for k, v in out.items()}
    return {k: np.broadcast_to(np.asarray(v, dtype=float), shape).copy()
            for k, v in out.items()}


def torque_available(T_max, P_max, w):
    """Motor torque limit min(T_max, P_max / w) (T_max at w <= 0); nan for a nan speed."""
    w = np.asarray(w, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out = np.where(w > 0, np.minimum(T_max, P_max / np.where(w > 0, w, 1.0)), T_max)
    out = np.where(np.isnan(w), np.nan, out)
    return out if out.shape else float(out)


_E = np.e
_THRESHOLD = 1e3  # |c0 / c1| k beyond which the root near the c1 = 0 one is guessed directly


def _w_guess(L, negative, lower):
    """A starting value for u = W_b(z), z = +-exp(L), b = -1 where ``lower`` (relative error
    within a few per cent, enough for two Halley steps); computed from L = log|z| so that
    neither a huge nor a tiny z overflows. Only the formulas some element needs are run."""
    u = np.empty_like(L)
    pos = ~negative
    if pos.any():  # z > 0, branch 0: Winitzki's approximation; asymptotic for huge z
        Lp = L[pos]
        l1 = np.log1p(np.exp(np.minimum(Lp, 30.0)))
        w = l1 * (1.0 - np.log1p(l1) / (2.0 + l1))
        big = Lp > 30.0
        if big.any():
            Lb = Lp[big]
            w[big] = Lb - np.log(Lb) + np.log(Lb) / Lb
        u[pos] = w
    if negative.any():  # z in [-1/e, 0)
        Ln, lo = L[negative], lower[negative]
        z = -np.exp(Ln)
        w = np.empty_like(Ln)
        series = (lo & (Ln > -1.3862943611198906)) | (~lo & (z < -0.32))
        if series.any():  # branch-point series in p = sqrt(2 (1 + e z)), either branch
            zs = z[series]
            p = np.sqrt(np.maximum(2.0 * (1.0 + _E * zs), 0.0))
            p = np.where(lo[series], -p, p)
            w[series] = -1.0 + p * (1.0 + p * (-1.0 / 3.0 + p * (11.0 / 72.0
                                                                 - p * 43.0 / 540.0)))
        pade = ~lo & ~series
        if pade.any():  # branch 0 near 0: a Pade approximant
            zp = z[pade]
            w[pade] = zp * (1.0 + 4.0 / 3.0 * zp) / (1.0 + zp * (7.0 / 3.0 + 5.0 / 6.0 * zp))
        asym = lo & ~series
        if asym.any():  # branch -1 near 0: the asymptotic series
            La = Ln[asym]
            l2 = np.log(-La)
            w[asym] = La - l2 + l2 / La + l2 * (l2 - 2.0) / (2.0 * La * La)
        u[negative] = w
    return u


_BLOCK = 8192  # scenarios at a time: the temporaries stay in cache


def sync_time(c0, c1, c2, k):
    """First t > 0 with c0 + c1 t + c2 exp(-k t) = 0 (Theorem 3, Eq:thm3adapt); nan where
    there is none. Requires k > 0 (damped input).

    With s = k t, a = c0, b = c1/k, c = c2 the roots are s = W_b(z) - a/b on the Lambert W
    branches b = 0, -1, z = -(c/b) exp(a/b); W_-1 gives the smaller one, and it is positive
    exactly where a/b < -1 and b (a + c) > 0, so only one branch is evaluated. W is only
    guessed (from log |z|, which never overflows); the root is then polished by two Halley
    steps on g(s) = s + log|a + b s| - log|c|, which is the Lambert W equation shifted by
    a/b but free of its cancellation: the result is continuous as c1 -> 0, where it tends
    to the c1 = 0 root s = log(-c/a).
    """
    c0, c1, c2, k = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (c0, c1, c2, k)))
    shape = c0.shape
    c0, c1, c2, k = (np.ravel(x) for x in (c0, c1, c2, k))
    t = np.empty(c0.shape)
    with np.errstate(all="ignore"):
        for i in range(0, c0.size, _BLOCK):
            j = slice(i, i + _BLOCK)
            t[j] = _sync_block(c0[j], c1[j], c2[j], k[j])
    t = t.reshape(shape)
    return t if t.shape else float(t)


def _sync_block(a, c1, c, k):
    b = c1 / k
    q = a / b
    negative = c * b > 0  # z < 0
    L = np.log(np.abs(c / b)) + q
    lower = negative & (q < -1.0) & (b * (a + c) > 0)
    # Near the c1 = 0 root (|a/b| large, u ~ a/b) s = u - a/b cancels: there iterate on s
    # itself, from that root; elsewhere on u (where u is tiny, a + b s would cancel).
    near = (b == 0) | (np.abs(q) > _THRESHOLD) & (np.where(lower, -q, q) > 0)
    x = _w_guess(L, negative, lower)
    alpha, beta, const = np.zeros_like(a), np.ones_like(a), L
    if near.any():
        an, bn, cn = a[near], b[near], c[near]
        s0 = np.log(-cn / an)
        x[near] = np.where(bn == 0, s0, np.log(np.abs(cn / (an + bn * s0))))
        alpha[near], beta[near] = an, bn
        const = np.where(near, np.log(np.abs(c)), L)
    for _ in range(2):  # Halley on g(x) = x + log|alpha + beta x| - const
        v = alpha + beta * x
        r = beta / v
        g = x + np.log(np.abs(v)) - const
        d1 = 1.0 + r
        den = 2.0 * d1 * d1 + g * r * r
        step = 2.0 * g * d1 / den
        x = np.where(np.isfinite(step), x - step, x)
    s = np.where(near, x, x - q)
    exists = ~negative | (L <= -1.0) | (b == 0)
    return np.where((k > 0) & exists & (s > 0), s / k, np.nan)
