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
from ..validate import read_text_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


#: Key -> (meaning, lowest, highest): the plausible range, both ends included. Values
#: outside it are refused, so that no absurd magnitude reaches an integration.
KEYS = {
    "m": ("vehicle mass, kg", 1.0, 1e6),
    "r_w": ("wheel radius, m", 0.01, 5.0),
    "A_f": ("frontal area, m^2", 0.0, 100.0),
    "C_d": ("aerodynamic drag coefficient", 0.0, 5.0),
    "C_r": ("rolling-resistance coefficient", 0.0, 1.0),
    "rho": ("air density, kg/m^3", 0.0, 10.0),
    "g": ("gravity, m/s^2", 0.0, 100.0),
    "alpha": ("road slope, rad", -1.5, 1.5),
    "k": ("driveline stiffness, N m/rad", 1.0, 1e9),
    "d": ("driveline damping, N m s/rad", 0.0, 1e9),
    "P_max": ("motor power limit, W", 1.0, 1e8),
    "T_max": ("motor torque limit, N m", 0.01, 1e6),
    "n_max": ("motor speed limit, rpm", 1.0, 1e6),
    "dTdt_max": ("clutch torque application rate limit, N m/s", 1.0, 1e9),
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
    meaning, lo, hi = KEYS[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            isinstance(value, int) or math.isfinite(value)):  # an int may exceed any float
        raise GearsymError(f"{where}: key '{key}' = {value!r}: expected a finite number "
                           f"({meaning}).")
    if not lo <= value <= hi:
        shown = repr(value) if len(repr(value)) <= 40 else f"{repr(value)[:20]}... " \
            f"({len(repr(value))} digits)"
        raise GearsymError(f"{where}: key '{key}' = {shown}: must be from {lo:g} to {hi:g} "
                           f"({meaning}).")
    return float(value)


def load_vehicle(path: str | None = None) -> Vehicle:
    """Read a vehicle file; ``None`` gives the paper's example vehicle."""
    if path is None:
        text = (resources.files("gearsym") / "vehicles" / "paper.toml").read_text("utf-8")
        where = "built-in vehicle 'paper'"
    else:
        text = read_text_file(path, "vehicle file")
        where = str(path)
    try:
        data = tomllib.loads(text)
    except (ValueError, RecursionError) as exc:  # ValueError: TOMLDecodeError, huge integer
        why = "arrays or tables nested too deep" if isinstance(exc, RecursionError) else exc
        raise GearsymError(f"{where}: not valid TOML ({why}).") from None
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
    for key in ("name", "title"):
        if not isinstance(data.get(key, ""), str):
            raise GearsymError(f"{where}: key '{key}' = {data[key]!r}: expected a string.")
    return Vehicle(name=data.get("name", Path(where).stem), title=data.get("title", ""),
                   **{k: v for k, v in values.items() if k in names})
