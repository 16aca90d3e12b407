"""Theorem 1: an upshift off a one-way element; the motor power at the end of the torque phase
(Eq:Pttr and its planetary adaptation)."""

from __future__ import annotations

from ..generated import cform
from .adapters import call, conditions, failed_conditions, no_verdict
from .types import Motor, Scenario, Shift, Verdict


def theorem1_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o, t_tr) -> dict:
    """Theorem 1 over arrays of scenarios: the end of the torque phase at gear-A speed.

    Returns arrays ``feasible`` (power and speed within the motor limits), ``P_m`` and
    ``P_limit`` (W), ``T_m`` (N m) and ``w_in`` (rad/s), and ``applies``, the per-shift
    premises :func:`theorem1` decides with (the one-way element freewheels as the input slows
    below gear-A speed, k_A > 0; power_peaks_at_release): where it is False, ``check`` gives
    no verdict whatever ``feasible`` says.
    """
    w_out = w_out0 + a_out * t_tr
    end = call(cform.theorem1, sh.consts, {"w_out": w_out, "dw_out": a_out, "T_o": T_o})
    w_in = sh.consts["r_A"] * w_out
    avail = motor.T_avail(w_in)
    feasible = (end["T_m"] <= avail) & (w_in <= motor.w_max)
    applies = sh.consts["k_A"] > 0 and not failed_conditions(conditions(sh),
                                                             ("power_peaks_at_release",))
    return {"feasible": feasible, "P_m": end["P_m"], "P_limit": w_in * avail, "T_m": end["T_m"],
            "w_in": w_in, "applies": applies}


def theorem1(sh: Shift, sc: Scenario, motor: Motor, t_tr: float) -> Verdict:
    """Theorem 1: P_m(t_tr) <= the motor limit (Eq:Pttr, planetary adaptation)."""
    v = Verdict(sh.arch, sh.name, None, "1", "")
    cond = conditions(sh)
    v.conditions = cond
    b = theorem1_batch(sh, motor, sc.w_out0, sc.a_out, sc.T_o, t_tr)
    end, w_in, limit = {"P_m": b["P_m"], "T_m": b["T_m"]}, b["w_in"], b["P_limit"]
    v.values = {"required_power_W": end["P_m"], "power_limit_W": limit,
                "required_torque_Nm": end["T_m"], "motor_speed_rad_s": w_in}
    if not b["applies"]:
        if sh.consts["k_A"] <= 0:
            return _orientation(v, sh)
        return no_verdict(v, failed_conditions(cond, ("power_peaks_at_release",)))
    over_speed = w_in > motor.w_max
    v.feasible = bool(b["feasible"])
    if over_speed:
        v.reason = (f"the motor would exceed its speed limit ({w_in:.1f} > "
                    f"{motor.w_max:.1f} rad/s) at the end of the torque phase.")
    elif v.feasible:
        v.reason = (f"the off-going element is one-way, so the torque phase runs at gear-"
                    f"{sh.name.split(':')[0]} speed; it needs {end['P_m'] / 1e3:.1f} kW at "
                    f"its end, within the motor's {limit / 1e3:.1f} kW.")
    else:
        v.reason = (f"the off-going element is one-way, so the torque phase runs at gear-"
                    f"{sh.name.split(':')[0]} speed; it needs {end['P_m'] / 1e3:.1f} kW at "
                    f"its end, above the motor's {limit / 1e3:.1f} kW: jerk is unavoidable.")
    return v


def _orientation(v: Verdict, sh: Shift) -> Verdict:
    v.feasible = None
    v.reason = (f"no verdict: the one-way element {sh.off} does not freewheel when the input "
                "slows below gear-A speed (slip gain k_A <= 0), so Theorem 1's torque phase "
                "does not apply.")
    return v
