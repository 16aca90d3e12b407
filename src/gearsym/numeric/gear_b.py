"""Both gears carry the demand: the motor's torque, power and speed in gear B at the end of
the shift's construction (a premise every theorem needs, implicit in the paper).

The shift starts in gear A and ends in gear B with the output on the no-jerk trajectory of
Definition 1 (Eq:tpoutt): at the end t_e the motor must give what gear B stuck needs
(``cform.stuck_B``, the motor's own inertia and damping included) at the output speed
w_out(t_e) = w_out0 + a_out t_e, within min(T_max, P_max / w) and below n_max. Gear A at the
start is ``check``'s own pre-shift test (demand over 100 %, over speed), with
:func:`one_way_locks` (a gear whose other element, a one-way one, would lock).
"""

from __future__ import annotations

import numpy as np

from ..generated import cform
from .adapters import call
from .one_way_idle import turning
from .types import Motor, Shift

#: The tolerance of the motor-torque comparison (as check's demand over 100 %).
SLACK = 1e-9


def motor_in_gear(motor: Motor, w, T_m) -> dict:
    """The motor at speed ``w`` (rad/s) giving ``T_m`` (N m): ``avail`` (N m), ``over_speed``
    and ``over_torque`` (|T_m| beyond min(T_max, P_max / w)), and ``margin`` with its unit
    (rad/s where the speed binds, else N m; > 0 within the limits)."""
    w = np.asarray(w, dtype=float)
    T_m = np.asarray(T_m, dtype=float)
    avail = motor.T_avail(w)
    over_speed = w > motor.w_max
    over_torque = np.abs(T_m) > avail * (1 + SLACK)
    margin = np.where(over_speed, motor.w_max - w, avail - np.abs(T_m))
    return {"w": w, "T_m": T_m, "avail": avail, "over_speed": over_speed,
            "over_torque": over_torque, "margin": margin,
            "margin_unit": np.where(over_speed, "rad/s", "N m")}


def gear_B_batch(sh: Shift, motor: Motor, w_out0, a_out, T_o, t_end) -> dict:
    """Gear B at the end ``t_end`` (s) of the construction, over arrays of scenarios.

    Returns :func:`motor_in_gear`'s dict for gear B at w_out(t_end), with ``carries`` (the
    motor gives what gear B needs there) and ``w_out`` (the output speed then).
    """
    w_out = np.asarray(w_out0, dtype=float) + np.asarray(a_out, dtype=float) * t_end
    need = call(cform.stuck_B, sh.consts, {"w_out": w_out, "dw_out": a_out, "T_o": T_o})
    g = motor_in_gear(motor, sh.consts["r_B"] * w_out, need["T_m"])
    g["carries"] = ~g["over_speed"] & ~g["over_torque"]
    g["w_out"] = w_out
    return g


def never_carries(sh: Shift, motor: Motor, w_out0, a_out, T_o) -> np.ndarray:
    """Where gear B cannot carry the demand at any end of the shift: it fails at the start
    while the output speeds up (a_out >= 0) and gear B's motor torque is positive and does
    not fall with the output speed (its damping gain >= 0), so that the need only grows and
    min(T_max, P_max / w) only falls. The necessary half, for cells no theorem decides."""
    g = gear_B_batch(sh, motor, w_out0, a_out, T_o, 0.0)
    gain = call(cform.stuck_B_affine, sh.consts)["T_m/w_out"]
    monotone = (np.asarray(a_out) >= 0) & (g["T_m"] > 0) & (gain >= 0)
    return ~g["carries"] & (monotone | g["over_speed"] & (np.asarray(a_out) >= 0))


def one_way_locks(sh: Shift, w_out0, a_out) -> dict[str, np.ndarray]:
    """Where a gear of the shift cannot be held with the output turning: the element of the
    other gear, a one-way one, open in it, would slip the way it cannot (Eq:torqueOWC: slip >
    0 cannot occur), so it locks and carries instead. ``"A"``: the on-coming element in gear
    A (the shift cannot start), ``"B"``: the off-going one in gear B (it cannot end). Its slip
    there is ``k (w_in - r w_out)`` at ``w_in = r_gear w_out``; the output's direction is
    ``w_out0``'s, at standstill ``a_out``'s."""
    c = sh.consts
    d = turning(w_out0, a_out)
    slip_B_in_A = c["k_B"] * (c["r_A"] - c["r_B"]) * d
    slip_A_in_B = c["k_A"] * (c["r_B"] - c["r_A"]) * d
    return {"A": sh.on_one_way & (slip_B_in_A > 0), "B": sh.off_one_way & (slip_A_in_B > 0)}
