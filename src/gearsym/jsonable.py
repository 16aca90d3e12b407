"""JSON-ready values: NumPy scalars and arrays to Python, non-finite floats to null."""

from __future__ import annotations

import math

import numpy as np


def jsonable(x):
    """``x`` with every NumPy value made plain and every inf or nan made ``None``."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
