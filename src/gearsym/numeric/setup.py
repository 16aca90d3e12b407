"""One scenario on one architecture: the generated module, the shift, the vehicle, the motor.

The single place where a command line's or a caller's (architecture, shift, speed, demand)
becomes the solver's :class:`Setup`; ``gearsym check``, ``trajectory`` and the paper's
figures all start here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..errors import GearsymError, did_you_mean
from ..units import KMH, PERCENT
from .adapters import scenario, shift_of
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


def split_overrides(values: Mapping[str, float], parameters: Mapping[str, float],
                    where: str = "--set") -> tuple[dict, dict]:
    """Split ``NAME -> value`` overrides into topology parameters and vehicle/motor keys."""
    params, vehicle = dict(parameters), {}
    for name, value in values.items():
        if name in params:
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
    module = load_module(arch)
    topo, overrides = split_overrides(params or {}, module.PARAMETERS)
    veh = vehicle if isinstance(vehicle, Vehicle) else load_vehicle(vehicle)
    veh = veh.with_overrides(overrides) if overrides else veh
    motor = Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = shift_of(module, shift, topo)
    sc = scenario(sh, veh, motor, speed_kmh * KMH, accel=accel,
                  dtd=None if dtd_percent is None else dtd_percent * PERCENT)
    return Setup(sh, sc, motor, veh)
