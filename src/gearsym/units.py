"""Unit conversions at the edge (command line, plots): SI inside, always.

Each constant is the SI value of one unit, so ``x_si = x_unit * UNIT`` and
``x_unit = x_si / UNIT``.
"""

from __future__ import annotations

import math

KMH = 1 / 3.6  # m/s per km/h
RPM = 2 * math.pi / 60  # rad/s per rpm
KW = 1000.0  # W per kW
PERCENT = 0.01  # fraction per percent
