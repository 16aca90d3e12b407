"""Theorem 3 on a coupled model: an on-coming brake engaged early can do what the inertia phase
with it open cannot (issue 16 item 2; docs/theorem3.md, "Early on-coming torque").

The reference is the dbt typed in from dbt.toml (Eq:DBTEOM1-Eq:DBTc2 reduced to the
coordinates (w_m, w_out) by Lagrange's equations, as in tests/test_ocp.py) with the friction
law Eq:T1 (a slipping brake's torque opposes its shaft's motion) and Definition 1's output.
In the 2:1 inertia phase the ring (brake B1, on-coming) and the sun (brake B2, off-going) both
turn forwards, so both brakes can only carry torque <= 0 on their shafts. Two inertia phases
are integrated by scipy from gear-2 speed:

- ``open``: B1 open (Theorem 3's phase), the motor at T_avail(w) unless the output equation
  then needs a driving sun torque, in which case the sun carries none and the motor torque is
  what the output equation leaves (the best B1-open phase);
- ``early``: the same, but where the sun's torque would have to drive, the motor stays at
  T_avail(w) and the ring brake takes what the output equation needs, if that brakes.

Where ``open`` never synchronises and ``early`` does within n_max, Theorem 3's "no no-jerk
downshift" is not proved. gearsym's vertex law (docs/theorem3.md) lets the on-coming element
brake early; the independent version here is a linear programme solved by scipy (``linprog``)
at every state of the typed-in model: the largest w_m' over the admissible actuations
(|T_m| <= T_avail, both brakes <= 0, the output equation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _dbt_model import GEAR_1, GEAR_2, P_max, T_max, accels, load, speeds, torque_for, w_max
from scipy.integrate import solve_ivp
from scipy.optimize import linprog

import gearsym
from gearsym.numeric.envelope import decode, grid_verdicts
from gearsym.numeric.setup import setup


def phase(v_kmh: float, a: float, early: bool, horizon: float = 60.0):
    """The inertia phase from gear-2 speed; returns (t_s or None, the lowest ring torque)."""
    w_o0, a_o, T_o = load(v_kmh, a)
    lowest = [0.0]

    def solve_for(w, w_o, fixed: dict, free: str) -> float:
        return torque_for(w, w_o, a_o, T_o, fixed, free)

    def rhs(t, y):
        w, w_o = y[0], w_o0 + a_o * t
        avail = min(T_max, P_max / w)
        T_sun = solve_for(w, w_o, {"T_m": avail}, "T_sun")
        T_m, T_ring = avail, 0.0
        if T_sun > 0:  # the sun brake would have to drive
            T_sun = 0.0
            if early:
                T_ring = solve_for(w, w_o, {"T_m": avail}, "T_ring")
            if not early or T_ring > 0:  # the ring cannot help: lower the motor torque
                T_ring = 0.0
                T_m = solve_for(w, w_o, {}, "T_m")
        lowest[0] = min(lowest[0], T_ring)
        return [accels(w, w_o, T_m, T_ring, T_sun, T_o)[0]]

    def sync(t, y):  # ring at rest: gear 1
        return speeds(y[0], w_o0 + a_o * t)[0]
    sync.terminal, sync.direction = True, -1

    sol = solve_ivp(rhs, (0.0, horizon), [GEAR_2 * w_o0], events=[sync], max_step=0.01,
                    rtol=1e-9, atol=1e-9)
    t_s = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    assert t_s is None or sol.y[0].max() <= w_max
    return t_s, lowest[0]


def test_the_early_on_coming_brake_synchronises_where_the_open_one_cannot():
    """dbt 2:1 at 63.28 km/h, 56.73 % (the oracle's cell): with B1 open the motor never
    reaches gear-1 speed; with B1 braking early it does. gearsym, once "no no-jerk downshift"
    there, then no verdict, now says feasible with the early on-coming brake, and its
    synchronisation is the typed-in model's under the same construction."""
    a = setup("dbt", "down", 63.28, dtd_percent=56.73).scenario.a
    assert phase(63.28, a, early=False)[0] is None
    t_s, T_ring = phase(63.28, a, early=True)
    assert t_s is not None and 0.5 < t_s < 5.0 and T_ring < -1.0  # the ring really brakes
    v = gearsym.check("dbt", "down", speed_kmh=63.28, dtd=56.73)
    assert v.feasible is True and "vertex law" in v.values["inertia_phase"]
    assert abs(v.values["sync_time_s"] - t_s) < 1e-4 * t_s


def test_the_held_premise_fails_on_the_dbt_downshift_by_the_typed_in_model():
    """The sign the premise states, from the typed-in model: with the sun's torque at zero
    and the motor torque set by the output equation, a braking ring torque (< 0) speeds the
    motor up (d(w_m')/dT_ring < 0)."""
    v = gearsym.check("dbt", "down", speed_kmh=63.28, dtd=56.73)
    w, w_o = 400.0, 300.0  # inside the inertia phase (ring and sun forwards)
    assert all(x > 0 for x in speeds(w, w_o))

    def w_m_dot(T_ring: float) -> float:  # T_m from w_out' = 0 with T_sun = 0
        f0 = accels(w, w_o, 0.0, T_ring, 0.0, 0.0)
        f1 = accels(w, w_o, 1.0, T_ring, 0.0, 0.0)
        T_m = -f0[1] / (f1[1] - f0[1])
        return accels(w, w_o, T_m, T_ring, 0.0, 0.0)[0]

    assert w_m_dot(-10.0) > w_m_dot(0.0)
    assert not v.conditions["early_on_coming_slows_held_input"] > 0


def test_map_agrees_with_check_and_the_dct_keeps_its_verdicts():
    """The map's verdicts are check's where the vertex law decides (no premise left failed);
    the dct (the motor torque does not move the off-going torque) keeps its own."""
    speeds_ = np.array([55.0, 63.28, 75.0])
    dtds = np.array([40.0, 56.73, 70.0])
    for arch in ("dbt", "dct"):
        s = setup(arch, "down", 60.0, dtd_percent=50.0)
        grid = grid_verdicts(s.shift, s.vehicle, s.motor, speeds_, dtds, "dtd_percent",
                             figures=False)
        for i, sp in enumerate(speeds_):
            for j, d in enumerate(dtds):
                v = gearsym.check(arch, "down", speed_kmh=float(sp), dtd=float(d))
                same = (np.isnan(grid["feasible"][i, j]) if v.feasible is None
                        else grid["feasible"][i, j] == float(v.feasible))
                assert same, (arch, sp, d)
                assert v.values.get("premise_failed") is None, (arch, sp, d)
                assert decode("binding", grid["binding"][i, j]) != "premise", (arch, sp, d)
        if arch == "dbt":
            assert grid["feasible"][1, 1] == 1.0


# ------------------------------------------------------------------ the vertex law, typed in
def _rates(w: float, w_o: float, a_o: float, T_o: float):
    """w_m' and w_out' as affine functions of x = (T_m, T_ring, T_sun) in the typed-in model:
    (offset, gains) each."""
    base = accels(w, w_o, 0.0, 0.0, 0.0, T_o)
    cols = [accels(w, w_o, *e, T_o) - base for e in np.eye(3)]
    return base, np.array(cols).T  # rows: (w_m', w_out')


def largest_rate(w: float, w_o: float, a_o: float, T_o: float, lowest: bool = False):
    """max (or min) of w_m' over the admissible actuations by linprog (HiGHS): T_m within
    T_avail(w), both brakes braking (<= 0: ring and sun turn forwards in the phase), the
    output equation at w_out' = a_o. Returns (rate, x) or (None, None) if unbounded."""
    base, G = _rates(w, w_o, a_o, T_o)
    avail = min(T_max, P_max / w)
    sign = 1.0 if lowest else -1.0
    r = linprog(sign * G[0], A_eq=G[1:2], b_eq=[a_o - base[1]],
                bounds=[(-avail, avail), (None, 0.0), (None, 0.0)], method="highs")
    if r.status == 3:
        return None, None
    assert r.status == 0, r.message
    return float(base[0] + G[0] @ r.x), r.x


def law_phase(v_kmh: float, a: float, horizon: float = 10.0):
    """The inertia phase under the typed-in vertex law from gear-2 speed until gear-1 speed
    (the ring at rest) or ``horizon``, held below n_max where the output slows; returns (t_s
    or None, the peak motor speed, the dense solution)."""
    w_o0, a_o, T_o = load(v_kmh, a)
    w_cap = w_max * (1 - 1e-6)

    def rhs(t, y):
        w, w_o = y[0], w_o0 + a_o * t
        best = largest_rate(w, w_o, a_o, T_o)[0]
        if a_o < 0 and w >= w_cap:
            low = largest_rate(w, w_o, a_o, T_o, lowest=True)[0]
            best = max(min(best, 0.0), -np.inf if low is None else low)
        return [best]

    def sync(t, y):
        return speeds(y[0], w_o0 + a_o * t)[0]
    sync.terminal, sync.direction = True, -1

    def relock(t, y):  # the input falls back to gear-2 speed: the sun brake locks again
        return speeds(y[0], w_o0 + a_o * t)[1] + 1e-9 * (t == 0.0)
    relock.terminal, relock.direction = True, -1

    sol = solve_ivp(rhs, (0.0, horizon), [GEAR_2 * w_o0], events=[sync, relock],
                    max_step=0.05, rtol=1e-9, atol=1e-9, dense_output=True)
    t_s = float(sol.t_events[0][0]) if len(sol.t_events[0]) else None
    return t_s, float(sol.y[0].max()), sol


def random_phase(v_kmh: float, a: float, seed: int, t_end: float):
    """An inertia phase under random admissible actuations, piecewise constant in (the motor
    torque's share of T_avail, a tie-up torque) over random intervals: at a motor torque the
    output equation leaves one brake's torque (the other at zero, whichever brakes) plus
    the tie-up along which both brake more. Returns the dense solution up to t_end or the
    sync."""
    rng = np.random.default_rng(seed)
    w_o0, a_o, T_o = load(v_kmh, a)
    knots = np.cumsum(rng.uniform(0.02, 0.3, 400))
    share = np.where(rng.random(400) < 0.4, 1.0, 1.0 - 2.0 * rng.random(400) ** 3)
    tie = np.where(rng.random(400) < 0.4, 0.0, rng.uniform(0.0, 80.0, 400))

    def actuation(t, w, w_o):
        k = min(int(np.searchsorted(knots, t)), 399)
        T_m = share[k] * min(T_max, P_max / w)
        base, G = _rates(w, w_o, a_o, T_o)
        need = a_o - base[1] - G[1, 0] * T_m
        T_ring, T_sun = need / G[1, 1], 0.0
        if T_ring > 0:
            T_ring, T_sun = 0.0, need / G[1, 2]
        if T_sun > 0:  # neither brake alone: this motor torque is not admissible
            return None
        d = np.array([-1.0, G[1, 1] / G[1, 2]])  # ring brakes more, the sun follows
        assert d[1] < 0  # a tie-up: both brake more
        return T_m, T_ring + tie[k] * d[0], T_sun + tie[k] * d[1]

    def rhs(t, y):
        w, w_o = y[0], w_o0 + a_o * t
        x = actuation(t, w, w_o)
        if x is None:  # then the law's own actuation
            x = tuple(largest_rate(w, w_o, a_o, T_o)[1])
        return [accels(w, w_o, x[0], x[1], x[2], T_o)[0]]

    def sync(t, y):
        return speeds(y[0], w_o0 + a_o * t)[0]
    sync.terminal, sync.direction = True, -1
    return solve_ivp(rhs, (0.0, t_end), [GEAR_2 * w_o0], events=[sync], max_step=0.02,
                     rtol=1e-8, atol=1e-8, dense_output=True)


#: Former no-verdict cells of dbt 2:1 (speed km/h, DTD %, gearsym's verdict now, checked by
#: the oracle in test_the_former_no_verdict_cells_agree_with_the_oracle): feasible ones and
#: not-feasible ones, never synchronising or only above n_max.
SAMPLE = [(63.28, 56.73, True), (75.0, 28.0, True), (65.0, 56.0, False), (45.0, 80.0, False)]
FULL_SAMPLE = SAMPLE + [(55.0, 76.0, False), (75.0, 36.0, False), (80.0, 4.0, True),
                        (60.0, 64.0, False), (70.0, 84.0, False)]


def _judge(kmh: float, dtd: float, want: bool, seeds: int) -> None:
    v = gearsym.check("dbt", "down", speed_kmh=kmh, dtd=dtd, certify=want)
    assert v.feasible is want and "vertex law" in v.values["inertia_phase"], (kmh, dtd)
    a = setup("dbt", "down", kmh, dtd_percent=dtd).scenario.a
    t_s, peak, law = law_phase(kmh, a)
    if want:  # the witness certifies, and the typed-in law synchronises as gearsym's
        assert v.values["certified"], v.values["certification"].get("failed")
        assert t_s is not None and abs(t_s - v.values["sync_time_s"]) < 1e-3 * t_s
        assert peak <= w_max
        end = t_s
    else:  # the typed-in law does not synchronise within n_max (gearsym looks 60 s, this
        # 10 s: then the input is behind gear-1 speed and falling further behind)
        w_o0, a_o, T_o = load(kmh, a)
        assert t_s is None or GEAR_1 * (w_o0 + a_o * t_s) > w_max, (kmh, dtd, t_s)
        if t_s is None and not law.t_events[1].size:  # (not caught by gear-2 speed)
            w, w_o = law.y[0][-1], w_o0 + a_o * law.t[-1]
            assert w < GEAR_1 * w_o and largest_rate(w, w_o, a_o, T_o)[0] < GEAR_1 * a_o
        end = law.t[-1] if t_s is None else t_s
    for seed in range(seeds):  # no admissible actuation runs ahead of the law's input
        r = random_phase(kmh, a, seed, min(end, 8.0))
        ts = r.t[r.t <= law.t[-1]]
        assert np.all(r.sol(ts)[0] <= law.sol(ts)[0] + 1e-6 * (1 + law.sol(ts)[0])), seed
        if r.t_events[0].size:  # never synchronises before the law
            assert t_s is not None and r.t_events[0][0] >= t_s - 1e-6, seed


@pytest.mark.parametrize("kmh, dtd, want", [SAMPLE[0], SAMPLE[2]])
def test_the_vertex_law_is_the_typed_in_models_earliest_phase(kmh, dtd, want):
    """On former no-verdict cells the vertex law's verdict is the typed-in linear programme's
    (feasible: same t_s and the witness certifies; not feasible: no synchronisation within
    n_max), and random admissible actuations never put the input ahead of it."""
    _judge(kmh, dtd, want, seeds=1)


@pytest.mark.full
@pytest.mark.parametrize("kmh, dtd, want", FULL_SAMPLE)
def test_the_vertex_law_on_more_cells(kmh, dtd, want):
    """The same on more cells, with more random actuations."""
    _judge(kmh, dtd, want, seeds=6)


@pytest.mark.full
@pytest.mark.parametrize("kmh, dtd, want", FULL_SAMPLE)
def test_the_former_no_verdict_cells_agree_with_the_oracle(kmh, dtd, want):
    """The oracle (optimal control, no knowledge of the theorems) finds a shift exactly where
    the vertex law says feasible, on cells whose t_s is within its 5 s inertia phase."""
    o = gearsym.check("dbt", "down", speed_kmh=kmh, dtd=dtd, method="ocp")
    assert o.feasible is want, (kmh, dtd, o.reason)


@pytest.mark.full
def test_a_simpson_cell_with_a_wait_at_the_speed_limit_certifies():
    """docs/topologies simpson 2:1 at 120 km/h, 4 % (no verdict before): the vertex law
    holds the input at n_max with both brakes slipping for about 15 s; the witness, whose
    on-coming torque follows the off-going one at 1.8 times its rate in the settle, replays
    within every tolerance of docs/certify.md."""
    arch = str(Path(__file__).resolve().parents[1] / "docs" / "topologies" / "simpson.toml")
    v = gearsym.check(arch, "2:1", speed_kmh=120.0, dtd=4.0, certify=True)
    assert v.feasible is True and "vertex law" in v.values["inertia_phase"]
    assert v.values["certified"], v.values["certification"].get("failed")


def test_the_vertex_law_is_the_linear_programmes_maximum_at_random_states():
    """At random states of dbt 2:1 inertia phases (input between gear-2 and gear-1 speed, a
    no-jerk output of random speed, acceleration and load) the largest admissible w_in' of
    gearsym's vertex law (SymPy's closed-form vertices) is the typed-in model's linear
    programme's, and so is the lowest where the output needs it held (-inf: a tie-up)."""
    from gearsym.numeric.types import Motor
    from gearsym.numeric.vertex_law import pick, vertex_law

    sh = setup("dbt", "down", 60.0, dtd_percent=50.0).shift
    law = vertex_law(sh)
    motor = Motor(T_max=T_max, P_max=P_max, w_max=w_max)
    rng = np.random.default_rng(7)
    rows = set()
    for _ in range(150):
        w_o = rng.uniform(20.0, 480.0)
        w = GEAR_2 * w_o + rng.uniform(0.0, 1.0) * (GEAR_1 - GEAR_2) * w_o
        a_o, T_o = rng.uniform(-20.0, 20.0), rng.uniform(-3000.0, 3000.0)
        ev = law.evaluate(motor, np.array([w]), np.array([w_o]), np.array([a_o]),
                          np.array([T_o]))
        want, _ = largest_rate(w, w_o, a_o, T_o)  # (asserts the programme is feasible)
        assert ev["any"][0]
        rows.add(int(ev["best"][0]))
        got = float(pick(ev, ev["best"], "dw_in")[0])
        assert got == pytest.approx(want, rel=1e-7, abs=1e-7), (w, w_o, a_o, T_o)
        assert ev["lowest"][0] == -np.inf and largest_rate(w, w_o, a_o, T_o, True)[0] is None
    assert {0, 1} <= rows  # both the open and the early on-coming vertex were the best
