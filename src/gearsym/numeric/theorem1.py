"""Theorem 1: an upshift off a one-way element; the motor power at the end of the torque phase
(Eq:Pttr and its planetary adaptation), then gear B at the end of the fastest inertia phase
within dTdt_max (:mod:`.inertia_b`; docs/theorem1.md)."""

from __future__ import annotations

import numpy as np

from ..generated import cform
from .adapters import call, conditions, failed_conditions, no_verdict
from .gear_b import gear_B_batch
from .inertia_b import INERTIA_PREMISE, inertia_after, no_phase_reason
from .theorem2_batch import Batch
from .types import DEFAULT_DTDT_MAX, Motor, Scenario, Shift, Verdict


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


def theorem1_inertia(sh: Shift, motor: Motor, dTdt_max: float, w_out0, a_out, T_o, t_tr,
                     T_m) -> np.ndarray:
    """The inertia phase after Theorem 1's torque phase, over arrays of scenarios: duration
    (s) of the fastest one within dTdt_max (:func:`.inertia_b.rate_limited_inertia`) from
    gear-A speed at t_tr and the torque phase's end motor torque ``T_m``; nan where none is
    found. The one-way element freewheels (Eq:torqueOWC): the motor torque falls below T_m
    at once, so the input falls below gear-A speed (where a lower motor torque slows it;
    elsewhere the phase does not reach gear-B speed and none is found)."""
    w_out0, a_out, T_o, T_m = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, float))
                                                    for x in (w_out0, a_out, T_o, T_m)))
    b = Batch(sh, motor, dTdt_max, w_out0, a_out, T_o, T_m)
    idx = np.arange(w_out0.size)
    return inertia_after(b, idx, T_o, np.full(w_out0.shape, float(t_tr)), T_m)


def carries_after_inertia(sh: Shift, motor: Motor, dTdt_max: float, w_out0, a_out, T_o,
                          t_tr) -> np.ndarray:
    """Where gear B carries the demand (:func:`.gear_b.gear_B_batch`) at the end of
    :func:`theorem1_inertia` after the torque phase, over arrays of scenarios (False where
    no phase is found): the part of check's Theorem 1 verdict that is not a closed form in
    the acceleration."""
    T_m = theorem1_batch(sh, motor, w_out0, a_out, T_o, t_tr)["T_m"]
    d = theorem1_inertia(sh, motor, dTdt_max, w_out0, a_out, T_o, t_tr, T_m)
    found = np.isfinite(d)
    g = gear_B_batch(sh, motor, w_out0, a_out, T_o, t_tr + np.where(found, d, 0.0))
    return found & g["carries"]


def theorem1(sh: Shift, sc: Scenario, motor: Motor, t_tr: float,
             dTdt_max: float = DEFAULT_DTDT_MAX) -> Verdict:
    """Theorem 1: P_m(t_tr) <= the motor limit (Eq:Pttr, planetary adaptation); where it
    holds, the inertia phase after it (:func:`theorem1_inertia`), its duration in the
    verdict (check judges gear B at its end), no verdict where none is found."""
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
        d = float(theorem1_inertia(sh, motor, dTdt_max, sc.w_out0, sc.a_out, sc.T_o, t_tr,
                                   end["T_m"])[0])
        v.values["inertia_duration_s"] = d if np.isfinite(d) else None
        if not np.isfinite(d):
            v.feasible = None
            v.values["premise_failed"] = INERTIA_PREMISE
            v.reason = no_phase_reason(v.reason)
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
