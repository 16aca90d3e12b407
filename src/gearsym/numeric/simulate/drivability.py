"""Drivability and wear figures of a simulated shift: peak jerk, torque hole, clutch energy,
vibration dose, motor clipping."""

from __future__ import annotations

import numpy as np

from ..comfort import comfort_metrics
from .result import SimResult


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def metrics(result: SimResult, a_target: float, hole_tol: float = 0.02) -> dict:
    """Drivability and wear figures of a simulated shift.

    * ``peak_jerk``: max |jerk|, m/s^3 (exact samples, see :mod:`gearsym.numeric.simulate`).
    * torque hole: the no-jerk wheel torque is ``T_ref(t) = m r_w a_target + T_v(v(t))``
      (Definition 1 at the current road load). The shortfall is ``(T_ref - T_s) sign(T_ref)``
      (for braking, a shaft torque smaller in magnitude than the demand). The hole is where
      the shortfall exceeds ``hole_tol |T_ref|`` (default 2 %): ``hole_duration`` (s, total
      time), ``hole_start``/``hole_end`` (s, first and last such sample, None if none),
      ``hole_depth`` (largest shortfall, N m) and ``hole_depth_rel`` (largest shortfall /
      |T_ref|).
    * ``E_clutch_A``, ``E_clutch_B``: dissipated energy per element, integral of
      |T slip| dt, J.
    * ``vdv``: vibration dose value (integral of (a - a_target)^4 dt)^(1/4), m/s^1.75, of the
      vehicle acceleration deviation. Unweighted; ``vdv_wd`` and ``rms_wd`` are the ISO
      2631-1 W_d-weighted VDV (m/s^1.75) and RMS (m/s^2), ``peak_jerk_filtered`` the peak
      jerk after a 10 Hz two-pole low-pass (``jerk_cutoff_hz``), see :mod:`..comfort`.
    * ``clipped_time``: how long the motor command was clipped, s; ``clip_start``: first
      clipped sample (None if never).
    * ``accel_min``, ``accel_max``, m/s^2.
    """
    r = result
    t = r.t
    T_ref = r.m * r.r_w * a_target + r.T_v
    shortfall = (T_ref - r.T_s) * np.sign(T_ref)
    in_hole = shortfall > hole_tol * np.abs(T_ref)
    holes = np.flatnonzero(in_hole)
    a_dev = r.accel - a_target
    clips = np.flatnonzero(r.clipped)
    return {
        "peak_jerk": float(np.max(np.abs(r.jerk))),
        "hole_tol": hole_tol,
        "hole_duration": _trapz(in_hole.astype(float), t),
        "hole_start": float(t[holes[0]]) if len(holes) else None,
        "hole_end": float(t[holes[-1]]) if len(holes) else None,
        "hole_depth": float(max(np.max(shortfall), 0.0)),
        "hole_depth_rel": float(max(np.max(np.divide(
            shortfall, np.abs(T_ref), out=np.zeros_like(shortfall), where=T_ref != 0)), 0.0)),
        "E_clutch_A": float(r.E_clutch_A[-1] - r.E_clutch_A[0]),
        "E_clutch_B": float(r.E_clutch_B[-1] - r.E_clutch_B[0]),
        "vdv": _trapz(a_dev ** 4, t) ** 0.25,
        "clipped_time": _trapz(r.clipped.astype(float), t),
        "clip_start": float(t[clips[0]]) if len(clips) else None,
        "accel_min": float(np.min(r.accel)),
        "accel_max": float(np.max(r.accel)),
        **comfort_metrics(t, a_dev, r.jerk),
    }
