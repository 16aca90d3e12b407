"""The braking downshift of the paper's scenario 3 (``"regen"``)."""

from __future__ import annotations

from ..generated import cform
from .adapters import call
from .types import Motor, Scenario, Shift, Verdict


def regen(sh: Shift, sc: Scenario, motor: Motor) -> Verdict:
    """Scenario 3: with the motor braking, a one-way element cannot carry the negative
    torque; friction elements are not limited (section 3.2, Table 4)."""
    v = Verdict(sh.arch, sh.name, None, "regen", "")
    end = call(cform.stuck_B, sh.consts, {"w_out": sc.w_out0, "dw_out": sc.a_out,
                                          "T_o": sc.T_o})
    v.values = {"off_going_torque_Nm": sc.T_A0, "on_coming_torque_Nm": end["T_B"],
                "motor_torque_Nm": sc.T_m0}
    bad = [(sh.off, sc.T_A0) if sh.off_kind.startswith("one-way") and sc.T_A0 < 0 else None,
           (sh.on, end["T_B"]) if sh.on_kind.startswith("one-way") and end["T_B"] < 0
           else None]
    bad = [b for b in bad if b]
    if bad:
        v.feasible = False
        v.reason = (f"the motor brakes, so {bad[0][0]} would have to carry "
                    f"{bad[0][1]:.1f} N m; a one-way element carries no negative torque: "
                    "no no-jerk shift is possible.")
    else:
        v.feasible = True
        v.reason = ("the motor brakes and every element that carries torque is a friction "
                    "element; motor and clutch limits do not restrict this shift "
                    "(paper, scenario 3).")
    return v
