"""Ride-comfort figures as NVH engineers use them: ISO 2631-1 weighting and filtered jerk.

ISO 2631-1:1997, Annex A, defines each frequency weighting as a product of analog
filters; for W_d (horizontal x/y acceleration, seated; the vehicle's longitudinal axis):

* band limiting, a two-pole Butterworth high-pass at f1 = 0.4 Hz and low-pass at f2 = 100 Hz,
  ``H_h = s^2 / (s^2 + w1 s sqrt2 + w1^2)``, ``H_l = w2^2 / (s^2 + w2 s sqrt2 + w2^2)``;
* acceleration-velocity transition, f3 = f4 = 2 Hz, Q4 = 0.63,
  ``H_t = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)``;
* no upward step (H_s = 1).

The digital filter is the bilinear transform of that product, applied to the signal resampled
on a uniform grid (default 4 kHz, forty times the band edge f2 so the warp of the bilinear
map stays below 0.1 % at 100 Hz). Weighted RMS is ISO 2631-1 Eq. (1) and the vibration dose
value Eq. (9), ``VDV = (int a_w^4 dt)^(1/4)``, both over the whole record.
"""

from __future__ import annotations

import numpy as np
from scipy import signal

W_D = {"f1": 0.4, "f2": 100.0, "f3": 2.0, "f4": 2.0, "Q4": 0.63}
"""The W_d parameters of ISO 2631-1:1997, Annex A (Hz; Q4 dimensionless)."""

DEFAULT_FS = 4000.0
JERK_CUTOFF_HZ = 10.0
"""Default jerk low-pass: a two-pole Butterworth at 10 Hz, the upper end of the band where
longitudinal vehicle jerk is felt (ISO 2631-1's W_d has fallen to 0.21 there)."""


def _stages(params: dict[str, float]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The analog stages of W_d, each ``(b, a)`` in s, highest power first."""
    w1, w2, w3, w4 = (2 * np.pi * params[k] for k in ("f1", "f2", "f3", "f4"))
    q1 = q2 = 1 / np.sqrt(2)
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / q1, w1**2])),  # high-pass
        (np.array([w2**2]), np.array([1.0, w2 / q2, w2**2])),  # low-pass
        (np.array([1 / w3, 1.0]), np.array([1 / w4**2, 1 / (params["Q4"] * w4), 1.0])),
    ]


def wd_analog(params: dict[str, float] = W_D) -> tuple[np.ndarray, np.ndarray]:
    """W_d as one s-domain transfer function ``(b, a)``, highest power first."""
    b, a = np.array([1.0]), np.array([1.0])
    for bs, as_ in _stages(params):
        b, a = np.polymul(b, bs), np.polymul(a, as_)
    return b, a


def wd_gain(f: np.ndarray | float) -> np.ndarray:
    """|W_d(j 2 pi f)| of the analog definition."""
    b, a = wd_analog()
    _, h = signal.freqs(b, a, worN=2 * np.pi * np.atleast_1d(np.asarray(f, dtype=float)))
    return np.abs(h)


def wd_filter(fs: float = DEFAULT_FS) -> np.ndarray:
    """W_d as a digital filter at sample rate ``fs``: the bilinear transform of each stage
    (one second-order section each; transforming the sixth-order product at once loses the
    0.4 Hz poles to rounding)."""
    sections = []
    for b, a in _stages(W_D):
        bz, az = signal.bilinear(b, a, fs)
        bz, az = np.pad(bz, (3 - len(bz), 0)), np.pad(az, (3 - len(az), 0))
        sections.append(np.concatenate([bz / az[0], az / az[0]]))
    return np.array(sections)


def jerk_filter(fs: float = DEFAULT_FS, cutoff: float = JERK_CUTOFF_HZ) -> np.ndarray:
    """The jerk low-pass: two-pole Butterworth at ``cutoff`` Hz (second-order sections)."""
    return signal.butter(2, cutoff, btype="low", fs=fs, output="sos")


def _uniform(t: np.ndarray, y: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """``y(t)`` on a uniform grid of rate ``fs`` (the simulator's samples are not uniform)."""
    n = max(int(np.floor((t[-1] - t[0]) * fs)) + 1, 2)
    grid = t[0] + np.arange(n) / fs
    return grid, np.interp(grid, t, y)


def weighted_acceleration(t: np.ndarray, a: np.ndarray,
                          fs: float = DEFAULT_FS) -> tuple[np.ndarray, np.ndarray]:
    """The W_d-weighted acceleration ``a_w`` on a uniform grid (filter at rest at t[0])."""
    grid, y = _uniform(np.asarray(t, float), np.asarray(a, float), fs)
    return grid, signal.sosfilt(wd_filter(fs), y)


def comfort_metrics(t: np.ndarray, a_dev: np.ndarray, jerk: np.ndarray,
                    fs: float = DEFAULT_FS, jerk_cutoff: float = JERK_CUTOFF_HZ) -> dict:
    """ISO 2631-1 W_d weighted RMS (m/s^2) and VDV (m/s^1.75) of the acceleration deviation
    ``a_dev`` (zero in the no-jerk steady state, so the filters start at rest), and the peak
    of the jerk after the low-pass (m/s^3)."""
    grid, a_w = weighted_acceleration(t, a_dev, fs)
    _, j = _uniform(np.asarray(t, float), np.asarray(jerk, float), fs)
    j_f = signal.sosfilt(jerk_filter(fs, jerk_cutoff), j)
    duration = grid[-1] - grid[0]
    dt = 1 / fs
    return {
        "vdv_wd": float((np.sum(a_w**4) * dt) ** 0.25),
        "rms_wd": float(np.sqrt(np.sum(a_w**2) * dt / duration)) if duration > 0 else 0.0,
        "peak_jerk_filtered": float(np.max(np.abs(j_f))),
        "jerk_cutoff_hz": jerk_cutoff,
    }
