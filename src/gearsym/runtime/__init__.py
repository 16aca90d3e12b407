"""The hand-written numerics that generated code calls, shipped once (no SymPy).

Generated NumPy modules import :func:`broadcast`, :func:`phi1` and :func:`phi2` from here,
and the numeric layer uses :func:`sync_time` and :func:`sync_residual` (Theorem 3,
Eq:thm3adapt), :func:`torque_available` and the name mangling of :func:`python_name` /
:func:`source_name`. The C counterparts are ``gearsym_runtime.h``
and ``gearsym_runtime.c`` in this folder, copied next to every generated C source.
"""

from __future__ import annotations

import keyword
import math
import re

import numpy as np

__all__ = ["IDENTIFIER", "broadcast", "lambert_time", "phi1", "phi2", "python_name",
           "quadratic_time", "source_name", "sync_residual", "sync_time", "torque_available"]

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


def lambert_time(c0, c1, c2, k):
    """First t > 0 with c0 + c1 t + c2 exp(-k t) = 0 (Theorem 3, Eq:thm3adapt); nan where
    there is none. Requires k > 0 (damped input); :func:`sync_time` is the form regular in
    k >= 0 that the checks use.

    With s = k t, a = c0, b = c1/k, c = c2 the roots are s = W_b(z) - a/b on the Lambert W
    branches b = 0, -1, z = -(c/b) exp(a/b); W_-1 gives the smaller one, and it is positive
    exactly where a/b < -1 and b (a + c) > 0, so only one branch is evaluated. W is only
    guessed (from log |z|, which never overflows); the root is then polished by two Halley
    steps on g(s) = s + log|a + b s| - log|c|, which is the Lambert W equation shifted by
    a/b but free of its cancellation: the result is continuous as c1 -> 0, where it tends
    to the c1 = 0 root s = log(-c/a).
    """
    return _blockwise(_sync_block, c0, c1, c2, k)


def _blockwise(block, *args):
    """``block`` over the broadcast ``args`` in blocks of ``_BLOCK`` (temporaries stay in
    cache); a float for scalar arguments."""
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in args))
    shape = arrays[0].shape
    flat = [np.ravel(x) for x in arrays]
    t = np.empty(flat[0].shape)
    with np.errstate(all="ignore"):
        for i in range(0, t.size, _BLOCK):
            j = slice(i, i + _BLOCK)
            t[j] = block(*(x[j] for x in flat))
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


_SMALL = 1e-2  # |x| below which phi1, phi2 are their Taylor polynomials; k t below which
#                sync_time takes the second-order expansion instead of the Lambert root


def _phis(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """phi1(x), phi2(x) from one expm1 (or one Taylor polynomial), phi1 = 1 + x phi2;
    only the formulas some element needs are run."""
    small = np.abs(x) < _SMALL
    if small.all():
        p2 = _taylor2(x)
    elif not small.any():
        p2 = (np.expm1(x) / x - 1.0) / x
    else:
        p2 = np.empty_like(x)
        p2[small] = _taylor2(x[small])
        xb = x[~small]
        p2[~small] = (np.expm1(xb) / xb - 1.0) / xb
    return 1.0 + x * p2, p2


def _taylor2(x: np.ndarray) -> np.ndarray:
    return 1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x / 720)))


def phi1(x):
    """(exp(x) - 1)/x, continued by 1 at x = 0 (theorems.phi1; entire)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(all="ignore"):
        out = _phis(np.atleast_1d(x).ravel())[0].reshape(x.shape)
    return out if out.shape else float(out)


def phi2(x):
    """(exp(x) - 1 - x)/x^2, continued by 1/2 at x = 0 (theorems.phi2; entire)."""
    x = np.asarray(x, dtype=float)
    with np.errstate(all="ignore"):
        out = _phis(np.atleast_1d(x).ravel())[1].reshape(x.shape)
    return out if out.shape else float(out)


def _derivatives(f0, f1, f2, k, t):
    """f(t), f'(t) and f''(t) of :func:`sync_residual` (f'' = (f2 - k f1) exp(-k t))."""
    x = -k * t
    p1, p2 = _phis(x)
    u = f2 - k * f1
    return f0 + t * (f1 * p1 + f2 * t * p2), f1 + u * t * p1, u * (1.0 + x * p1)


def sync_residual(f0, f1, f2, k, t):
    """f(t) = f0 + f1 t phi1(-k t) + f2 t^2 phi2(-k t) and f'(t): input speed minus gear-B
    speed along Theorem 3's inertia phase (theorems.Sync), regular in k >= 0."""
    if all(np.ndim(v) == 0 for v in (f0, f1, f2, k, t)):  # root finders call it per point
        return _residual_scalar(float(f0), float(f1), float(f2), float(k), float(t))
    f0, f1, f2, k, t = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                             for x in (f0, f1, f2, k, t)))
    shape = f0.shape
    with np.errstate(all="ignore"):
        f, df, _ = _derivatives(*(np.ravel(x) for x in (f0, f1, f2, k, t)))
    f, df = f.reshape(shape), df.reshape(shape)
    return (f, df) if shape else (float(f), float(df))


def _residual_scalar(f0: float, f1: float, f2: float, k: float, t: float):
    x = -k * t
    if abs(x) < _SMALL:
        p2 = 1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x / 720)))
    else:
        p2 = (math.expm1(x) / x - 1.0) / x
    p1 = 1.0 + x * p2
    return f0 + t * (f1 * p1 + f2 * t * p2), f1 + (f2 - k * f1) * t * p1


def quadratic_time(a, b, c):
    """Smallest t > 0 with a t^2 + b t + c = 0 (nan where there is none), without
    cancellation: q = -(b + sign(b) sqrt(b^2 - 4 a c))/2, roots q/a and c/q (c/q = -c/b,
    the linear root, at a = 0)."""
    a, b, c = (np.asarray(x, dtype=float) for x in (a, b, c))
    with np.errstate(all="ignore"):
        q = -0.5 * (b + np.copysign(np.sqrt(b * b - 4.0 * a * c), b))
        r1, r2 = q / a, c / q
        best = np.minimum(np.where(r1 > 0, r1, np.inf), np.where(r2 > 0, r2, np.inf))
    return np.where(best < np.inf, best, np.nan)


def sync_time(f0, f1, f2, k):
    """First t > 0 with f(t) = 0 (:func:`sync_residual`; Theorem 3, Eq:thm3adapt); nan where
    there is none. Regular in the decay rate k >= 0: no damping is no special case.

    Where k t < 0.01 (and at k = 0, no damping, where f is the quadratic
    f0 + f1 t + f2 t^2/2) the root of the second-order expansion
    f0 + f1 t + (f2 - k f1) t^2/2 (error O((k t)^3)) is polished by two Halley steps on f
    itself, and kept where they converge near it. Elsewhere, and where they do not, the
    Lambert W root (:func:`lambert_time`) of c0 + c1 t + c2 exp(-k t), c1 = f2/k,
    c2 = (f2/k - f1)/k, c0 = f0 - c2 (theorems.Sync.lambert), whose terms cancel only where
    k t is small, gives it. Blockwise, each formula run only where it is needed.
    """
    return _blockwise(_sync_f_block, f0, f1, f2, k)


def _sync_f_block(f0, f1, f2, k):
    t = quadratic_time(0.5 * (f2 - k * f1), f1, f0)
    expand = (k >= 0) & (k * t < _SMALL)
    out = np.full(f0.shape, np.nan)
    if expand.any():
        every = bool(expand.all())  # the paper's vehicles: no copies
        a, b, c, kk, t0 = ((f0, f1, f2, k, t) if every
                           else (x[expand] for x in (f0, f1, f2, k, t)))
        x = t0
        step = np.zeros_like(x)
        for _ in range(2):  # Halley: cubic convergence from a relative error below 1e-2
            f, df, d2f = _derivatives(a, b, c, kk, x)
            step = 2.0 * f * df / (2.0 * df * df - f * d2f)
            step = np.where(np.isfinite(step), step, 0.0)
            x = x - step
        ok = (x > 0) & (np.abs(step) <= 1e-6 * x) & (np.abs(x - t0) <= 0.1 * t0)
        idx = np.flatnonzero(expand)
        out[idx[ok]] = x[ok]
        expand[idx[~ok]] = False
    rest = ~expand & (k > 0)
    if rest.any():
        a, b, c, kk = (x[rest] for x in (f0, f1, f2, k))
        c1 = c / kk
        c2 = (c1 - b) / kk
        out[rest] = lambert_time(a - c2, c1, c2, kk)
    return out
