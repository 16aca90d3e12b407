"""Issue 8.3: braking shifts obey the motor. The motor limit |T_m| <= min(T_max, P_max/w)
binds in every quadrant; checked against the dct's motor torque computed by hand.

The dct in gear i (ratio r = i): the input shaft carries the motor (I_m, c_m), the clutch
passes its torque T_c to a massless gear that meshes with the output, T_c r on the output
(I_out, c_o) against the load T_o/F. With w = r w_out and a = w_out':
    T_m = r I_m a + r c_m w_out + (I_out a + c_o w_out + T_o/F) / r.
"""

from __future__ import annotations

import pytest
from test_theorems_numeric import MOTOR, VEH, shift_and_scenario

from gearsym.generated import vehicle as vehicle_load
from gearsym.numeric import check as dispatch
from gearsym.numeric.vehicle import load_vehicle

KMH = 1 / 3.6
UPSHIFT_END = 0.25 + 0.2  # s: a braking upshift's inertia phase and torque phase (t_tr)
DCT = {"I_m": 0.3, "I_out": 0.05, "c_m": 0.02, "c_o": 0.04, "i1": 12.0, "i2": 6.0}


def hand_motor_torque(r: float, kmh: float, accel: float, load_kmh: float | None = None
                      ) -> float:
    """At speed ``kmh`` with the wheel load of ``load_kmh`` (default ``kmh``): Definition 1
    holds the load of the shift's start through the shift."""
    veh = load_vehicle(None)
    v = kmh * KMH
    F = 1.0  # the dct file has no final drive: output shaft = wheel
    w_out, a = F * v / veh.r_w, F * accel / veh.r_w
    T_o = vehicle_load.output_torque(veh.m, veh.r_w, veh.A_f, veh.C_d, veh.C_r, veh.rho,
                                     veh.g, veh.alpha, (load_kmh or kmh) * KMH, accel)["T_o"]
    p = DCT
    return r * p["I_m"] * a + r * p["c_m"] * w_out + (p["I_out"] * a + p["c_o"] * w_out
                                                        + T_o / F) / r


def hand_limit(r: float, kmh: float) -> float:
    w = r * kmh * KMH / VEH.r_w
    return min(VEH.T_max, VEH.P_max / w)


def test_the_issue_scenario_is_not_feasible():
    sh, sc = shift_and_scenario("dct", "2:1", 45, -1.6)
    assert sh.consts["F"] == 1.0
    T_m = hand_motor_torque(DCT["i2"], 45, -1.6)
    assert sc.T_m0 == pytest.approx(T_m, rel=1e-9)
    assert abs(T_m) > hand_limit(DCT["i2"], 45)  # 482 N m against 450
    v = dispatch.check(sh, sc, MOTOR)
    assert v.feasible is False, v.reason
    assert v.values["scenario"]["motor_torque_available_Nm"] == pytest.approx(
        hand_limit(DCT["i2"], 45))


@pytest.mark.parametrize(("shift", "kmh"), [("2:1", 45.0), ("2:1", 70.0), ("1:2", 60.0)])
def test_braking_threshold_is_the_hand_computed_one(shift, kmh):
    """T_m is affine in the acceleration; the braking acceleration where |T_m| reaches the
    limit in gear A or gear B (whichever binds first) is where check's verdict flips."""
    gears = [int(g) for g in shift.split(":")]
    ratio = {1: DCT["i1"], 2: DCT["i2"]}
    upshift = ratio[gears[1]] < ratio[gears[0]]
    thresholds = []
    for g in gears:
        r = ratio[g]
        at, a = kmh, 0.0
        for _ in range(20 if upshift and g == gears[1] else 1):
            # an upshift's gear B at the shift's end (its inertia phase and torque phase,
            # 0.25 + 0.2 s): the end speed moves with a, so a fixed point (it contracts fast)
            if upshift and g == gears[1]:
                at = kmh + a / KMH * UPSHIFT_END
            T0, T1 = (hand_motor_torque(r, at, x, load_kmh=kmh) for x in (0.0, 1.0))
            a = (-hand_limit(r, at) - T0) / (T1 - T0)  # T_m(a) = -limit
        thresholds.append(a)
    a_star = max(thresholds)  # the first limit met when braking harder
    for a, feasible in ((a_star + 1e-3, True), (a_star - 1e-3, False)):
        sh, sc = shift_and_scenario("dct", shift, kmh, a)
        v = dispatch.check(sh, sc, MOTOR)
        assert v.theorem == "regen"
        assert v.feasible is feasible, (a, a_star, v.reason)
        for state, g in zip(v.values["motor_limits"], gears):
            at = kmh  # gear A at the start
            if g == gears[1] and upshift:  # an upshift's gear B at the shift's end
                at = kmh + a / KMH * UPSHIFT_END
            if g == gears[1] and ratio[g] > ratio[gears[0]]:
                # a downshift's gear B at the shift's end (issue 15.6): the vehicle has
                # slowed to the speed where the motor is at sync_speed in gear B
                assert v.values["sync_speed_rad_s"] == state["motor_speed_rad_s"]
                at = state["motor_speed_rad_s"] / ratio[g] * VEH.r_w / KMH
                assert at == pytest.approx(kmh + a / KMH * v.values["sync_time_s"], rel=1e-9)
            assert state["motor_torque_required_Nm"] == pytest.approx(
                hand_motor_torque(ratio[g], at, a, load_kmh=kmh), rel=1e-9)
            assert state["motor_torque_available_Nm"] == pytest.approx(
                hand_limit(ratio[g], at), rel=1e-12)


def test_driving_limit_still_binds():
    """The same limit on the driving side (the first quadrant), for symmetry."""
    r = DCT["i2"]
    T0, T1 = hand_motor_torque(r, 45, 0.0), hand_motor_torque(r, 45, 1.0)
    a_star = (hand_limit(r, 45) - T0) / (T1 - T0)
    sh, sc = shift_and_scenario("dct", "2:1", 45, a_star + 1e-3)
    v = dispatch.check(sh, sc, MOTOR)
    assert v.feasible is False and "before the shift starts" in v.reason
