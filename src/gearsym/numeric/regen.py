"""The braking downshift of the paper's scenario 3 (``"regen"``)."""

from __future__ import annotations

import numpy as np

from ..generated import cform
from .adapters import call
from .types import Motor, Scenario, Shift, Verdict


def regen_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o, T_m0, T_A0) -> dict:
    """Scenario 3's premises over arrays of scenarios (the one logic of ``check`` and the
    map): the torques the one-way elements carry, and the motor's torque, power and speed
    limits, which bind braking as they bind driving, |T_m| <= min(T_max, P_max/w): in gear A
    at the start and in gear B at the speed where the shift starts (the two states the shift
    connects; the output only slows down during it, so gear B's check is conservative).

    Returns ``T_B`` (on-coming torque at the end, N m), ``one_way`` (the least torque a
    one-way element carries, N m, inf if none), per gear ``A`` and ``B`` the dicts ``w``
    (motor speed, rad/s), ``T_m`` (required), ``avail`` (available), ``over_speed`` and
    ``over_torque``, and ``feasible``.
    """
    end = call(cform.stuck_B, sh.consts, {"w_out": w_out0, "dw_out": a_out, "T_o": T_o})
    one_way = np.full(np.shape(end["T_B"]), np.inf)
    if sh.off_kind.startswith("one-way"):
        one_way = np.minimum(one_way, T_A0)
    if sh.on_kind.startswith("one-way"):
        one_way = np.minimum(one_way, end["T_B"])
    out = {"T_B": end["T_B"], "one_way": one_way}
    ok = one_way >= 0
    for gear, ratio, T_m in (("A", sh.consts["r_A"], T_m0), ("B", sh.consts["r_B"], end["T_m"])):
        w = ratio * np.asarray(w_out0, dtype=float)
        avail = motor.T_avail(w)
        g = {"w": w, "T_m": T_m, "avail": avail, "over_speed": w > motor.w_max,
             "over_torque": np.abs(T_m) > avail * (1 + 1e-9)}
        ok = ok & ~g["over_speed"] & ~g["over_torque"]
        out[gear] = g
    out["feasible"] = ok
    return out


def regen(sh: Shift, sc: Scenario, motor: Motor) -> Verdict:
    """Scenario 3: with the motor braking, a one-way element cannot carry the negative
    torque; friction elements are not limited (section 3.2, Table 4), but the motor's limits
    bind (:func:`regen_batch`)."""
    v = Verdict(sh.arch, sh.name, None, "regen", "")
    b = regen_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, sc.T_m0, sc.T_A0)
    gears = sh.name.split(":")
    states = [(name, float(b[g]["w"]), float(b[g]["T_m"]), float(b[g]["avail"]),
               bool(b[g]["over_speed"]), bool(b[g]["over_torque"]))
              for name, g in zip(gears, ("A", "B"))]
    v.values = {"off_going_torque_Nm": sc.T_A0, "on_coming_torque_Nm": float(b["T_B"]),
                "motor_torque_Nm": sc.T_m0,
                "motor_limits": [{"gear": g, "motor_speed_rad_s": w,
                                  "motor_torque_required_Nm": T_m,
                                  "motor_torque_available_Nm": avail,
                                  "motor_power_required_W": abs(T_m) * w,
                                  "motor_power_available_W": avail * w}
                                 for g, w, T_m, avail, _, _ in states]}
    bad = [(sh.off, sc.T_A0) if sh.off_kind.startswith("one-way") and sc.T_A0 < 0 else None,
           (sh.on, float(b["T_B"])) if sh.on_kind.startswith("one-way") and b["T_B"] < 0
           else None]
    bad = [x for x in bad if x]
    over_speed = [(g, w) for g, w, _, _, fast, _ in states if fast]
    over_torque = [(g, T_m, avail) for g, _, T_m, avail, _, over in states if over]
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
