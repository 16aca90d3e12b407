"""The Python feasibility boundary (numeric/boundary.py, issue 15 item 7): split at the roots
of the verdict's affine criteria, scanned where Theorem 2 or 3 decides, as the C boundary.

The oracles are written here: the paper's equations of motion for the two-speed dual-clutch
transmission (Eq:dct1, Eq:dct2 with a locked clutch, Definition 1's wheel load with Eq:forces,
Eq:Pttr) for the roots and for Theorem 1's boundary, and the scalar ``gearsym.check`` (one
``solve_ivp`` or closed form per point, not the batch) on either side of every boundary.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import gearsym
from gearsym.numeric import boundary as bnd
from gearsym.numeric.loader import load_module
from gearsym.numeric.setup import setup
from gearsym.numeric.vehicle import load_vehicle

KMH = 1 / 3.6
VEH = load_vehicle()  # the paper's vehicle and motor (the default)
W_MAX = VEH.w_max
T_TR = 0.2
SLACK = 1 + 1e-9  # check: a demand over 1 + 1e-9 is over 100 %


def t_avail(w: float, P_max: float = VEH.P_max, T_max: float = VEH.T_max) -> float:
    return min(T_max, P_max / w) if w > 0 else T_max


# ------------------------------------------------------------------ the paper's equations
def wheel_load(v: float, a: float, m: float = VEH.m) -> float:
    """Definition 1 (I_v = m r_w^2) with Eq:forces: T_o = m r_w a + T_v."""
    mg = m * VEH.g
    T_v = VEH.r_w * (0.5 * VEH.rho * VEH.A_f * VEH.C_d * v**2 + mg * VEH.C_r
                     * math.cos(VEH.alpha) + mg * math.sin(VEH.alpha))
    return m * VEH.r_w * a + T_v


def locked(p: dict, gear: int, v: float, a: float, m: float = VEH.m) -> tuple[float, float]:
    """Eq:dct1 and Eq:dct2 with clutch ``gear`` locked and the other open, on the no-jerk
    trajectory (w_out = v / r_w, dw_out = a / r_w): (motor torque, clutch torque)."""
    i = p["i1"] if gear == 1 else p["i2"]
    w, dw = v / VEH.r_w, a / VEH.r_w
    T_c = (p["I_out"] * dw + p["c_o"] * w + wheel_load(v, a, m)) / i  # Eq:dct2
    return p["I_m"] * i * dw + p["c_m"] * i * w + T_c, T_c  # Eq:dct1, w_m = i w_out


def eq_pttr(p: dict, v: float, a: float) -> float:
    """Eq:Pttr at the end of the torque phase, w_out(t_tr) = (v + a t_tr) / r_w."""
    i1, i2 = p["i1"], p["i2"]
    w, dw = (v + a * T_TR) / VEH.r_w, a / VEH.r_w
    return i1 * w * ((i1 * p["I_m"] + p["I_out"] / i2) * dw
                     + (i1 * p["c_m"] + p["c_o"] / i2) * w + wheel_load(v, a) / i2)


def linear_root(f, target: float) -> float:
    """Where the affine f(a) equals target (f sampled at two points)."""
    f0, f1 = f(0.0) - target, f(1.0) - target
    return -f0 / (f1 - f0) if f1 != f0 else math.nan


def expected_roots(arch: str, shift: str, v: float) -> list[float]:
    """Every root the boundary should split at, from the equations above: gear A's motor
    torque at 0 and +-100 % demand, gear A's clutch torque at 0, gear B's motor torque at
    +-its limit, gear B's clutch torque at 0, and (Theorem 1, dct-owc 1:2) the end of the torque
    phase at T_max, n_max, 0 speed and P_max (Eq:Pttr), and gear B's motor at the end of the
    shift (t_tr) at +-T_max, n_max, 0 speed and +-P_max."""
    p = dict(load_module(arch).PARAMETERS)
    A, B = (1, 2) if shift == "1:2" else (2, 1)
    i = {1: p["i1"], 2: p["i2"]}
    w = v / VEH.r_w
    out = []
    for gear, k in ((A, 0), (A, 1), (B, 0), (B, 1)):
        avail = t_avail(i[gear] * w)
        targets = ((0.0, SLACK * avail, -SLACK * avail) if (gear, k) == (A, 0)
                   else (0.0,) if k == 1 else (SLACK * avail, -SLACK * avail))
        for target in targets:
            out.append(linear_root(lambda a, g=gear, k=k: locked(p, g, v, a)[k], target))
    if arch == "dct-owc" and shift == "1:2":
        i1 = p["i1"]
        speed = lambda a: i1 * (v + a * T_TR) / VEH.r_w  # noqa: E731
        out += [linear_root(lambda a: eq_pttr(p, v, a) / speed(a), VEH.T_max),
                linear_root(speed, W_MAX), linear_root(speed, 0.0)]
        c2, c1, c0 = np.polyfit([-1.0, 0.0, 1.0], [eq_pttr(p, v, a) - VEH.P_max
                                                   for a in (-1.0, 0.0, 1.0)], 2)
        disc = c1 * c1 - 4 * c2 * c0
        out += ([(-c1 + s * math.sqrt(disc)) / (2 * c2) for s in (1, -1)] if disc >= 0
                else [])
        # gear B (2) at the end of the shift, t_tr: Eq:dct1/Eq:dct2 locked in gear 2 at
        # w_out(t_tr), the road load held at the start (Definition 1)
        i2 = p["i2"]

        def torque_B(a):
            w, dw = (v + a * T_TR) / VEH.r_w, a / VEH.r_w
            return (p["I_m"] * i2 * dw + p["c_m"] * i2 * w
                    + (p["I_out"] * dw + p["c_o"] * w + wheel_load(v, a)) / i2)

        speed_B = lambda a: i2 * (v + a * T_TR) / VEH.r_w  # noqa: E731
        out += [linear_root(torque_B, VEH.T_max), linear_root(torque_B, -VEH.T_max),
                linear_root(speed_B, W_MAX), linear_root(speed_B, 0.0)]
        for target in (VEH.P_max, -VEH.P_max):
            c2, c1, c0 = np.polyfit([-1.0, 0.0, 1.0], [speed_B(a) * torque_B(a) - target
                                                       for a in (-1.0, 0.0, 1.0)], 2)
            disc = c1 * c1 - 4 * c2 * c0
            out += ([(-c1 + s * math.sqrt(disc)) / (2 * c2) for s in (1, -1)] if disc >= 0
                    else [])
    return sorted(x for x in out if math.isfinite(x))


@pytest.mark.parametrize(("arch", "shift"), [("dct", "1:2"), ("dct", "2:1"),
                                             ("dct-owc", "1:2")])
def test_breakpoints_are_the_roots_of_the_paper_equations(arch, shift):
    """The roots of CRITERIA (from the generated affine gains) against the same roots solved
    from Eq:dct1/Eq:dct2/Definition 1/Eq:Pttr written above, at several speeds."""
    s = setup(arch, shift, 30.0, accel=0.0)
    which = "1" if arch == "dct-owc" else ("2" if shift == "1:2" else "3")
    for kmh in (5.0, 30.0, 65.0, 110.0):
        v = kmh * KMH
        c = bnd.Along(s.shift, s.vehicle, s.motor, np.array([v]), T_TR, which)
        got = np.sort(bnd.breakpoints(c)[0])
        got = got[np.isfinite(got)]
        want = expected_roots(arch, shift, v)
        assert len(got) == len(want), (kmh, got, want)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9, err_msg=f"{kmh} km/h")


# ------------------------------------------------------------------ Theorem 1: the exact root
def test_theorem1_boundary_is_the_eq_pttr_root_on_a_coarse_grid():
    """dct-owc 1:2 (Theorem 1, closed form): on a 12-value grid (step 0.5 m/s^2) the largest
    feasible acceleration is the root of P_m(t_tr) = w_in min(T_max, P_max / w_in) (Eq:Pttr
    written above, solved with brentq), to rounding: no tolerance enters a closed form."""
    p = dict(load_module("dct-owc").PARAMETERS)
    speeds = [20.0, 35.0, 50.0, 65.0]  # below 70 km/h: gear 1 within n_max
    b = gearsym.boundary("dct-owc", "1:2", speed_kmh=speeds, accel=(-2.5, 3.0, 12))
    for i, kmh in enumerate(speeds):
        v = kmh * KMH

        def slack(a, v=v):
            w_in = p["i1"] * (v + a * T_TR) / VEH.r_w
            return w_in * t_avail(w_in) - eq_pttr(p, v, a)

        want = brentq(slack, 0.0, 3.0, xtol=1e-14, rtol=1e-14)
        assert not b["max_at_range_end"][i]
        assert b["accel_max_mps2"][i] == pytest.approx(want, rel=1e-9, abs=1e-12), kmh


# ------------------------------------------------------------------ the narrow band
#: docs/envelope.md's narrow band: dct-owc 1:2 at 74 km/h with P_max = 100 kW (gear 1 at
#: 823 of 838 rad/s at the end of the transfer) is feasible only between the acceleration
#: at which the one-way clutch of gear 1 carries no torque and the Eq:Pttr root at 100 kW,
#: about 0.32 m/s^2 wide: a -2.5:3 m/s^2 grid of 11 values (step 0.55) has no feasible cell.
BAND = ("dct-owc", "1:2", 74.0, {"P_max": 100e3})


def band_edges(kmh: float = 74.0, P_max: float = 100e3) -> tuple[float, float]:
    """The band's ends from the paper's equations (brentq): the lower where Eq:dct2's clutch
    torque in gear 1 (locked) is 0, below which the one-way clutch would carry negative
    torque; the upper where Eq:Pttr needs exactly w_in min(T_max, P_max / w_in)."""
    p = dict(load_module("dct-owc").PARAMETERS)
    v = kmh * KMH
    lo = brentq(lambda a: locked(p, 1, v, a)[1], -2.5, 3.0, xtol=1e-14, rtol=1e-14)

    def slack(a):
        w_in = p["i1"] * (v + a * T_TR) / VEH.r_w
        return w_in * t_avail(w_in, P_max=P_max) - eq_pttr(p, v, a)

    return lo, brentq(slack, lo, 3.0, xtol=1e-14, rtol=1e-14)


def test_band_narrower_than_the_grid_step_is_found():
    """docs/envelope.md: the band above (:data:`BAND`, edges by hand) is narrower than the
    step of an 11-value grid, which has no feasible cell; the boundary finds both edges on
    that grid and on one 100 times finer, check is feasible just inside and not outside."""
    arch, shift, kmh, params = BAND
    lo, hi = band_edges()
    assert 0.25 < hi - lo < 0.55 / 1.5
    coarse = gearsym.map(arch, shift, speed_kmh=[kmh], accel=(-2.5, 3.0, 11), params=params)
    assert not (coarse.feasible == 1.0).any()
    for n in (11, 1001):
        b = gearsym.boundary(arch, shift, speed_kmh=[kmh], accel=(-2.5, 3.0, n),
                             params=params, tol=1e-4)
        assert b["accel_max_mps2"][0] == pytest.approx(hi, abs=1e-4), n
        assert b["accel_min_mps2"][0] == pytest.approx(lo, abs=1e-4), n
        assert not b["max_at_range_end"][0] and not b["min_at_range_end"][0]
    assert coarse.boundary["accel_max_mps2"][0] == pytest.approx(hi, abs=1e-3)
    assert coarse.boundary["accel_min_mps2"][0] == pytest.approx(lo, abs=1e-3)
    for a, want in ((lo + 1e-3, True), (hi - 1e-3, True), (lo - 1e-3, False),
                    (hi + 1e-3, False)):
        assert (gearsym.check(arch, shift, speed_kmh=kmh, accel=a, params=params).feasible
                is True) == want, a


# ------------------------------------------------------------------ every shift, against check
CASES = [("dct", "1:2", "accel", (-2.5, 3.0), {}),                    # Theorem 2, regen
         ("dct", "2:1", "dtd", (-100.0, 100.0), {}),                  # Theorem 3, regen
         ("dct", "2:1", "accel", (-2.5, 3.0), {"P_max": 150e3, "m": 8000.0}),
         ("dct-owc", "1:2", "dtd", (-100.0, 100.0), {"T_max": 380.0})]  # Theorem 1
SPEEDS = [12.0, 30.0, 70.0]


@pytest.mark.parametrize(("arch", "shift", "axis", "rng", "params"), CASES,
                         ids=[f"{a}-{s}-{x}-{'-'.join(p) or 'default'}"
                              for a, s, x, _, p in CASES])
def test_boundary_is_checks_and_does_not_depend_on_the_grid(arch, shift, axis, rng, params):
    """On a coarse grid (7 values) and a fine one (111): the same boundary within tol; the
    scalar check feasible just inside it and not feasible just outside nor at 5 points further
    out; every feasible cell of the fine map inside [min, max]."""
    tol = 1e-3 if axis == "accel" else 1e-2  # m/s^2 or percent
    kw = {"params": params or None, "tol": tol}
    b7 = gearsym.boundary(arch, shift, speed_kmh=SPEEDS, **{axis: (*rng, 7)}, **kw)
    m = gearsym.map(arch, shift, speed_kmh=SPEEDS, **{axis: (*rng, 111)},
                    params=params or None)
    b111 = m.boundary
    key = "accel_{}_mps2" if axis == "accel" else "dtd_{}_percent"
    step = 3 * tol
    found = 0
    for i, kmh in enumerate(SPEEDS):
        def ok(x, kmh=kmh):
            return gearsym.check(arch, shift, speed_kmh=kmh, params=params or None,
                                 **{axis: float(x)}).feasible is True

        cells = m.values[m.feasible[i] == 1.0]
        for side, sign, end in (("max", 1, rng[1]), ("min", -1, rng[0])):
            x7, x111 = b7[key.format(side)][i], b111[key.format(side)][i]
            where = f"{kmh} km/h {side}: {x7} (7 values) {x111} (111 values)"
            if math.isnan(x7):
                assert math.isnan(x111) and not cells.size, where
                assert not any(ok(x) for x in np.linspace(*rng, 9)), where
                continue
            assert x7 == pytest.approx(x111, abs=2 * tol), where
            assert cells.size == 0 or sign * (cells.max() if sign > 0 else cells.min()) \
                <= sign * x111 + 1e-9, where
            if b7[f"{side}_at_range_end"][i]:
                assert x7 == end and ok(end), where
                continue
            found += 1
            assert ok(x7 - sign * step), where
            assert not any(ok(x) for x in np.linspace(x7 + sign * step, end, 5)), where
    assert found >= 2


def test_one_value_range_and_a_range_past_the_motor():
    """A one-value range: the boundary is that value where check is feasible there, nothing
    otherwise; a range entirely past 100 % demand has nothing feasible."""
    for a in (0.5, 2.9):
        b = gearsym.boundary("dct", "2:1", speed_kmh=[30.0], accel=(a, a, 1))
        ok = gearsym.check("dct", "2:1", speed_kmh=30.0, accel=a).feasible is True
        assert bool(b["max_at_range_end"][0]) == ok and bool(b["min_at_range_end"][0]) == ok
        assert (b["accel_max_mps2"][0] == a) if ok else math.isnan(b["accel_max_mps2"][0])
    b = gearsym.boundary("dct", "2:1", speed_kmh=[30.0], accel=(4.0, 6.0, 3))
    assert math.isnan(b["accel_max_mps2"][0]) and math.isnan(b["accel_min_mps2"][0])
    assert gearsym.check("dct", "2:1", speed_kmh=30.0, accel=5.0).feasible is False


DOCS = Path(__file__).resolve().parent.parent / "docs" / "topologies"


@pytest.mark.parametrize(("topology", "shift"), [("simpson.toml", "3:1"), ("zf8hp.toml", "1:2")])
def test_boundary_of_docs_topologies_is_checks(topology, shift):
    """Planetary topologies (derived, not built in): on a coarse grid the scalar check is
    feasible just inside the boundary and not feasible just outside it nor further out."""
    arch = str(DOCS / topology)
    rng = (-2.5, 3.0)
    b = gearsym.boundary(arch, shift, speed_kmh=[15.0, 50.0], accel=(*rng, 12))
    found = 0
    for i, kmh in enumerate(b["speed_kmh"]):
        def ok(x, kmh=float(kmh)):
            return gearsym.check(arch, shift, speed_kmh=kmh, accel=float(x)).feasible is True

        for side, sign, end in (("max", 1, rng[1]), ("min", -1, rng[0])):
            x = b[f"accel_{side}_mps2"][i]
            if math.isnan(x) or b[f"{side}_at_range_end"][i]:
                continue
            found += 1
            assert ok(x - sign * 3e-3), (kmh, side, x)
            assert not any(ok(u) for u in np.linspace(x + sign * 3e-3, end, 4)), (kmh, side, x)
    assert found >= 3
