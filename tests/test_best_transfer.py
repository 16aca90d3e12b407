"""Theorem 2 over every admissible torque transfer (issue 15, items 3 and 5).

The reference is the dual-clutch model of the paper written here by hand (Eq:dct1, Eq:dct2,
the parameters of src/gearsym/builtin/dct.toml, the example vehicle's motor and Definition
1's load), not gearsym's model: in the speed phase T_2 = 0 and T_1 keeps the output on its
no-jerk trajectory; in the transfer T_1 follows a shape, T_2 then follows from Eq:dct2; the
motor gives T_avail(w_m) = min(T_max, P_max / w_m) and, at n_max, no more than keeps w_m
there. A transfer shape is admissible when T_1 falls monotonically to 0 within the window
t_tr with |dT_1/dt| <= dTdt_max and |dT_2/dt| <= dTdt_max.

* A brute-force search over random piecewise-linear shapes (every start Delta_M of the speed
  phase on a grid) never beats the shape that lets T_1 fall at the largest admissible rate
  from the start (the best transfer of docs/theorem2.md), and gearsym's verdict is whether
  that best shape keeps Delta_M >= 0 from some reachable Delta_M.
* Every feasible verdict of a map (both profiles) rests on a construction that keeps the
  motor at or below n_max: the hand-written replay from gearsym's smallest sufficient
  Delta_M keeps the slip >= 0 with the motor held at n_max.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tomllib

import gearsym
from gearsym.numeric.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent
P = tomllib.loads((ROOT / "src/gearsym/builtin/dct.toml").read_text())["parameters"]
VEH = load_vehicle()
R = VEH.dTdt_max
T_TR = 0.2
KMH = 1 / 3.6


def wheel_load(v: float, a: float) -> float:
    """T_o = m r_w a + T_v (Definition 1; the dct has no final drive)."""
    mg = VEH.m * VEH.g
    T_v = VEH.r_w * (0.5 * VEH.rho * VEH.A_f * VEH.C_d * v**2 + mg * VEH.C_r
                     * math.cos(VEH.alpha) + mg * math.sin(VEH.alpha))
    return VEH.m * VEH.r_w * a + T_v


def t_avail(w):
    return np.minimum(VEH.T_max, VEH.P_max / np.maximum(w, 1e-9))


class Cell:
    """One scenario of the dct upshift 1:2 (i1 = gear 1, i2 = gear 2)."""

    def __init__(self, kmh: float, a: float):
        v = kmh * KMH
        self.w_out0, self.a_out, self.T_o = v / VEH.r_w, a / VEH.r_w, wheel_load(v, a)

    def w_out(self, t):
        return self.w_out0 + self.a_out * t

    def out_need(self, t):
        """i1 T_1 + i2 T_2 that Eq:dct2 needs on the no-jerk trajectory."""
        return P["I_out"] * self.a_out + P["c_o"] * self.w_out(t) + self.T_o

    def dw(self, t, w, T1):
        """Eq:dct1 with T_2 from Eq:dct2, the motor at its limit and held at n_max."""
        T2 = (self.out_need(t) - P["i1"] * T1) / P["i2"]
        d = (t_avail(w) - P["c_m"] * w - T1 - T2) / P["I_m"]
        return np.where((w >= VEH.w_max) & (d > 0), 0.0, d)

    def delta(self, t, w):
        return w - P["i1"] * self.w_out(t)

    def speed_phase(self, dt: float = 2e-4, t_max: float = 20.0):
        """T_2 = 0: until n_max, a stall of Delta_M or t_max. Returns arrays t, w."""
        ts, ws = [0.0], [P["i1"] * self.w_out0]

        def f(t, w):
            T1 = self.out_need(t) / P["i1"]
            return (min(VEH.T_max, VEH.P_max / w) - P["c_m"] * w - T1) / P["I_m"]

        t, w = 0.0, ws[0]
        while t < t_max:
            k1 = f(t, w)
            if k1 - P["i1"] * self.a_out <= 0:  # Delta_M stops growing
                break
            k2 = f(t + dt / 2, w + dt / 2 * k1)
            k3 = f(t + dt / 2, w + dt / 2 * k2)
            k4 = f(t + dt, w + dt * k3)
            w_new = w + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if w_new >= VEH.w_max:
                s = (VEH.w_max - w) / (w_new - w)
                ts.append(t + s * dt)
                ws.append(VEH.w_max)
                break
            t, w = t + dt, w_new
            ts.append(t)
            ws.append(w)
        return np.array(ts), np.array(ws)

    def fall_limit(self) -> float:
        """The largest rate at which T_1 may fall: |dT_1/dt| <= R and, from Eq:dct2,
        dT_2/dt = (c_o a_out - i1 dT_1/dt) / i2 <= R."""
        return min(R, (P["i2"] * R - P["c_o"] * self.a_out) / P["i1"])

    def transfers(self, t1, w1, slopes, seg):
        """Transfers from (t1, w1) (arrays, one per shape) with T_1 piecewise linear:
        ``slopes`` (shapes, K) its rates on K segments of length ``seg`` (shapes,). Returns
        (smallest Delta_M over the transfer, Delta_M at its end, largest w_m)."""
        n, K = slopes.shape
        sub = 24
        T1 = self.out_need(t1) / P["i1"]
        t, w = t1.copy(), w1.copy()
        low, top = self.delta(t, w), w.copy()
        for k in range(K):
            h = seg / sub
            for _ in range(sub):
                w = np.minimum(self._step(t, w, T1, slopes[:, k], h), VEH.w_max)
                T1 = T1 + slopes[:, k] * h
                t = t + h
                low, top = np.minimum(low, self.delta(t, w)), np.maximum(top, w)
        return low, self.delta(t, w), top

    def _step(self, t, w, T1, slope, h):
        """One RK4 step with T_1 = T1 + slope (tau - t) on the step."""
        def f(tt, ww):
            return self.dw(tt, ww, T1 + slope * (tt - t))
        k1 = f(t, w)
        k2 = f(t + h / 2, w + h / 2 * k1)
        k3 = f(t + h / 2, w + h / 2 * k2)
        k4 = f(t + h, w + h * k3)
        return w + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def best(self, t1, w1):
        """The fastest admissible fall of T_1 from each start: one segment."""
        T1 = self.out_need(t1) / P["i1"]
        r = self.fall_limit()
        return self.transfers(t1, w1, -r * np.ones((len(t1), 1)), T1 / r)

    def linear(self, t1, w1, t_tr=T_TR):
        T1 = self.out_need(t1) / P["i1"]
        return self.transfers(t1, w1, (-T1 / t_tr)[:, None], np.full(len(t1), t_tr))

    def starts(self, n: int = 24):
        """Start points on the speed phase, evenly in time, the end included."""
        ts, ws = self.speed_phase()
        k = np.unique(np.linspace(0, len(ts) - 1, n).round().astype(int))
        return ts[k], ws[k]


def random_shapes(cell: Cell, t1, rng, per_start: int = 60, K: int = 5):
    """Random admissible shapes for each start: a duration in the window and K segment
    rates (Dirichlet shares of the fall), rates beyond the limit rejected."""
    T1 = cell.out_need(t1) / P["i1"]
    r = cell.fall_limit()
    rows, slopes, segs = [], [], []
    for i, T in enumerate(T1):
        d_min = T / r
        got = 0
        for _ in range(50 * per_start):
            if got >= per_start:
                break
            D = d_min * (1 + rng.exponential(0.6)) if rng.random() < 0.7 else \
                rng.uniform(d_min, T_TR)
            if D > T_TR:
                continue
            share = rng.dirichlet(np.full(K, rng.choice([0.3, 1.0, 3.0])))
            s = -T * share / (D / K)
            if np.abs(s).max() > r:
                continue
            rows.append(i)
            slopes.append(s)
            segs.append(D / K)
            got += 1
    rows = np.array(rows)
    return rows, np.array(slopes), np.array(segs)


def _cells(n: int = 10, seed: int = 15) -> list[tuple[float, float]]:
    """Random points of the dct 1:2 map that Theorem 2's transfer decides (feasible, or
    every transfer reversed), both kinds."""
    m = gearsym.map("dct", "1:2", speed_kmh="15:100:18", accel="0.2:2.5:24", boundary=False,
                    figures=False)
    rng = np.random.default_rng(seed)
    out = []
    for kind in ("none", "delta_s < 0 after the transfer"):
        hits = np.argwhere((m["theorem"] == "2") & (m["binding"] == kind))
        for i, j in hits[rng.choice(len(hits), min(n // 2, len(hits)), replace=False)]:
            out.append((float(m.speed_kmh[i]), float(m.values[j])))
    return out


CELLS = _cells() + [(60.0, 1.2), (75.0, 0.6), (72.5, 0.8)]  # and the issue's cells


@pytest.mark.parametrize("cell", CELLS, ids=[f"{v:.1f}kmh-{a:.2f}" for v, a in CELLS])
def test_best_transfer_against_brute_force(cell):
    kmh, a = cell
    v = gearsym.check("dct", "1:2", speed_kmh=kmh, accel=a)
    c = Cell(kmh, a)
    if v.theorem != "2" or "blocked_by" in v.values:
        pytest.skip("not decided by Theorem 2's transfer")
    t1, w1 = c.starts()
    low_best, _, top = c.best(t1, w1)
    assert top.max() <= VEH.w_max * (1 + 1e-12)
    rng = np.random.default_rng(int(kmh * 100 + a * 10))
    rows, slopes, segs = random_shapes(c, t1, rng)
    low_rand, _, _ = c.transfers(t1[rows], w1[rows], slopes, segs)
    # Each random shape A (start t_1, end t_e) against the fastest fall B that ends at the
    # same t_e, started later on the speed phase (t_1' + tau(t_1') = t_e, tau = T_1 / rate):
    # B keeps T_1 at least as high at every time, so Delta_M too (docs/theorem2.md).
    ts, ws = c.speed_phase()
    ends = ts + c.out_need(ts) / P["i1"] / c.fall_limit()
    t_e = t1[rows] + segs * slopes.shape[1]
    inside = t_e <= ends[-1]
    t1b = np.interp(t_e[inside], ends, ts)
    assert np.all(t1b >= t1[rows][inside] - 1e-9)
    low_b, _, _ = c.best(t1b, np.interp(t1b, ts, ws))
    worst = np.max(low_rand[inside] - low_b)
    assert worst <= 1e-3, worst
    # Over every start: no random shape finds a positive slip where the fastest fall
    # does not.
    assert np.max(low_rand) <= np.max(low_best) + 1e-3
    # The linear ramp over the window is one admissible shape when slow enough.
    lin = c.linear(t1, w1)[0]
    slow = c.out_need(t1) / P["i1"] / T_TR <= c.fall_limit()
    assert np.all(lin[slow] <= low_best[slow] + 1e-6)
    margin = float(np.max(low_best))  # > 0: some start keeps the slip positive
    # Theorem 2's own answer (a sufficient Delta_M); the verdict also needs gear B to carry
    # the demand at the end (tests/test_gear_b.py), as at 60 km/h and 1.2 m/s^2.
    transfer_ok = v.values["delta_m_required_rad_s"] is not None
    if abs(margin) > 0.05:
        assert transfer_ok is (margin > 0), (v.reason, margin)
    assert v.feasible is (transfer_ok and "cannot carry the demand" not in v.reason)
    if not transfer_ok:  # the dct case of the proof: no admissible transfer exists
        assert "jerk is unavoidable" in v.reason, v.reason
    if transfer_ok:
        dur = v.values["transfer_duration_s"]
        T1_req = c.out_need(0.0) / P["i1"]
        assert dur == pytest.approx(T1_req / c.fall_limit(), rel=0.05)
        assert dur <= T_TR


def test_issue_cells():
    """60 km/h, 1.2 m/s^2: the linear 0.2 s ramp reverses the clutch, a faster admissible
    transfer does not (Theorem 2 is satisfied; the shift is still NOT feasible, since gear 2
    would need 461.6 N m of the motor's 450 at the end: tests/test_gear_b.py). 75 km/h,
    0.6 m/s^2: the gear-1 speed itself passes n_max before a 0.2 s transfer ends, so the
    linear ramp cannot work; the rate-limited transfer ends first."""
    lin = gearsym.check("dct", "1:2", speed_kmh=60, accel=1.2, transfer_profile="linear")
    best = gearsym.check("dct", "1:2", speed_kmh=60, accel=1.2)
    assert lin.feasible is False and "jerk is unavoidable" not in lin.reason
    assert best.values["transfer_profile"] == "rate-limited"
    assert best.values["delta_m_required_rad_s"] is not None
    assert best.feasible is False and "gear 2 cannot carry the demand" in best.reason
    c = Cell(60, 1.2)
    t1, w1 = c.starts()
    assert np.max(c.linear(t1, w1)[0]) < 0 < np.max(c.best(t1, w1)[0])

    c = Cell(75, 0.6)
    t_cross = (VEH.w_max / P["i1"] - c.w_out0) / c.a_out
    assert 0.18 < t_cross < T_TR
    lin = gearsym.check("dct", "1:2", speed_kmh=75, accel=0.6, transfer_profile="linear")
    best = gearsym.check("dct", "1:2", speed_kmh=75, accel=0.6)
    assert lin.feasible is False
    assert best.feasible is True and best.values["transfer_duration_s"] < t_cross
    t1, w1 = c.starts()
    assert np.max(c.linear(t1, w1)[0]) < 0 < np.max(c.best(t1, w1)[0])


def test_unavoidable_only_when_no_transfer_fits():
    """A rate limit so low that T_1 cannot reach 0 inside the window: no admissible transfer
    exists, and the verdict says so."""
    v = gearsym.check("dct", "1:2", speed_kmh=60, accel=1.2, params={"dTdt_max": 1500.0})
    assert v.feasible is False and "unavoidable" in v.reason
    c = Cell(60, 1.2)
    T1 = c.out_need(0.0) / P["i1"]
    r = min(1500.0, (P["i2"] * 1500.0 - P["c_o"] * c.a_out) / P["i1"])
    assert T1 / r > T_TR
    assert v.values["transfer_duration_s"] == pytest.approx(T1 / r, rel=0.05)
    m = gearsym.map("dct", "1:2", speed_kmh=[60.0], accel=[1.2], boundary=False,
                    params={"dTdt_max": 1500.0})
    assert m["binding"][0, 0] == "torque-rate limit" and m.feasible[0, 0] == 0.0
    assert m["margin"][0, 0] == pytest.approx(T_TR - T1 / r, rel=0.05, abs=2e-3)


@pytest.mark.parametrize("profile", ["rate-limited", "linear"])
@pytest.mark.parametrize("axis", ["accel", "dtd"])
def test_feasible_cells_keep_the_speed_limit(profile, axis):
    """Every feasible Theorem 2 cell of a dct map rests on a construction within n_max: the
    replay from gearsym's smallest sufficient Delta_M (speed phase, then the profile's
    transfer, the motor held at n_max) keeps Delta_M >= 0."""
    rng = "0.2:2.6:9" if axis == "accel" else "20:100:9"
    m = gearsym.map("dct", "1:2", speed_kmh="30:110:9", **{axis: rng}, boundary=False,
                    transfer_profile=profile)
    hits = np.argwhere((m["theorem"] == "2") & (m.feasible == 1.0))
    assert len(hits) > 10
    for i, j in hits:
        kmh = float(m.speed_kmh[i])
        a = float(m["accel_mps2"][i, j])
        c = Cell(kmh, a)
        req = float(m["delta_m_required_rad_s"][i, j])
        ts, ws = c.speed_phase()
        d = c.delta(ts, ws)
        k = min(int(np.searchsorted(d, req)), len(ts) - 1)
        t1, w1 = np.array([ts[k]]), np.array([ws[k]])
        low, _, top = (c.linear if profile == "linear" else c.best)(t1, w1)
        assert top[0] <= VEH.w_max * (1 + 1e-12)
        assert low[0] >= -0.05, (kmh, a, req, low[0])


def test_unproved_best_is_not_called_unavoidable():
    """dbt (ring and sun inertias): the on-coming torque depends on w_in and T_m, where the
    proof does not cover the rate-limited transfer; where no transfer suffices there is no
    verdict, not a claim that jerk is unavoidable. The linear profile never claims it."""
    v = gearsym.check("dbt", "1:2", speed_kmh=70, dtd=96)
    assert v.feasible is None and v.theorem == "2"
    assert "jerk is unavoidable" not in v.reason and "not proved" in v.reason
    lin = gearsym.check("dct", "1:2", speed_kmh=35, accel=2.2, transfer_profile="linear")
    assert lin.feasible is False and "jerk is unavoidable" not in lin.reason


@pytest.mark.parametrize(("arch", "kmh", "a"), [("dct", 65, 1.1), ("dbt", 60, 1.0)])
def test_trajectory_runs_an_admissible_transfer(arch, kmh, a):
    """``gearsym trajectory`` runs check's transfer: on its own full-residual time series the
    element torques move within dTdt_max through the torque phase, the off-going one falls
    monotonically to 0 without reversing, and the slip stays >= 0 (cells where the paper's
    linear ramp reverses the clutch and gear 2 carries the demand at the end; at 60 km/h and
    1.2 m/s^2 the dct's gear 2 cannot)."""
    from gearsym.numeric import trajectory
    from gearsym.numeric.setup import setup

    s = setup(arch, "1:2", kmh, accel=a)
    v = gearsym.check(arch, "1:2", speed_kmh=kmh, accel=a)
    assert v.feasible is True
    assert gearsym.check(arch, "1:2", speed_kmh=kmh, accel=a,
                         transfer_profile="linear").feasible is False
    tr = trajectory.for_setup(s.shift, s.scenario, s.motor, T_TR, s.vehicle.dTdt_max)
    assert tr.info["transfer_profile"] == "rate-limited"
    k = np.flatnonzero(tr.phase == "torque")
    k = np.concatenate([[k[0] - 1], k])  # from the last point of the speed phase
    t, T_A, T_B = tr.t[k], tr.T_A[k], tr.T_B[k]
    assert t[-1] - t[0] == pytest.approx(tr.info["transfer_duration_s"], rel=0.02)
    assert t[-1] - t[0] <= T_TR
    for T in (T_A, T_B):
        assert np.max(np.abs(np.diff(T) / np.diff(t))) <= R * 1.01
    assert np.all(np.sign(T_A[:-1]) == np.sign(T_A[0])) and abs(T_A[-1]) < 1e-6 * abs(T_A[0])
    assert np.all(np.diff(np.abs(T_A)) <= 1e-9)
    slip = tr.w_in[k] - tr.r_A * tr.w_out[k]
    assert slip.min() >= -1e-6 and tr.w_in[k].max() <= VEH.w_max
    if arch == "dct":
        lin = trajectory.for_setup(s.shift, s.scenario, s.motor, T_TR, s.vehicle.dTdt_max,
                                   transfer_profile="linear")
        assert lin.info["delta_s_rad_s"] < 0
