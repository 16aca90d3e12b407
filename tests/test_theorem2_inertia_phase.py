"""Theorem 2 once took the inertia phase as instantaneous (check.shift_end): does gear B still
carry the demand at the end of a real one? (issue 16 item 2; docs/certify.md, class 2.)

The reference is the typed-in four-body dbt (tests/_dbt_model.py). In the 1:2 inertia phase the
ring brake B1 (off-going) is released and the sun brake B2 (on-coming) slips forwards, so its
torque is <= 0 (Eq:T1) and follows from the output equation given the motor torque. Starting
at gear-1 speed when Theorem 2's transfer ends, two shortest inertia phases are integrated by
scipy until the motor reaches gear-2 speed:

- with the motor torque at -T_avail(w) from the first instant (a lower bound on any inertia
  phase: w_m' rises with T_m);
- with the on-coming brake's torque within dTdt_max, so the motor torque moves at most at
  dTdt_max / |dT_B2/dT_m|, down from the motor torque the transfer ends with and back to
  gear 2's at the lock-up (the brake's torque continuous through both), the fastest such
  profile (down, then up, at the rate limit).

The transfer ends with the ring brake at 0 and the motor at its limit min(T_max, P_max / w)
(its speed-phase ramp, the ring torque falling at dTdt_max from gear 1's, is past the limit
by then): that torque, worked out here from the output equation, is where the phase starts.

At the end of each, gear 2's margin T_avail - T_m (the rigid gear on Definition 1).
"""

from __future__ import annotations

import math

import pytest
from _dbt_model import GEAR_1, GEAR_2, P_max, T_max, accels, load, rigid_motor_torque, torque_for
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import gearsym
from gearsym.numeric.setup import setup

CELL = (48.24, 68.33)  # dbt 1:2, km/h and %


def _avail(w: float) -> float:
    return min(T_max, P_max / w)


def transfer_end_torque(s, v_kmh: float, t_end: float) -> float:
    """The dbt's motor torque (the shift set up as ``s``) when Theorem 2's transfer ends at
    t_end (the ring brake at 0, the motor at gear-1 speed, Delta_S ~ 0): its limit, or its
    speed-phase ramp where that is lower (the torque that moves the ring's, on the output
    equation with the sun open, from gear 1's towards 0 at dTdt_max)."""
    w_o0, a_o, T_o = load(v_kmh, s.scenario.a)
    w_o = w_o0 + a_o * t_end
    w = GEAR_1 * w_o

    def ring(w_m, w_out, T_m):
        return torque_for(w_m, w_out, a_o, T_o, {"T_m": T_m, "T_sun": 0.0}, "T_ring")

    T_ring0 = ring(GEAR_1 * w_o0, w_o0, rigid_motor_torque(w_o0, a_o, T_o, GEAR_1, "T_ring"))
    target = T_ring0 - math.copysign(s.vehicle.dTdt_max * t_end, T_ring0)
    r0, r1 = ring(w, w_o, 0.0), ring(w, w_o, 1.0)
    return min(_avail(w), (target - r0) / (r1 - r0))


def inertia_phases(v_kmh: float, dtd: float | None = None, arch: str = "dbt",
                   accel: float | None = None, from_gear_2: bool = False) -> dict:
    """The two inertia phases after Theorem 2's transfer (dbt) or Theorem 1's torque phase
    (dbt-owc: the same bodies, the ring brake one-way; from t_tr). The rate-limited one
    starts from the transfer's end torque (Theorem 2; ``from_gear_2``: from gear 2's torque,
    as gearsym once took it) or from gear 2's (Theorem 1: its own start is in
    tests/test_theorem1_inertia_phase.py)."""
    kw = {"dtd": dtd} if accel is None else {"accel": accel}
    s = setup(arch, "up", v_kmh, **({"dtd_percent": dtd} if accel is None else kw))
    v = gearsym.check(arch, "up", speed_kmh=v_kmh, **kw)
    t0 = (v.values["transfer_start_s"] + v.values.get("transfer_duration_s", 0.0)
          if v.theorem == "2" else 0.2)
    w_o0, a_o, T_o = load(v_kmh, s.scenario.a)

    def w_o(t):
        return w_o0 + a_o * t

    def sun(w, t, T_m):
        return torque_for(w, w_o(t), a_o, T_o, {"T_m": T_m}, "T_sun")

    def run(T_m_of, stop):
        def rhs(t, y):
            T = T_m_of(t, y[0])
            return [accels(y[0], w_o(t), T, 0.0, sun(y[0], t, T), T_o)[0]]
        stop.terminal = True
        sol = solve_ivp(rhs, (t0, t0 + 2.0), [GEAR_1 * w_o(t0)], events=[stop], rtol=1e-10,
                        atol=1e-9, max_step=1e-3)
        return sol

    def gear_2(t):
        return rigid_motor_torque(w_o(t), a_o, T_o, GEAR_2, "T_sun")

    def margin(t):
        return _avail(GEAR_2 * w_o(t)) - gear_2(t)

    def synced(t, y):
        return y[0] - GEAR_2 * w_o(t)
    bound = run(lambda t, w: -_avail(w), synced)
    t_bound = float(bound.t_events[0][0])
    assert all(sun(w, t, -_avail(w)) <= 1e-9 for t, w in zip(bound.t, bound.y[0]))

    w1 = GEAR_1 * w_o(t0)
    rate = s.vehicle.dTdt_max / abs(sun(w1, t0, 1.0) - sun(w1, t0, 0.0))
    T0 = (transfer_end_torque(s, v_kmh, t0) if v.theorem == "2" and not from_gear_2
          else gear_2(t0))

    def profile(ts):
        def T_m(t, w):
            down = T0 - rate * (min(t, ts) - t0)
            T = down if t <= ts else max(down, -_avail(w)) + rate * (t - ts)
            return max(T, -_avail(w))

        def back(t, y):  # the torque is back at gear 2's: the lock-up
            return T_m(t, y[0]) - gear_2(t) if t > ts else -1.0
        back.direction = 1
        sol = run(T_m, back)
        return sol.y[0, -1] - GEAR_2 * w_o(sol.t[-1]), float(sol.t[-1])

    ts = brentq(lambda x: profile(x)[0], t0 + 1e-4, t0 + 0.5, xtol=1e-8)
    t_rate = profile(ts)[1]
    return {"t0": t0, "feasible": v.feasible, "margin_transfer_end": margin(t0),
            "t_bound": t_bound, "margin_bound": margin(t_bound), "t_rate": t_rate,
            "margin_rate": margin(t_rate), "T_m_end": T0, "T_gear_2_end": gear_2(t0)}


def test_the_shortest_inertia_phases_of_the_dbt_cell():
    """The numbers docs/certify.md reports: gear 2 has 0.14 N m to spare when the transfer
    ends (15 ms); it still carries at the end of the unbounded-rate lower bound (85 ms), and
    no longer at the end of the rate-limited fastest phase (about 0.12 s)."""
    r = inertia_phases(*CELL)
    assert 0 < r["margin_transfer_end"] < 0.2
    assert r["t_bound"] - r["t0"] > 0.05 and r["margin_bound"] > 0
    assert r["t_rate"] > r["t_bound"] and r["margin_rate"] < 0


def test_theorem2_judges_gear_b_after_the_rate_limited_inertia_phase():
    """check and map judge gear 2 at the end of the rate-limited phase the typed-in dbt
    integrates from the motor torque the transfer ends with (power-limited at gear-1 speed,
    about 3 N m below gear 2's torque: the phase from gear 2's torque is 3 ms longer, beyond
    the tolerance): its duration, and the cell then infeasible."""
    r = inertia_phases(*CELL)
    old = inertia_phases(*CELL, from_gear_2=True)
    assert r["T_m_end"] == pytest.approx(P_max / (GEAR_1 * load(CELL[0], 0.0)[0]), rel=0.01)
    assert r["T_gear_2_end"] - r["T_m_end"] > 1.0
    assert old["t_rate"] - r["t_rate"] > 5e-3 * (r["t_rate"] - r["t0"])
    v = gearsym.check("dbt", "up", speed_kmh=CELL[0], dtd=CELL[1])
    assert v.values["inertia_duration_s"] == pytest.approx(r["t_rate"] - r["t0"], rel=1e-3)
    assert v.feasible is False
    m = gearsym.map("dbt", "up", speed_kmh=[CELL[0]], dtd=[CELL[1]], boundary=False)
    assert float(m["feasible"][0, 0]) == 0.0


def test_theorem1_on_the_dbt_owc_is_not_changed_by_the_inertia_phase():
    """Theorem 1 (dbt-owc 1:2) judges gear 2 after its own inertia phase (from the torque
    phase's end torque: tests/test_theorem1_inertia_phase.py); at 25 km/h and 1.2 m/s^2,
    just inside Theorem 1's own power boundary, gear 2 keeps about 10 N m after the
    rate-limited inertia phase of the typed-in model: Theorem 1's power criterion binds
    first, so its verdict stands."""
    r = inertia_phases(25.0, arch="dbt-owc", accel=1.2)
    assert r["feasible"] is True
    assert r["t_rate"] > r["t_bound"] > r["t0"] and r["margin_rate"] > 5.0


def test_theorem2_inertia_phase_from_a_transfer_ending_above_gear_2s_torque():
    """dbt 1:2 at 25 km/h, 1 m/s^2: the transfer ends 5.7 ms into the shift with the
    motor still on its speed-phase ramp (446 N m, below T_max), some 73 N m above gear 2's
    torque; the on-coming brake follows the motor, so the phase must first bring it down
    within dTdt_max and is 3 ms longer than one from gear 2's torque (the optimistic start
    gearsym once took). check's duration is the typed-in dbt's from the hand-worked end
    torque."""
    r = inertia_phases(25.0, accel=1.0)
    old = inertia_phases(25.0, accel=1.0, from_gear_2=True)
    assert r["T_m_end"] < T_max and r["T_m_end"] - r["T_gear_2_end"] > 50.0
    assert r["t_rate"] - old["t_rate"] > 2e-3
    v = gearsym.check("dbt", "up", speed_kmh=25.0, accel=1.0)
    assert v.values["inertia_duration_s"] == pytest.approx(r["t_rate"] - r["t0"], rel=1e-3)
