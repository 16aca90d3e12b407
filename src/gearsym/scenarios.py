"""The paper's gearshift scenarios (its Table 3) and the setup of one scenario on one
architecture: the generated module, the shift, the vehicle, the motor."""

from __future__ import annotations

from dataclasses import dataclass

from . import solver
from .vehicle import Vehicle, load_vehicle


@dataclass(frozen=True)
class PaperScenario:
    """A row of Table 3 (speed in km/h at the edge, acceleration m/s^2)."""

    number: int
    direction: str  # "up" or "down"
    quadrant: str
    region: str
    speed_kmh: float
    accel: float
    dtd_percent: float | None


TABLE3 = (
    PaperScenario(1, "up", "driving", "power-limited", 65.0, 1.0, 80.0),
    PaperScenario(2, "down", "driving", "torque-limited", 18.0, 1.0, 80.0),
    PaperScenario(3, "down", "braking", "torque-limited", 45.0, -1.5, None),
)


@dataclass(frozen=True)
class Setup:
    """Everything a check or trajectory of one scenario needs."""

    shift: solver.Shift
    scenario: solver.Scenario
    motor: solver.Motor
    vehicle: Vehicle


def setup(arch: str, shift: str, speed_kmh: float, accel: float | None = None,
          dtd_percent: float | None = None, params: dict | None = None,
          vehicle: Vehicle | None = None) -> Setup:
    """Set up a scenario (speed in km/h, and acceleration or DTD) on an architecture."""
    module = solver.load_module(arch)
    values = dict(module.PARAMETERS) | (params or {})
    veh = vehicle or load_vehicle()
    motor = solver.Motor(veh.P_max, veh.T_max, veh.w_max)
    sh = solver.shift_of(module, shift, values)
    sc = solver.scenario(sh, veh, motor, speed_kmh * solver.KMH, accel=accel,
                         dtd=None if dtd_percent is None else dtd_percent / 100)
    return Setup(sh, sc, motor, veh)


def paper_setup(number: int, arch: str, params: dict | None = None) -> Setup:
    """Scenario ``number`` of Table 3 on ``arch``, with its prescribed acceleration."""
    row = TABLE3[number - 1]
    return setup(arch, row.direction, row.speed_kmh, accel=row.accel, params=params)
