"""Issue 8.2: an answer for every valid file. With no damping anywhere the inertia phase's
decay rate k is 0 and Theorem 3's sync condition is the quadratic f0 + f1 t + f2 t^2/2; the
derivation takes that limit (theorems.Sync), the generated NumPy and C evaluate it. Checked
against an independent numerical integration of the inertia phase on the direct model (mass,
damping and element matrices of the topology, not the C-form), and for continuity as the
damping goes to 0 (across the switch between the Lambert W form and the expansion)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_c_code import (  # noqa: F401 (harness is a fixture)
    FEASIBLE,
    MODULES,
    NOT_APPLICABLE,
    harness,
    request,
    run_harness,
)
from test_theorems_numeric import (
    MOTOR,
    VEH,
    constants,
    direct,
    integrate_inertia,
    shift_and_scenario,
    wheel_load,
)

from gearsym.generated import cform
from gearsym.numeric import adapters, theorem1, theorem2, theorem3
from gearsym.numeric import check as dispatch

KMH = 1 / 3.6
UNDAMPED = (("c_m", 0.0), ("c_o", 0.0))


def _closed_and_integrated(arch: str, a: float, overrides: tuple, kmh: float = 18.0):
    dm = direct(arch, "2:1", overrides)
    c = constants(arch, "2:1", overrides)
    v = kmh * KMH
    w_out0, a_out, T_o = dm.F * v / VEH.r_w, dm.F * a / VEH.r_w, wheel_load(v, a)
    state = {"w_in0": dm.r_A * w_out0, "w_out0": w_out0, "a_out": a_out, "T_m": VEH.T_max,
             "T_o": T_o}
    co = adapters.call(cform.sync_coefficients, c, state)
    t_closed = cform.sync_time(co["f0"], co["f1"], co["f2"], co["k"])
    sol = integrate_inertia(dm, w_out0, a_out, T_o, VEH.T_max, 60.0)
    t_int = float(sol.t_events[0][0]) if len(sol.t_events[0]) else math.nan
    return co, t_closed, t_int, sol, state, c


@pytest.mark.parametrize("arch", ["dct", "dbt"])
@pytest.mark.parametrize("a", [0.01, 0.3, 1.0, 1.6])
def test_undamped_sync_time_is_the_integrated_one(arch, a):
    co, t_closed, t_int, sol, state, c = _closed_and_integrated(arch, a, UNDAMPED)
    assert co["k"] == 0.0
    if math.isnan(t_int):
        assert math.isnan(t_closed)
        return
    assert t_closed == pytest.approx(t_int, rel=1e-8)
    for tt in np.linspace(0.0, t_int, 5):  # the closed-form w_in(t) at k = 0
        got = adapters.call(cform.sync_speed, c, state | {"t": tt})["w_in"]
        assert got == pytest.approx(sol.sol(tt)[0], rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_sync_time_is_continuous_as_damping_vanishes(arch):
    """Across k t from ~1e-10 to ~1 (both sides of the Lambert/expansion switch at 0.01),
    the generated sync time follows the integration, and tends to the undamped one."""
    t0 = _closed_and_integrated(arch, 1.0, UNDAMPED)[1]
    previous = None
    for c in np.logspace(-9, -1, 9):
        co, t_closed, t_int, *_ = _closed_and_integrated(arch, 1.0, (("c_m", c), ("c_o", c)))
        assert t_closed == pytest.approx(t_int, rel=1e-8), (c, co["k"] * t_int)
        if previous is not None:
            assert abs(t_closed - t0) >= abs(previous - t0) - 1e-12  # moves away from t0
        previous = t_closed
    small = _closed_and_integrated(arch, 1.0, (("c_m", 1e-9), ("c_o", 1e-9)))[1]
    assert small == pytest.approx(t0, rel=1e-6)


@pytest.mark.parametrize(("arch", "shift", "kmh", "a"),
                         [("dct", "down", 18, 1.0), ("dbt", "down", 18, 1.0),
                          ("dct", "up", 65, 1.0), ("dbt", "up", 65, 1.0),
                          ("dct-owc", "up", 65, 1.0), ("dbt-owc", "up", 65, 1.0),
                          ("dct", "down", 45, -1.2)])
def test_every_theorem_answers_without_damping(arch, shift, kmh, a):
    """The command of the issue, on every theorem: a verdict, never an internal error; and
    the verdict's figures are finite (the braking downshift at -1.2 m/s^2: it reaches the
    shift without damping, see the next test for -1.5)."""
    name = {"down": "2:1", "up": "1:2"}[shift]
    sh, sc = shift_and_scenario(arch, name, kmh, a, UNDAMPED)
    v = dispatch.check(sh, sc, MOTOR)
    assert v.feasible is not None, v.reason
    for key, value in v.values.items():
        if isinstance(value, float) and key != "motor_ramp_rate_Nm_s":  # inf: uncoupled
            assert math.isfinite(value), (key, value)


def test_undamped_braking_downshift_at_the_motor_limit():
    """dct 2:1 at 45 km/h, -1.5 m/s^2: with the default damping the motor brakes at 449.3 of
    its 450 N m in gear 2 before the shift; without it the drag no longer helps and the
    motor must brake harder, over its limit (454.5 N m), so the braking shift is not
    reached: not feasible, and the figures of the phases it never reached are nan. The
    gear-2 torque from the direct model (the topology's matrices, gear 2 locked), not
    gearsym's C-form."""
    v = 45 * KMH
    for overrides, over in ((UNDAMPED, True), ((), False)):
        dm = direct("dct", "2:1", overrides)
        w_out = dm.F * v / VEH.r_w
        T_m, _ = dm.stuck(0, w_out, dm.F * -1.5 / VEH.r_w, wheel_load(v, -1.5))
        w = dm.r_A * w_out
        avail = min(VEH.T_max, VEH.P_max / w)
        assert (abs(T_m) > avail) is over, (overrides, T_m, avail)
        sh, sc = shift_and_scenario("dct", "2:1", 45, -1.5, overrides)
        got = dispatch.check(sh, sc, MOTOR)
        assert got.feasible is (not over), got.reason
        assert got.values["motor_torque_Nm"] == pytest.approx(T_m, rel=1e-9)
        assert math.isnan(got.values["sync_time_s"]) is over


def test_undamped_theorem3_in_c_matches_python(harness):  # noqa: F811
    """gearsym_<arch>_theorem3 at k = 0 (template arch.c.j2): the quadratic root."""
    mod = MODULES["dct"]
    params = dict(mod.PARAMETERS) | dict(UNDAMPED)
    sh = adapters.shift_of(mod, "down", params)
    index = list(mod.SHIFTS).index(sh.name)
    reqs, want = [], []
    for a in (0.3, 0.8, 1.0):
        sc = adapters.scenario(sh, VEH, MOTOR, 18 * KMH, accel=a)
        b = theorem3.theorem3_batch(sh, MOTOR, sc.w_out0, sc.a_out, sc.T_o)
        reqs.append(request("3", "dct", index, params, MOTOR, sc.w_out0, sc.a_out, sc.T_o))
        want.append(float(b["t_s"]))
    for (rc, t_s), t_py in zip(run_harness(harness, reqs), want):
        assert rc in (FEASIBLE, NOT_APPLICABLE)
        assert t_s == pytest.approx(t_py, rel=1e-9)


def test_theorem1_and_2_figures_without_damping():
    """Theorem 1's end-of-torque-phase power and Theorem 2's model have no division by the
    damping: their batch values are finite at c = 0 and continuous from c > 0."""
    for arch, fn in (("dct-owc", "1"), ("dct", "2")):
        out = []
        for c in (0.0, 1e-9):
            sh, sc = shift_and_scenario(arch, "1:2", 65, 1.0, (("c_m", c), ("c_o", c)))
            if fn == "1":
                out.append(theorem1.theorem1_batch(sh, MOTOR, sc.w_out0, sc.a_out, sc.T_o,
                                                   0.2)["P_m"])
            else:
                m = theorem2.theorem2_model(sh, sc, MOTOR, VEH.dTdt_max)
                out.append(theorem2.theorem2_search(m, 0.2)[0])
        assert math.isfinite(out[0]) and out[0] == pytest.approx(out[1], rel=1e-6)
