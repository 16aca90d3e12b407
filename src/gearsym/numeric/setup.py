"""One scenario on one architecture: the generated module, the shift, the vehicle, the motor.

The single place where a command line's or a caller's (architecture, shift, speed, demand)
becomes the solver's :class:`Setup`; ``gearsym check``, ``trajectory`` and the paper's
figures all start here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import GearsymError, did_you_mean
from ..units import KMH, PERCENT
from ..validate import ACCEL_MPS2, DTD_PERCENT, PARAMETER_MAX, SPEED_KMH, in_range
from .adapters import call, scenario, shift_of
from .loader import load_module
from .types import Motor, Scenario, Shift
from .vehicle import KEYS, Vehicle, load_vehicle


@dataclass(frozen=True)
class Setup:
    """Everything a check or trajectory of one scenario needs."""

    shift: Shift
    scenario: Scenario
    motor: Motor
    vehicle: Vehicle
    topology_values: Mapping[str, float] | None = None  # the topology parameters used (SI)
    set_values: Mapping[str, float] | None = None  # what the caller set (--set, params)

    def parameters(self) -> dict:
        """The parameters this scenario used, for a JSON output: ``{"topology": {NAME:
        VALUE}, "vehicle": {"name": ..., KEY: VALUE}, "set": {NAME: VALUE}}`` (SI, ``n_max``
        in rpm as on the command line; ``set`` only the values given by ``--set`` or
        ``params``)."""
        return used_parameters(self.topology_values or {}, self.vehicle, self.set_values or {})


def used_parameters(topology: Mapping[str, float], vehicle: Vehicle,
                    set_values: Mapping[str, float]) -> dict:
    """``parameters`` of a JSON output (see :meth:`Setup.parameters`)."""
    veh = {"name": vehicle.name, **{k: float(vehicle.n_max if k == "n_max" else
                                             getattr(vehicle, k)) for k in KEYS}}
    return {"topology": {k: float(v) for k, v in topology.items()}, "vehicle": veh,
            "set": {k: float(v) for k, v in set_values.items()}}


def split_overrides(values: Mapping[str, float], parameters: Mapping[str, float],
                    where: str = "--set") -> tuple[dict, dict]:
    """Split ``NAME -> value`` overrides into topology parameters and vehicle/motor keys."""
    params, vehicle = dict(parameters), {}
    for name, value in values.items():
        if name in params:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and (
                value == 0 or 1 / PARAMETER_MAX <= abs(value) <= PARAMETER_MAX)
            if not ok:
                raise GearsymError(
                    f"{where} {name}={value!r}: a topology parameter must be 0 or of magnitude "
                    f"{1 / PARAMETER_MAX:g} to {PARAMETER_MAX:g} (SI).")
            params[name] = value
        elif name in KEYS:
            vehicle[name] = value
        else:
            raise GearsymError(
                f"{where} {name}={value!r}: unknown name '{name}'"
                f"{did_you_mean(name, [*parameters, *KEYS])}; topology parameters: "
                f"{', '.join(parameters)}; vehicle and motor: {', '.join(KEYS)}.")
    return params, vehicle


def setup(arch: str, shift: str, speed_kmh: float, accel: float | None = None,
          dtd_percent: float | None = None, params: Mapping[str, float] | None = None,
          vehicle: Vehicle | str | None = None) -> Setup:
    """Set up a scenario (speed in km/h, and acceleration in m/s^2 or demand in percent) on
    an architecture; ``params`` overrides topology, vehicle and motor values by name (SI,
    ``n_max`` in rpm) and ``vehicle`` is a :class:`Vehicle` or a vehicle file."""
    in_range("--speed", speed_kmh, SPEED_KMH)
    if accel is not None:
        in_range("--accel", accel, ACCEL_MPS2)
    if dtd_percent is not None:
        in_range("--dtd", dtd_percent, DTD_PERCENT)
    module = load_module(arch)
    topo, overrides = split_overrides(params or {}, module.PARAMETERS)
    veh = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    veh = veh.with_overrides(overrides) if overrides else veh
    motor = Motor(veh.P_max, veh.T_max, veh.w_max)
    check_rules(module, topo, params or {})
    # NumPy scalars: a closed form that divides by zero at these values gives inf, not an
    # exception, and check_shift names it.
    with np.errstate(all="ignore"):
        sh = shift_of(module, shift, {k: np.float64(v) for k, v in topo.items()})
    check_shift(sh, params or {})
    sc = scenario(sh, veh, motor, speed_kmh * KMH, accel=accel,
                  dtd=None if dtd_percent is None else dtd_percent * PERCENT)
    if not all(math.isfinite(x) for x in (sc.a, sc.T_o, sc.T_m0, sc.T_A0, sc.dtd)):
        raise GearsymError(f"{module.NAME}, shift {sh.name}: the scenario has no finite state "
                           "at these values (gear A cannot hold them).")
    return Setup(sh, sc, motor, veh, topo, dict(params or {}))


def check_rules(module, values: Mapping[str, float], params: Mapping[str, float]) -> None:
    """The topology file's value rules (inertias and dampings not negative, set ratios
    positive and not 1 for a double-pinion set, mesh ratios non-zero, final drive positive)
    at ``values``, from the generated ``rules``: ``--set`` obeys what the file must."""
    if not params or not hasattr(module, "rules"):  # the defaults passed the parser
        return
    shown = ", ".join(f"{k}={v!r}" for k, v in params.items())
    with np.errstate(all="ignore"):
        rules = call(module.rules, {k: np.float64(v) for k, v in values.items()})
    for key, value in rules.items():
        kind, name = key.split(":", 1)
        value = float(value)
        ok = math.isfinite(value) and {
            "inertia": value >= 0, "damping": value >= 0, "simple": value > 0,
            "double-pinion": value > 0 and value != 1, "mesh": value != 0,
            "final_drive": value > 0}[kind]
        if not ok:
            what = {"inertia": f"the inertia of shaft {name} must not be negative",
                    "damping": f"the damping of shaft {name} must not be negative",
                    "simple": f"the ring/sun ratio of set {name} must be positive",
                    "double-pinion": f"the ring/sun ratio of double-pinion set {name} must be "
                                     "positive and not 1",
                    "mesh": f"mesh {name}'s ratio must not be zero",
                    "final_drive": "the final drive must be positive"}[kind]
            raise GearsymError(f"{module.NAME} with --set {shown}: {what} (it is {value:g}).")


def check_shift(sh: Shift, params: Mapping[str, float]) -> None:
    """The format's value rules as the generated constants show them (SI): finite closed
    forms, positive input and output inertias, a positive definite reduced mass matrix
    (its inverse is [[C1/I_in, C2/I_in], [C5/I_out, C6/I_out]]), a positive semi-definite
    damping matrix and a positive final drive."""
    c = sh.consts
    at = f"{sh.arch}, shift {sh.name}" + (
        f" with --set {', '.join(f'{k}={v!r}' for k, v in params.items())}" if params else "")
    bad = [k for k, v in c.items() if not math.isfinite(v)]
    if bad:
        raise GearsymError(f"{at}: the kinematics are singular there ({', '.join(bad)} "
                           "divide by zero, e.g. two sets or gears with the same ratio).")
    if not (c["I_in"] > 0 and c["I_out"] > 0):
        raise GearsymError(f"{at}: the input and output shaft inertias must be positive (they "
                           f"are {c['I_in']:g} and {c['I_out']:g}).")
    a, b = c["C1"] / c["I_in"], c["C2"] / c["I_in"]
    d = c["C6"] / c["I_out"]
    if not (a > 0 and a * d - b * b > 0):
        raise GearsymError(f"{at}: the reduced mass matrix is not positive definite there; "
                           "inertias must not be negative.")
    d11, d12, d22 = c["d11"], c["d12"], c["d22"]
    if not (d11 >= 0 and d22 >= 0 and d11 * d22 - d12 * d12 >= -1e-12 * (d11 * d22 + d12 * d12)):
        raise GearsymError(f"{at}: the reduced damping matrix is not positive semi-definite "
                           "there; dampings must not be negative.")
    if not (c["F"] > 0 and c["r_A"] != 0 and c["r_B"] != 0):
        raise GearsymError(f"{at}: the final drive must be positive and the gear ratios "
                           f"non-zero (F = {c['F']:g}, r_A = {c['r_A']:g}, r_B = {c['r_B']:g}).")
