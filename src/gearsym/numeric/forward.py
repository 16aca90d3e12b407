"""Drive the forward hybrid simulation (:mod:`gearsym.numeric.simulate`) with the actuator
commands of an inverse-dynamics trajectory (:mod:`gearsym.numeric.trajectory`), and measure what
a driver feels.

The commands are the trajectory's motor torque (clipped by the simulation to the motor limit)
and clutch capacities: the planned torque where the element slips, the planned reaction with a
holding margin where it is stuck. Where the theorems say feasible the simulated vehicle follows
the no-jerk acceleration; where the motor saturates it shows the torque hole and the jerk.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from . import simulate
from .setup import Setup
from .trajectory import Trajectory

HOLD_MARGIN = 1.5  # capacity / planned reaction while an element is meant to stay stuck
HOLD_OFFSET = 20.0  # N m added to that capacity


def commands(tr: Trajectory) -> tuple:
    """(motor torque, capacity A, capacity B) as functions of time, and the phase breaks."""
    slip_tol = 1e-6 * (1 + np.abs(tr.w_in))
    stuck_A = np.abs(tr.w_in - tr.r_A * tr.w_out) < slip_tol
    stuck_B = np.abs(tr.w_in - tr.r_B * tr.w_out) < slip_tol
    cap_A = np.where(stuck_A, HOLD_MARGIN * np.abs(tr.T_A) + HOLD_OFFSET, np.abs(tr.T_A))
    cap_B = np.where(stuck_B, HOLD_MARGIN * np.abs(tr.T_B) + HOLD_OFFSET, np.abs(tr.T_B))

    def interp(y):
        return lambda t: float(np.interp(t, tr.t, y))

    breaks = [float(tr.t[i]) for i in range(1, len(tr.t)) if tr.phase[i] != tr.phase[i - 1]]
    return interp(tr.T_m), interp(cap_A), interp(cap_B), breaks


def run(s: Setup, tr: Trajectory) -> tuple[simulate.SimResult, dict]:
    """Simulate the shift of ``tr`` forward; returns the result and its metrics, with how far
    the simulation strays from the trajectory."""
    T_m, cap_A, cap_B, breaks = commands(tr)
    # The trajectory's shift starts at the scenario's state after its gear-A lead-in, so the
    # simulation starts where the trajectory does.
    start = replace(s.scenario, w_out0=float(tr.w_out[0]))
    y0 = simulate.no_jerk_initial_state(s.shift, s.vehicle, start)
    res = simulate.simulate(s.shift, s.vehicle, T_m, cap_A, cap_B, (0.0, float(tr.t[-1])), y0,
                            stuck=("A",), breaks=breaks, dt=1e-3)
    m = simulate.metrics(res, s.scenario.a)
    w_plan = np.interp(res.t, tr.t, tr.w_in)
    m["max_motor_speed_error_rad_s"] = float(np.max(np.abs(res.w_in - w_plan)))
    m["max_accel_error_mps2"] = float(np.max(np.abs(res.accel - s.scenario.a)))
    return res, m
