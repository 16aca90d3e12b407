"""Theorem 3's synchronisation time (gearsym.runtime.sync_time, Eq:thm3adapt) against an
independent reference: a dense scan of f for its first sign change, refined by bisection in
60-digit arithmetic (mpmath), with f written from its definition
f(t) = f0 + f1 (1 - exp(-k t))/k + f2 (exp(-k t) - 1 + k t)/k^2 (f0 + f1 t + f2 t^2/2 at
k = 0), on coefficients spanning many decades, undamped, barely damped and near the double
root where the root appears. And the closed-form existence test (sync_exists) against the
same scan."""

from __future__ import annotations

import math
import subprocess

import mpmath
import numpy as np
import pytest
from _c_harness import CC, compile_harness
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearsym.runtime import lambert_time, sync_exists, sync_time

HORIZON = 1e3  # s, beyond any synchronisation a check reports
SCAN = np.concatenate([[0.0], np.geomspace(1e-9, HORIZON, 40001)])


def f_exact(f0: float, f1: float, f2: float, k: float, t) -> mpmath.mpf:
    """f in the working precision, as c0 + c1 t + c2 exp(-k t) (c0 first: its terms cancel
    where f tends to a constant)."""
    f0, f1, f2, k, t = (mpmath.mpf(x) for x in (f0, f1, f2, k, t))
    if k == 0:
        return f0 + f1 * t + f2 * t * t / 2
    return (f0 + f1 / k - f2 / k ** 2) + f2 / k * t + (f2 / k ** 2 - f1 / k) * mpmath.exp(-k * t)


def f_scan(f0: float, f1: float, f2: float, k: float, t: np.ndarray) -> np.ndarray:
    """f on the scan in floating point, from its definition (expm1, so that only the
    f2 term's k t -> 0 cancellation is left, harmless for a sign)."""
    if k == 0:
        return f0 + f1 * t + f2 * t * t / 2
    em = np.expm1(-k * t)
    return f0 - f1 * em / k + f2 * (em + k * t) / k ** 2


def first_root(f0: float, f1: float, f2: float, k: float) -> float:
    """First t in (0, HORIZON] where f changes sign on the scan, refined in 60 digits."""
    with mpmath.workdps(60):
        s = np.sign(f_scan(f0, f1, f2, k, SCAN))
        for i in np.flatnonzero(s[1:] * s[:-1] <= 0):
            lo, hi = mpmath.mpf(SCAN[i]), mpmath.mpf(SCAN[i + 1])
            flo, fhi = f_exact(f0, f1, f2, k, lo), f_exact(f0, f1, f2, k, hi)
            if lo > 0 and flo == 0:  # a root on the scan itself (f0 -1, f1 1, f2 10, k 10: t = 1)
                return float(lo)
            if hi > 0 and fhi == 0:
                return float(hi)
            if flo * fhi < 0:  # a sign change in 60 digits too
                break
        else:
            return math.nan
        for _ in range(200):
            mid = (lo + hi) / 2
            fm = f_exact(f0, f1, f2, k, mid)
            if fm == 0:
                return float(mid)
            if (fm > 0) == (flo > 0):
                lo, flo = mid, fm
            else:
                hi = mid
        return float((lo + hi) / 2)


def _coefficient(lo: float, hi: float):
    return st.builds(lambda sign, e: sign * 10.0 ** e, st.sampled_from([-1.0, 1.0]),
                     st.floats(lo, hi))


coefficients = st.tuples(
    _coefficient(-2, 3),  # f0: input minus gear-B speed at the start, rad/s
    _coefficient(-2, 4),  # f1
    st.one_of(_coefficient(-16, 3), st.just(0.0)),  # f2, down to round-off of an a_out -> 0
    st.one_of(st.just(0.0), st.builds(lambda e: 10.0 ** e, st.floats(-7, 1))),  # k
)


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(coefficients)
def test_sync_time_is_the_first_root(c):
    f0, f1, f2, k = c
    want = first_root(f0, f1, f2, k)
    got = sync_time(f0, f1, f2, k)
    exists = bool(sync_exists(f0, f1, f2, k)[0][0])
    assert exists == (not math.isnan(got)), (c, got)
    if math.isnan(want):  # no sign change up to the horizon: none, or one beyond it
        assert math.isnan(got) or got > HORIZON * (1 - 1e-9), (c, got)
        return
    assert exists, c
    assert got == pytest_approx(want, condition(f0, f1, f2, k, want)), (c, got, want)


def condition(f0: float, f1: float, f2: float, k: float, t: float) -> float:
    """The root's relative condition number: how much a relative change of the coefficients
    moves it, (|f0| + |f1| t + |f2| t^2) / (|f'(t)| t); no float method does better than
    about eps times it."""
    with mpmath.workdps(60):
        slope = mpmath.diff(lambda x: f_exact(f0, f1, f2, k, x), mpmath.mpf(t))
        return float((abs(f0) + abs(f1) * t + abs(f2) * t * t) / (abs(slope) * t))


def pytest_approx(want: float, cond: float = 1.0):
    return pytest.approx(want, rel=1e-9 + 1e-14 * cond, abs=1e-15)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(coefficients.filter(lambda c: c[3] > 0))
def test_sync_time_agrees_with_the_lambert_root_where_damped(c):
    """A second closed form: the Lambert W root of c0 + c1 t + c2 exp(-k t)
    (theorems.Sync.lambert), where k t is not small (its terms cancel there)."""
    f0, f1, f2, k = c
    got = sync_time(f0, f1, f2, k)
    c1 = f2 / k
    c2 = (c1 - f1) / k
    other = lambert_time(f0 - c2, c1, c2, k)
    if math.isnan(got) or k * got < 0.05:
        return
    assert other == pytest_approx(got, condition(f0, f1, f2, k, got)), (c, got, other)


def test_vectorised_equals_scalar():
    """One element at a time or a whole array (mixed undamped, damped, rootless): the same."""
    rng = np.random.default_rng(20261214)
    n = 3000
    f0 = rng.choice([-1, 1], n) * 10 ** rng.uniform(-2, 3, n)
    f1 = rng.choice([-1, 1], n) * 10 ** rng.uniform(-2, 4, n)
    f2 = rng.choice([-1, 1], n) * 10 ** rng.uniform(-3, 3, n)
    k = np.where(rng.random(n) < 0.2, 0.0, 10 ** rng.uniform(-6, 1, n))
    whole = sync_time(f0, f1, f2, k)
    each = np.array([sync_time(*(float(x[i]) for x in (f0, f1, f2, k))) for i in range(n)])
    assert np.array_equal(np.isnan(whole), np.isnan(each))
    assert np.allclose(whole, each, rtol=1e-12, equal_nan=True)
    assert 0.1 < np.mean(np.isfinite(whole)) < 0.9  # both kinds are exercised


C_MAIN = r"""
#include <stdio.h>
#include "gearsym_runtime.h"
int main(void)
{
    double f0, f1, f2, k;
    while (scanf("%lf %lf %lf %lf", &f0, &f1, &f2, &k) == 4) {
        printf("%.17g\n", gearsym_sync_time(f0, f1, f2, k));
    }
    return 0;
}
"""


def test_c_sync_time_is_the_first_root(tmp_path):
    """The C runtime's gearsym_sync_time (the TCU's) against the same reference."""
    if CC is None:
        pytest.skip("no C compiler (cc/gcc) on this machine")
    exe = compile_harness(C_MAIN, tmp_path)
    rng = np.random.default_rng(20261215)
    n = 150
    cases = [(float(rng.choice([-1, 1]) * 10 ** rng.uniform(-2, 3)),
              float(rng.choice([-1, 1]) * 10 ** rng.uniform(-2, 4)),
              float(rng.choice([0.0, rng.choice([-1, 1]) * 10 ** rng.uniform(-16, 3)])),
              float(rng.choice([0.0, 10 ** rng.uniform(-7, 1)]))) for _ in range(n)]
    out = subprocess.run([str(exe)], input="".join(" ".join(repr(x) for x in c) + "\n"
                                                   for c in cases),
                         capture_output=True, text=True, check=True).stdout.split()
    found = 0
    for c, text in zip(cases, out, strict=True):
        got, want = float(text), first_root(*c)
        if math.isnan(want):
            assert got == -1.0 or got > HORIZON * (1 - 1e-9), (c, got)
            continue
        assert got == pytest_approx(want, condition(*c, want)), (c, got, want)
        found += 1
    assert n // 5 < found < n - n // 5  # both kinds are exercised
