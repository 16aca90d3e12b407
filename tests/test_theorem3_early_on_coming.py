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
downshift" is not proved, and gearsym must give no verdict there, in check and map alike.
"""

from __future__ import annotations

import numpy as np
from _dbt_model import GEAR_2, P_max, T_max, accels, load, speeds, torque_for, w_max
from scipy.integrate import solve_ivp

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
    reaches gear-1 speed; with B1 braking early it does. gearsym says no verdict, naming the
    premise, where it used to say "no no-jerk downshift"."""
    a = setup("dbt", "down", 63.28, dtd_percent=56.73).scenario.a
    assert phase(63.28, a, early=False)[0] is None
    t_s, T_ring = phase(63.28, a, early=True)
    assert t_s is not None and 0.5 < t_s < 5.0 and T_ring < -1.0  # the ring really brakes
    v = gearsym.check("dbt", "down", speed_kmh=63.28, dtd=56.73)
    assert v.feasible is None and v.values["premise_failed"] == "early_on_coming_slows_held_input"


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
    """The map's cells where the premise fails are check's no-verdict cells; the dct (the
    motor torque does not move the off-going torque) has no such cell."""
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
                held = v.values.get("premise_failed") == "early_on_coming_slows_held_input"
                assert held == (decode("binding", grid["binding"][i, j]) == "premise"
                                and v.theorem == "3" and arch == "dbt"), (arch, sp, d)
        if arch == "dbt":
            assert np.isnan(grid["feasible"][1, 1])
