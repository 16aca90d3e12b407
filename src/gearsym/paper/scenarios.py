"""The paper's gearshift scenarios (its Table 3), set up on an architecture."""

from __future__ import annotations

from dataclasses import dataclass

from ..numeric.setup import Setup, setup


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


def paper_setup(number: int, arch: str, params: dict | None = None) -> Setup:
    """Scenario ``number`` of Table 3 on ``arch``, with its prescribed acceleration."""
    row = TABLE3[number - 1]
    return setup(arch, row.direction, row.speed_kmh, accel=row.accel, params=params)
