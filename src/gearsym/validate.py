"""Checks at the edge, shared by every layer and free of SymPy: input files and numbers.

Command-line values and file contents are untrusted; a value outside the plausible range
below is refused with that range before any solver sees it, so a NaN, an infinity or an
absurd magnitude can neither hang an integration nor come back as a wrong number.
"""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path

from .errors import GearsymError

MAX_FILE_BYTES = 1_000_000  # a topology or vehicle file is a few kB

#: Operating point: name -> (lowest, highest, unit); both ends included.
SPEED_KMH = (0.0, 500.0, "km/h")
ACCEL_MPS2 = (-20.0, 20.0, "m/s^2")
DTD_PERCENT = (-1000.0, 1000.0, "percent")  # beyond +-100 % check answers "blocked"
TRANSFER_TIME_S = (1e-4, 60.0, "s")
SYNC_TIME_S = (1e-4, 3600.0, "s")
#: Largest magnitude of a topology parameter on the numeric path (SI); see also
#: gearsym.symbolic.expr.MAX_DIGITS for the symbolic one.
PARAMETER_MAX = 1e12


def read_text_file(path: str | Path, what: str) -> str:
    """The UTF-8 text of a regular file of at most ``MAX_FILE_BYTES`` bytes (never a device,
    a FIFO or a folder, which could block or never end)."""
    try:
        info = os.stat(path)
    except (OSError, ValueError) as exc:
        raise GearsymError(f"{path}: cannot read the {what} ({exc}).") from None
    if not stat.S_ISREG(info.st_mode):
        raise GearsymError(f"{path}: the {what} is not a regular file.")
    if info.st_size > MAX_FILE_BYTES:
        raise GearsymError(f"{path}: the {what} is larger than {MAX_FILE_BYTES} bytes.")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise GearsymError(f"{path}: cannot read the {what} ({exc}).") from None
    if len(data) > MAX_FILE_BYTES:
        raise GearsymError(f"{path}: the {what} is larger than {MAX_FILE_BYTES} bytes.")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise GearsymError(f"{path}: the {what} is not UTF-8 text ({exc}).") from None


def in_range(name: str, value: object, bounds: tuple[float, float, str]) -> float:
    """``value`` as a float if it is a finite number within ``bounds`` (lowest, highest,
    unit), else an error that states the range."""
    lo, hi, unit = bounds
    ok = (not isinstance(value, bool) and isinstance(value, (int, float))
          and math.isfinite(value) and lo <= value <= hi)
    if not ok:
        raise GearsymError(f"{name} {value!r}: must be a number from {lo:g} to {hi:g} {unit}.")
    return float(value)


def output_folder(path: Path, option: str = "--out", create: bool = True) -> Path:
    """Create the output folder ``path`` (and its parents) or say why it cannot be; with
    ``create=False`` only check that it could be (so a run that fails later leaves
    nothing behind)."""
    if path.exists() and not path.is_dir():
        raise GearsymError(f"{option} {str(path)!r}: exists and is not a folder.")
    if not create:
        base = path
        while not base.exists() and base != base.parent:
            base = base.parent
        if not base.is_dir():
            raise GearsymError(f"{option} {str(path)!r}: cannot create the folder "
                               f"({str(base)!r} is not a folder).")
        if not os.access(base, os.W_OK | os.X_OK):
            raise GearsymError(f"{option} {str(path)!r}: {str(base)!r} is not writable.")
        return path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GearsymError(f"{option} {str(path)!r}: cannot create the folder "
                           f"({exc.strerror or exc}).") from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise GearsymError(f"{option} {str(path)!r}: the folder is not writable.")
    return path


#: Largest number of values on one axis of a map (speeds, accelerations or demands) or of a
#: varied parameter, points of one map (speeds x values) and designs of one sweep: checked
#: before anything is allocated.
MAX_AXIS_POINTS = 100_000
MAX_GRID_POINTS = 1_000_000
MAX_DESIGNS = 10_000
