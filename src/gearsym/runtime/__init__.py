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
           "quadratic_time", "source_name", "sync_exists", "sync_residual", "sync_time",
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


_BLOCK = 32768  # scenarios at a time: temporaries stay in cache, few Python-level calls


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
    # a scalar stays one number read with stride 0 (NumPy's array-scalar loops), not a copy
    flat = [np.broadcast_to(float(x), (a.size,)) if np.ndim(x) == 0 else np.ravel(a)
            for x, a in zip(args, arrays)]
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

    f'' = u exp(-k t), u = f2 - k f1, has one sign, so whether a root exists is decided in
    closed form (:func:`sync_exists`), its cheap part first. Where one may exist, the root
    of the second-order expansion f0 + f1 t + u t^2/2 (exact at k = 0) is polished by
    Halley steps on f (its exponential form c0 + c1 t + c2 exp(-k t) where k t >= 0.01, the
    phi form below) and kept where they converge to a root, the first one (where f is
    concave, the one before its maximum). Elsewhere the whole existence test decides, the
    steps start again from the parabola that osculates f at its maximum, and where they do
    not converge the Lambert W root (:func:`lambert_time`) of c0 + c1 t + c2 exp(-k t),
    c1 = f2/k, c2 = (f2/k - f1)/k, c0 = f0 - c2 (theorems.Sync.lambert), or the quadratic
    at k = 0, gives it. Blockwise, each formula run only where it is needed;
    ``gearsym_sync_time`` in C is the same method, scalar.
    """
    return _blockwise(_sync_f_block, f0, f1, f2, k)


def sync_exists(f0, f1, f2, k):
    """Whether f (:func:`sync_residual`) has a root t > 0, in closed form, for f0 != 0.

    With s = -sign(f0), h = s f starts below zero and h'' = s u exp(-k t) has one sign.
    Convex (s u > 0): h crosses zero iff it grows without bound, s f2 > 0. Concave
    (s u < 0): iff it rises (s f1 > 0) and its maximum, at exp(-k t_max) = 1 + k f1/u,
    is >= 0, or, with no maximum, iff it grows without bound or tends to s (f0 + f1/k) > 0.
    Linear (u = 0): iff s f1 > 0. Returns (exists, t_max, concave, near); t_max is nan where
    h has no maximum (the first root lies below it), near the first root of the parabola
    that osculates f at t_max."""
    args = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                 for x in (f0, f1, f2, k)))
    with np.errstate(all="ignore"):
        return _exists(*(np.ravel(x) for x in args))


def _exists(f0, f1, f2, k):
    s = -np.sign(f0)
    u = f2 - k * f1
    su = s * u
    rises = s * f1 > 0
    grows = s * f2 > 0
    concave = su < 0
    climbs = concave & rises  # concave and rising at t = 0: a maximum, or no bound
    exists = (su > 0) & grows | (su == 0) & rises | climbs & grows
    t_max = np.full(f0.shape, np.nan)
    near = np.full(f0.shape, np.nan)  # where the parabola osculating f at t_max vanishes
    idx = np.flatnonzero(climbs)
    if len(idx):
        a, b, c, kk, uu = f0[idx], f1[idx], f2[idx], k[idx], u[idx]
        rho = kk * b / uu
        top = c / uu  # exp(-k t_max) = 1 + rho, exactly f2/u (no cancellation)
        has = top > 0
        if not has.all():  # no maximum: rises for ever; tends to s (f0 + f1/k) if f2 = 0
            lim = ~has & (c == 0) & (kk > 0) & (s[idx] * (a * kk + b) > 0)
            exists[idx[lim]] = True
        # t_max = -(f1/u) log1p(rho)/rho, regular at k = 0
        small = np.abs(rho) < 1e-8
        logged = np.where(rho > -0.5, np.log1p(np.maximum(rho, -0.5)), np.log(
            np.where(has, top, 1.0)))
        ratio = np.where(small, 1.0 - 0.5 * rho, logged / np.where(small, 1.0, rho))
        tm = np.where(has, -(b / uu) * ratio, np.nan)
        f_top = _derivatives(a, b, c, kk, np.where(has, tm, 0.0))[0]
        t_max[idx] = tm
        exists[idx] = np.where(has, s[idx] * f_top >= 0, exists[idx])
        near[idx] = tm - np.sqrt(np.maximum(-2.0 * f_top / (uu * top), 0.0))
    return exists & (f0 != 0) & (k >= 0), t_max, concave, near


def _halley(f0, f1, f2, k, concave, x, steps: int):
    """``steps`` Halley steps on f from x; nan where they did not converge to the first root
    (where f is concave, the one it crosses away from sign(f0), before its maximum). On the
    exponential form c0 + c1 t + c2 exp(-k t) (one exp a step), whose terms cancel only
    where k t is small: there, where k x < 0.01, on the phi form with phi2's Taylor
    polynomial."""
    c1 = f2 / k
    c2 = (c1 - f1) / k
    c0 = f0 - c2
    t = x
    for _ in range(steps):
        e = c2 * np.exp(-k * t)
        f = c0 + c1 * t + e
        df = c1 - k * e
        d2f = k * k * e
        step = 2.0 * f * df / (2.0 * df * df - f * d2f)
        t = t - step
    out = _halley_done(f0, k, concave, t, f, step, df, d2f)
    small = np.flatnonzero(k * x < _SMALL)
    if len(small):
        a, b, c, kk, cv, t = (v[small] for v in (f0, f1, f2, k, concave, x))
        uu = c - kk * b
        for _ in range(steps):
            xx = -kk * t
            p2 = _taylor2(xx)
            p1 = 1.0 + xx * p2
            f = a + t * (b * p1 + c * t * p2)
            df = b + uu * t * p1
            d2f = uu * (1.0 + xx * p1)
            step = 2.0 * f * df / (2.0 * df * df - f * d2f)
            t = t - step
        t = np.where(kk * t < 2 * _SMALL, t, np.nan)  # the Taylor polynomial still holds
        out[small] = _halley_done(a, kk, cv, t, f, step, df, d2f)
    return out


def _halley_done(f0, k, concave, t, f, step, df, d2f):
    """t where the last Halley step converged to the first root, else nan: Halley's error
    after a step d is about K d^3 with K = (f''/2f')^2 - f'''/(6f') and f''' = -k f''; a
    root, not an extremum (Halley's other fixed point, where the Newton step f/f' is not
    small); where f is concave, the one it crosses away from sign(f0) (f' falls: that is
    the first)."""
    r = d2f / df
    d = np.abs(step)
    err = d * d * d * (0.25 * r * r + np.abs(k * r) / 6.0)
    ok = ((t > 0) & (err <= 1e-13 * t) & (np.abs(f) <= 1e-3 * np.abs(df) * t)
          & (~concave | (np.sign(f0) * df < 0)))
    return np.where(ok, t, np.nan)


def _sync_f_block(f0, f1, f2, k):
    out = np.full(f0.shape, np.nan)
    # the cheap part of sync_exists first: where it already says no, there is no root. With
    # s = -sign(f0): s u > 0 is f0 u < 0 (convex), s f1 > 0 is f0 f1 < 0 (h rises), ...
    fu = f0 * (f2 - k * f1)
    maybe = (fu < 0) & (f0 * f2 < 0) | (fu >= 0) & (f0 * f1 < 0)  # excludes f0 = 0
    if not np.all(k >= 0):
        maybe &= k >= 0
    idx = np.flatnonzero(maybe)
    failed = np.zeros(f0.shape, dtype=bool)
    if len(idx):
        a, b, c, kk = (x[idx] for x in (f0, f1, f2, k))
        uu = c - kk * b
        cv = a * uu > 0  # concave: s u < 0
        x = quadratic_time(0.5 * uu, b, a)
        done = _halley(a, b, c, kk, cv, x, 2)
        ok = np.isfinite(done)
        j = np.flatnonzero(~ok & np.isfinite(x))
        if len(j):  # three steps where two did not converge (no start: the whole test)
            done[j] = _halley(*(v[j] for v in (a, b, c, kk, cv, x)), 3)
            ok = np.isfinite(done)
        out[idx[ok]] = done[ok]
        failed[idx[~ok]] = True
    rest = np.flatnonzero(failed | (f0 == 0) & (k >= 0))
    if len(rest):  # the whole existence test; where f has a maximum, from near it again
        a, b, c, kk = (x[rest] for x in (f0, f1, f2, k))
        exists, t_max, cv, near = _exists(a, b, c, kk)
        start = np.where(near > 0, near, 0.5 * t_max)
        again = np.where(exists, _halley(a, b, c, kk, cv, start, 3), np.nan)
        out[rest] = again
        closed = exists & np.isnan(again) | (a == 0)
        closed &= np.isfinite(a) & np.isfinite(b) & np.isfinite(c) & np.isfinite(kk)
        lam = closed & (kk > 0)
        if lam.any():
            c1 = c[lam] / kk[lam]
            c2 = (c1 - b[lam]) / kk[lam]
            out[rest[lam]] = lambert_time(a[lam] - c2, c1, c2, kk[lam])
        quad = closed & (kk == 0)  # undamped: f is the quadratic itself
        if quad.any():
            out[rest[quad]] = quadratic_time(0.5 * c[quad], b[quad], a[quad])
    return out
