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


def commands(tr: Trajectory, stuck: tuple[np.ndarray, np.ndarray] | None = None) -> tuple:
    """(motor torque, capacity A, capacity B) as functions of time, and the phase breaks.
    ``stuck``: where each element is meant to stay stuck (per sample, bool, or a hold fraction
    in [0, 1] that ramps the holding margin in; default: where the trajectory's slip is
    zero)."""
    if stuck is None:
        slip_tol = 1e-6 * (1 + np.abs(tr.w_in))
        stuck_A = np.abs(tr.w_in - tr.r_A * tr.w_out) < slip_tol
        stuck_B = np.abs(tr.w_in - tr.r_B * tr.w_out) < slip_tol
    else:
        stuck_A, stuck_B = stuck
    # a hold fraction f in [0, 1] (True = 1) blends the planned torque into the holding
    # capacity: |T| + f ((HOLD_MARGIN - 1) |T| + HOLD_OFFSET)
    cap_A, cap_B = (np.abs(T) + np.asarray(f, float) * ((HOLD_MARGIN - 1) * np.abs(T)
                                                        + HOLD_OFFSET)
                    for T, f in ((tr.T_A, stuck_A), (tr.T_B, stuck_B)))

    def interp(y):
        return lambda t: float(np.interp(t, tr.t, y))

    def capacity(y):  # np.interp's rounding between a zero and a tiny sample can be -1e-30
        return lambda t: max(0.0, float(np.interp(t, tr.t, y)))

    breaks = [float(tr.t[i]) for i in range(1, len(tr.t)) if tr.phase[i] != tr.phase[i - 1]]
    return interp(tr.T_m), capacity(cap_A), capacity(cap_B), breaks


def run(s: Setup, tr: Trajectory, stuck: tuple[np.ndarray, np.ndarray] | None = None,
        dt: float = 1e-3, every_sample: bool = False, frozen_road_load: bool = False
        ) -> tuple[simulate.SimResult, dict]:
    """Simulate the shift of ``tr`` forward; returns the result and its metrics, with how far
    the simulation strays from the trajectory. ``stuck`` as for :func:`commands`; ``dt`` the
    output sampling (s); ``every_sample``: restart the integration at every sample of the
    (piecewise-linear) commands, where the stuck elements are checked again, not only at the
    phase breaks (a stuck element whose reaction leaves its capacity from equality at a
    phase's start is released at the next sample at the latest); ``frozen_road_load``: the
    road load held at the scenario's start speed, as Definition 1 holds it."""
    T_m, cap_A, cap_B, breaks = commands(tr, stuck)
    if every_sample:
        breaks = sorted(set(breaks) | {float(x) for x in tr.t[1:-1]})
    # The trajectory's shift starts at the scenario's state after its gear-A lead-in, so the
    # simulation starts where the trajectory does.
    start = replace(s.scenario, w_out0=float(tr.w_out[0]))
    y0 = simulate.no_jerk_initial_state(s.shift, s.vehicle, start)
    res = simulate.simulate(s.shift, s.vehicle, T_m, cap_A, cap_B, (0.0, float(tr.t[-1])), y0,
                            stuck=("A",), breaks=breaks, dt=dt,
                            road_speed=s.scenario.v0 if frozen_road_load else None)
    m = simulate.metrics(res, s.scenario.a)
    w_plan = np.interp(res.t, tr.t, tr.w_in)
    m["max_motor_speed_error_rad_s"] = float(np.max(np.abs(res.w_in - w_plan)))
    m["max_accel_error_mps2"] = float(np.max(np.abs(res.accel - s.scenario.a)))
    return res, m
