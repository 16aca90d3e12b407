"""Theorem 3 on coupled models: the closed form's premise that the off-going friction element
only brakes (docs/theorems.md, item 5). The vectorised flag, which takes the minimum of
A + B t + C exp(-k t) analytically, against dense sampling of the generated functions."""

from __future__ import annotations

import numpy as np
import pytest

from gearsym.generated import cform
from gearsym.numeric import adapters, theorem3
from gearsym.numeric.setup import setup


def around_scenario_2(arch: str, seed: int, n: int, lows: tuple[float, float, float],
                      highs: tuple[float, float, float]):
    """The shift and motor of the paper's scenario 2 on ``arch`` and n random scenarios
    around it: output speed, acceleration and load scaled by factors in [lows, highs]."""
    s = setup(arch, "down", 18.0, accel=1.0)
    rng = np.random.default_rng(seed)
    w_out0, a_out, T_o = (x * rng.uniform(lo, hi, n) for x, lo, hi in zip(
        (s.scenario.w_out0, s.scenario.a_out, s.scenario.T_o), lows, highs))
    return s.shift, s.motor, w_out0, a_out, T_o


@pytest.mark.parametrize("arch", ["dct", "dbt", "dbt-owc"])
def test_admissible_flag_matches_dense_sampling(arch):
    sh, motor, w_out0, a_out, T_o = around_scenario_2(arch, 7, 300, (0.5, 0.05, 0.3),
                                                        (1.5, 1.5, 1.2))
    b = theorem3.theorem3_batch(sh, motor, w_out0, a_out, T_o)
    sign = np.sign(sh.consts["k_A"])
    checked = 0
    for i in np.flatnonzero(np.isfinite(b["t_s"])):
        state = {"w_in0": sh.consts["r_A"] * w_out0[i], "w_out0": w_out0[i],
                 "a_out": a_out[i], "T_m": motor.T_max, "T_o": T_o[i]}
        t = np.linspace(0.0, b["t_s"][i], 2001)
        w_in = adapters.call(cform.sync_speed, sh.consts, state, {"t": t})["w_in"]
        T_A = adapters.call(cform.open_B, sh.consts, {"w_in": w_in, "w_out": w_out0[i]
                                                    + a_out[i] * t, "dw_out": a_out[i],
                                                    "T_m": motor.T_max, "T_o": T_o[i]})["T_A"]
        low = float(np.min(sign * T_A))
        if abs(low) < 1e-6 * (1 + np.max(np.abs(T_A))):
            continue  # on the boundary: either answer
        assert bool(b["admissible"][i]) == (low >= 0), (i, low)
        checked += 1
    assert checked > 50
    if arch == "dct":  # uncoupled: T_max is always admissible
        assert np.all(b["admissible"])


def test_dbt_scenario_2_is_not_admissible_at_T_max():
    s = setup("dbt", "down", 18.0, accel=1.0)
    b = theorem3.theorem3_batch(s.shift, s.motor, s.scenario.w_out0, s.scenario.a_out,
                              s.scenario.T_o)
    assert not bool(b["admissible"])
    v = theorem3.theorem3(s.shift, s.scenario, s.motor)
    assert v.feasible is True
    assert v.values["motor_torque_limited_to_Nm"] < s.motor.T_max
    assert v.values["sync_time_s"] > v.values["sync_time_closed_form_s"]


@pytest.mark.parametrize("arch", ["dbt", "dbt-owc"])
def test_held_torque_batch_matches_solve_ivp(arch):
    """The held-torque inertia phase integrated for many points at once
    (theorem3.held_torque_batch: Dormand-Prince, a step per point, the crossing on the
    Hermite interpolant) against SciPy's solve_ivp point by point (held_torque_sync), on
    random scenarios where T_max would make the off-going element drive, including some
    that never synchronise and some where the motor's power limit binds."""
    n = 40
    sh, motor, w_out0, a_out, T_o = around_scenario_2(arch, 20261214, n, (0.3, 0.05, 0.3),
                                                        (4.0, 3.0, 2.0))
    t_s, T_start = theorem3.held_torque_batch(sh, motor, w_out0, a_out, T_o)
    for i in range(n):
        t_ref, T_ref = theorem3.held_torque_sync(sh, motor, w_out0[i], a_out[i], T_o[i])
        assert T_start[i] == pytest.approx(T_ref, rel=1e-14)
        if t_ref is None:
            assert np.isnan(t_s[i]), i
        else:
            assert t_s[i] == pytest.approx(t_ref, rel=1e-6), i
    assert 0 < np.sum(np.isnan(t_s)) < n  # both kinds are exercised
