"""Which theorem decides a shift in a scenario, and the verdict: the one dispatch that
``gearsym check``, ``trajectory`` and the figures share."""

from __future__ import annotations

from ..units import KMH
from .regen import regen
from .theorem1 import theorem1
from .theorem2 import theorem2
from .theorem3 import theorem3
from .types import DEFAULT_DTDT_MAX, DEFAULT_TRANSFER_TIME, Motor, Scenario, Shift, Verdict


def theorem_for(sh: Shift, sc: Scenario) -> str:
    """The theorem that decides ``sh`` in ``sc``: ``"regen"`` when the motor brakes, else 1
    (upshift off a one-way element), 2 (upshift off a friction element) or 3 (downshift)."""
    if sc.T_m0 < 0:
        return "regen"
    if sh.upshift:
        return "1" if sh.off_one_way else "2"
    return "3"


def check(sh: Shift, sc: Scenario, motor: Motor, t_tr: float = DEFAULT_TRANSFER_TIME,
          dTdt_max: float = DEFAULT_DTDT_MAX, max_sync_time: float | None = None) -> Verdict:
    """Pick the theorem that decides this shift in this scenario, and apply it."""
    which = theorem_for(sh, sc)
    if which == "regen":
        v = regen(sh, sc, motor)
    elif which == "1":
        v = theorem1(sh, sc, motor, t_tr)
    elif which == "2":
        v = theorem2(sh, sc, motor, t_tr, dTdt_max)
    else:
        v = theorem3(sh, sc, motor, max_sync_time)
    w_in0 = sh.consts["r_A"] * sc.w_out0
    v.values = {**v.values, "scenario": {
        "speed_kmh": sc.v0 / KMH, "accel_mps2": sc.a, "dtd_percent": 100 * sc.dtd,
        "wheel_load_Nm": sc.T_o, "road_load_Nm": sc.T_v, "motor_speed_rad_s": w_in0,
        "motor_torque_Nm": sc.T_m0, "motor_torque_available_Nm": motor.T_avail(w_in0)}}
    if w_in0 > motor.w_max:
        v.feasible = False
        v.reason = (f"the motor would already exceed its speed limit in gear "
                    f"{sh.name.split(':')[0]} ({w_in0:.1f} > {motor.w_max:.1f} rad/s).")
    elif abs(sc.dtd) > 1 + 1e-9:  # the limit binds braking as it binds driving
        v.feasible = False
        v.reason = (f"the scenario needs {100 * abs(sc.dtd):.0f} % of the motor torque "
                    f"available ({sc.T_m0:.1f} N m against {motor.T_avail(w_in0):.1f} N m) "
                    f"{'to brake ' if sc.T_m0 < 0 else ''}before the shift starts.")
    return v
