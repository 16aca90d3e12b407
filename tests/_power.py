"""The motor power of a witness between its samples, by hand: its torque interpolated
linearly (as the replay commands it) times its speed interpolated linearly, on a fine grid
of every step."""

from __future__ import annotations

import numpy as np


def peak_interpolated_power(samples: dict, points: int = 21) -> float:
    """The largest |T_m w_in| (W) over every sample step, ``points`` points a step."""
    t, Tm, w = (np.asarray(samples[k], float)
                for k in ("t_s", "motor_torque_Nm", "motor_speed_rad_s"))
    f = np.linspace(0.0, 1.0, points)[:, None]
    keep = np.diff(t) > 1e-9
    T = Tm[:-1][keep] + f * np.diff(Tm)[keep]
    W = w[:-1][keep] + f * np.diff(w)[keep]
    return float(np.abs(T * W).max())
