"""The braking downshift of the paper's scenario 3 (``"regen"``)."""

from __future__ import annotations

from ..generated import cform
from .adapters import call
from .types import Motor, Scenario, Shift, Verdict


def regen(sh: Shift, sc: Scenario, motor: Motor) -> Verdict:
    """Scenario 3: with the motor braking, a one-way element cannot carry the negative
    torque; friction elements are not limited (section 3.2, Table 4). The motor's torque and
    power limits bind braking as they bind driving, |T_m| <= min(T_max, P_max/w): in gear A
    at the start and in gear B at the speed where the shift starts (the two states the shift
    connects; the output only slows down during it, so gear B's check is conservative)."""
    v = Verdict(sh.arch, sh.name, None, "regen", "")
    end = call(cform.stuck_B, sh.consts, {"w_out": sc.w_out0, "dw_out": sc.a_out,
                                          "T_o": sc.T_o})
    gears = sh.name.split(":")
    states = []
    for gear, ratio, T_m in ((gears[0], sh.consts["r_A"], sc.T_m0),
                             (gears[1], sh.consts["r_B"], end["T_m"])):
        w = ratio * sc.w_out0
        states.append((gear, w, T_m, motor.T_avail(w)))
    v.values = {"off_going_torque_Nm": sc.T_A0, "on_coming_torque_Nm": end["T_B"],
                "motor_torque_Nm": sc.T_m0,
                "motor_limits": [{"gear": g, "motor_speed_rad_s": w,
                                  "motor_torque_required_Nm": T_m,
                                  "motor_torque_available_Nm": avail,
                                  "motor_power_required_W": abs(T_m) * w,
                                  "motor_power_available_W": avail * w}
                                 for g, w, T_m, avail in states]}
    bad = [(sh.off, sc.T_A0) if sh.off_kind.startswith("one-way") and sc.T_A0 < 0 else None,
           (sh.on, end["T_B"]) if sh.on_kind.startswith("one-way") and end["T_B"] < 0
           else None]
    bad = [b for b in bad if b]
    over_speed = [(g, w) for g, w, _, _ in states if w > motor.w_max]
    over_torque = [(g, T_m, avail) for g, _, T_m, avail in states if abs(T_m) > avail * (1 + 1e-9)]
    if bad:
        v.feasible = False
        v.reason = (f"the motor brakes, so {bad[0][0]} would have to carry "
                    f"{bad[0][1]:.1f} N m; a one-way element carries no negative torque: "
                    "no no-jerk shift is possible.")
    elif over_speed:
        g, w = over_speed[0]
        v.feasible = False
        v.reason = (f"in gear {g} the motor would exceed its speed limit ({w:.1f} > "
                    f"{motor.w_max:.1f} rad/s).")
    elif over_torque:
        g, T_m, avail = over_torque[0]
        v.feasible = False
        v.reason = (f"the motor brakes with {T_m:.1f} N m in gear {g}, beyond the "
                    f"{avail:.1f} N m its torque and power limits allow at that speed: "
                    "no no-jerk shift is possible.")
    else:
        v.feasible = True
        v.reason = (f"the motor brakes within its limits in gears {gears[0]} and {gears[1]} "
                    f"({abs(states[0][2]):.1f} of {states[0][3]:.1f} N m, "
                    f"{abs(states[1][2]):.1f} of {states[1][3]:.1f} N m) and every element "
                    "that carries torque is a friction element (paper, scenario 3).")
    return v
