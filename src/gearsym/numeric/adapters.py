"""Calls into the generated modules: arguments by name, affine maps, a shift's constants and
a scenario's state (Definition 1)."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from functools import cache
from types import ModuleType

import numpy as np

from ..errors import GearsymError, did_you_mean
from ..generated import cform
from ..generated import vehicle as vehicle_load
from ..runtime import source_name
from .types import Motor, Scenario, Shift, Verdict
from .vehicle import Vehicle


@cache
def _argnames(fn: Callable) -> tuple[str, ...]:
    return tuple(inspect.signature(fn).parameters)


def call(fn: Callable, *sources: dict) -> dict:
    """Call a generated function, taking each argument by name from ``sources`` (a mangled
    argument such as ``_kw_lambda`` from the topology name ``lambda``)."""
    merged: dict = {}
    for s in sources:
        merged.update(s)
    return fn(**{a: merged[source_name(a)] for a in _argnames(fn)})


def affine(fn: Callable, consts: dict, output: str, variables: tuple[str, ...],
           fixed: dict | None = None) -> tuple[float, np.ndarray]:
    """``output`` of a C-form function that is affine in its state: (offset with the other
    state in ``fixed``, gains in ``variables``), from the exact gains SymPy derived
    (``cform.<fn>_affine``)."""
    parts = call(getattr(cform, fn.__name__ + "_affine"), consts)
    offset = parts[output] + sum(parts[f"{output}/{v}"] * x for v, x in (fixed or {}).items()
                                 if v not in variables)
    return float(offset), np.array([parts[f"{output}/{v}"] for v in variables])


def shift_of(module: ModuleType, shift: str, params: dict[str, float]) -> Shift:
    """Resolve ``up``, ``down`` or ``A:B`` and evaluate the shift's constants."""
    if shift in ("up", "down"):
        r = call(module.ratios, params)
        forward = sorted((g for g in module.GEARS if r[g] > 0), key=lambda g: -r[g])
        if len(forward) < 2:
            raise GearsymError(f"{module.NAME} has fewer than two forward gears.")
        low, second = forward[0], forward[1]
        shift = f"{low}:{second}" if shift == "up" else f"{second}:{low}"
    if shift not in module.SHIFTS:
        known = ", ".join(module.SHIFTS) or "none"
        raise GearsymError(f"--shift {shift!r}: not a single-transition shift of "
                           f"{module.NAME}{did_you_mean(shift, [*module.SHIFTS, 'up', 'down'])}"
                           f" (shifts: {known}; or up, down).")
    meta = module.SHIFTS[shift]
    consts = call(getattr(module, meta["constants"]), params)
    if not consts["r_A"] * consts["r_B"] > 0:
        a, b = shift.split(":")
        raise GearsymError(
            f"--shift {shift}: gear {a} (ratio {float(consts['r_A']):.4g}) and gear {b} (ratio "
            f"{float(consts['r_B']):.4g}) turn the input in opposite directions for one "
            f"direction of travel, so a shift between them reverses the motor: it is not a "
            f"gearshift in motion (the vehicle stops and the motor turns the other way), and "
            f"there is no no-jerk shift to decide. Shifts in motion of {module.NAME}: "
            f"{', '.join(in_motion(module, params)) or 'none'}.")
    return Shift(module.NAME, shift, meta["off"], meta["on"], meta["off_kind"],
                 meta["on_kind"], consts)


def in_motion(module: ModuleType, params: dict[str, float]) -> list[str]:
    """The module's single-transition shifts between gears that turn the input the same way
    (ratios of one sign at ``params``): the shifts made in motion. A shift between reverse and
    a forward gear is not one of them."""
    r = call(module.ratios, params)
    return [name for name in module.SHIFTS
            if r[name.split(":")[0]] * r[name.split(":")[1]] > 0]


def scenario(sh: Shift, veh: Vehicle, motor: Motor, speed: float,
             accel: float | None = None, dtd: float | None = None) -> Scenario:
    """A scenario from (speed, acceleration) or (speed, driver torque demand as a fraction).

    For a demand, the acceleration is solved from the model: in gear A the motor torque is
    affine in the acceleration (stuck_A with Definition 1's load; exact gains from SymPy).
    """
    F, r_w = sh.consts["F"], veh.r_w
    road = dict(m=veh.m, r_w=r_w, A_f=veh.A_f, C_d=veh.C_d, C_r=veh.C_r, rho=veh.rho,
                g=veh.g, alpha=veh.alpha, v=speed)
    T_v = vehicle_load.road_load(**road)["T_v"]
    w_out0 = F * speed / r_w

    def in_gear_A(a: float) -> dict:
        T_o = vehicle_load.output_torque(**road, a_r=a)["T_o"]
        return call(cform.stuck_A, sh.consts, {"w_out": w_out0, "dw_out": F * a / r_w,
                                               "T_o": T_o}) | {"T_o": T_o}

    w_in0 = sh.consts["r_A"] * w_out0
    avail = motor.T_avail(w_in0)
    if accel is None:
        if dtd is None:
            raise GearsymError("give the acceleration (--accel) or the demand (--dtd).")
        g = call(cform.stuck_A_affine, sh.consts)
        load = vehicle_load.output_torque_affine(**road)  # Definition 1: exact gain in a_r
        T_o0, T_o1 = load["T_o"], load["T_o/a_r"]
        s0 = g["T_m"] + g["T_m/w_out"] * w_out0 + g["T_m/T_o"] * T_o0
        s1 = g["T_m/dw_out"] * F / r_w + g["T_m/T_o"] * T_o1
        accel = (dtd * avail - s0) / s1
    state = in_gear_A(accel)
    return Scenario(speed, accel, T_v, state["T_o"], w_out0, F * accel / r_w, state["T_m"],
                    state["T_A"], state["T_m"] / avail)


def conditions(sh: Shift) -> dict[str, float]:
    return call(cform.conditions, sh.consts)


def failed_conditions(cond: dict[str, float], names: tuple[str, ...]) -> list[str]:
    return [n for n in names if not cond[n] > 0]


def no_verdict(v: Verdict, failed: list[str]) -> Verdict:
    v.feasible = None
    v.values = {**v.values, "premise_failed": ", ".join(failed)}
    v.reason = ("no verdict: the sufficiency proof needs " + "; ".join(
        cform.CONDITIONS[n] for n in failed) + ", which does not hold for this shift.")
    return v
