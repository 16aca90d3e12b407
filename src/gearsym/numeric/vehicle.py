"""Vehicle and motor files (TOML): the example vehicle of the paper is the default.

An input of the chain, like a topology file: read, checked, held in a frozen dataclass in SI
units. ``n_max`` is given in rpm (as on the command line) and converted here, at the edge.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path

from ..errors import GearsymError
from ..units import RPM

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


#: Key -> (meaning, may be negative, may be zero).
KEYS = {
    "m": ("vehicle mass, kg", False, False),
    "r_w": ("wheel radius, m", False, False),
    "A_f": ("frontal area, m^2", False, True),
    "C_d": ("aerodynamic drag coefficient", False, True),
    "C_r": ("rolling-resistance coefficient", False, True),
    "rho": ("air density, kg/m^3", False, True),
    "g": ("gravity, m/s^2", False, True),
    "alpha": ("road slope, rad", True, True),
    "k": ("driveline stiffness, N m/rad", False, False),
    "d": ("driveline damping, N m s/rad", False, True),
    "P_max": ("motor power limit, W", False, False),
    "T_max": ("motor torque limit, N m", False, False),
    "n_max": ("motor speed limit, rpm", False, False),
    "dTdt_max": ("clutch torque application rate limit, N m/s", False, False),
}


@dataclass(frozen=True)
class Vehicle:
    """Vehicle, driveline and motor parameters (SI; ``w_max`` in rad/s)."""

    name: str
    title: str
    m: float
    r_w: float
    A_f: float
    C_d: float
    C_r: float
    rho: float
    g: float
    alpha: float
    k: float
    d: float
    P_max: float
    T_max: float
    w_max: float
    dTdt_max: float

    @property
    def n_max(self) -> float:
        """Motor speed limit in rpm (command-line unit)."""
        return self.w_max / RPM

    def with_overrides(self, overrides: dict[str, float]) -> Vehicle:
        """A copy with ``--set`` values (command-line units: ``n_max`` in rpm)."""
        changes = {}
        for key, value in overrides.items():
            _check(f"--set {key}", key, value)
            changes["w_max" if key == "n_max" else key] = value * (RPM if key == "n_max" else 1)
        return replace(self, **changes)


def _check(where: str, key: str, value: object) -> float:
    meaning, negative, zero = KEYS[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        raise GearsymError(f"{where}: key '{key}' = {value!r}: expected a finite number "
                           f"({meaning}).")
    if (value < 0 and not negative) or (value == 0 and not zero):
        bound = "positive" if not zero else "not negative"
        raise GearsymError(f"{where}: key '{key}' = {value!r}: must be {bound} ({meaning}).")
    return float(value)


def load_vehicle(path: str | None = None) -> Vehicle:
    """Read a vehicle file; ``None`` gives the paper's example vehicle."""
    if path is None:
        text = (resources.files("gearsym") / "vehicles" / "paper.toml").read_text("utf-8")
        where = "built-in vehicle 'paper'"
    else:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise GearsymError(f"{path}: cannot read the vehicle file ({exc}).") from None
        where = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise GearsymError(f"{where}: not valid TOML ({exc}).") from None
    unknown = sorted(set(data) - set(KEYS) - {"name", "title"})
    if unknown:
        raise GearsymError(f"{where}: key '{unknown[0]}': unknown; known keys: "
                           f"{', '.join(KEYS)}.")
    missing = [k for k in KEYS if k not in data]
    if missing:
        raise GearsymError(f"{where}: key '{missing[0]}' is missing ({KEYS[missing[0]][0]}).")
    values = {k: _check(where, k, data[k]) for k in KEYS}
    values["w_max"] = values.pop("n_max") * RPM
    names = {f.name for f in fields(Vehicle)}
    return Vehicle(name=str(data.get("name", Path(where).stem)),
                   title=str(data.get("title", "")),
                   **{k: v for k, v in values.items() if k in names})
