"""ISO 2631-1 W_d weighting and the jerk low-pass (gearsym.numeric.comfort).

Oracle: ISO 2631-1:1997, Table 3 ("principal frequency weightings in one-third octaves"),
column W_d, weighting factors x 1000. Values read from the standard's table as transcribed in
the public repository file found by searching for the table (an ISO2631Analyzer class, W_d
row 0.1 Hz: 62.4 ... 80 Hz: 21.1); they are the standard's rounded values, three significant
figures, so the tolerance is 0.5 % (the last digit) plus the bilinear warp.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from gearsym.numeric import comfort

ISO_2631_1_TABLE3_WD = {  # Hz: factor x 1000
    0.1: 62.4, 0.25: 365, 0.5: 853, 1.0: 1011, 1.6: 968, 2.0: 890, 4.0: 512,
    8.0: 253, 16.0: 125, 31.5: 63.2, 63.0: 29.5,
}


@pytest.mark.parametrize("f, table", ISO_2631_1_TABLE3_WD.items())
def test_analog_wd_is_the_standards_table(f, table):
    assert comfort.wd_gain(f)[0] * 1000 == pytest.approx(table, rel=5e-3)


@pytest.mark.parametrize("f, table", ISO_2631_1_TABLE3_WD.items())
def test_digital_wd_is_the_standards_table(f, table):
    _, h = signal.sosfreqz(comfort.wd_filter(), worN=[f], fs=comfort.DEFAULT_FS)
    assert abs(h[0]) * 1000 == pytest.approx(table, rel=6e-3)


@pytest.mark.parametrize("f", [0.5, 1.0, 4.0, 16.0])
def test_weighted_rms_and_vdv_of_a_sine(f):
    # A sine of amplitude A through a filter of gain W: steady RMS W A / sqrt 2, and over a
    # whole number of periods T, int (W A sin)^4 = 3/8 (W A)^4 T.
    A, T = 0.7, 40.0
    t = np.linspace(0, T, 20001)
    a = A * np.sin(2 * np.pi * f * t)
    m = comfort.comfort_metrics(t, a, np.zeros_like(t))
    W = ISO_2631_1_TABLE3_WD[f] / 1000
    assert m["rms_wd"] == pytest.approx(W * A / np.sqrt(2), rel=0.02)
    assert m["vdv_wd"] == pytest.approx(W * A * (3 / 8 * T) ** 0.25, rel=0.02)


def test_jerk_low_pass_keeps_slow_jerk_and_cuts_fast_jerk():
    t = np.linspace(0, 10, 50001)
    slow = comfort.comfort_metrics(t, 0 * t, 3.0 * np.sin(2 * np.pi * 0.5 * t))
    fast = signal.sosfilt(comfort.jerk_filter(5000.0), 3.0 * np.sin(2 * np.pi * 100 * t))
    assert slow["jerk_cutoff_hz"] == comfort.JERK_CUTOFF_HZ == 10.0
    assert slow["peak_jerk_filtered"] == pytest.approx(3.0, rel=0.01)
    # Two poles: |H(100 Hz)| = 1 / sqrt(1 + (100/10)^4) ~ 0.01 once the start transient is out.
    assert np.max(np.abs(fast[len(t) // 2:])) == pytest.approx(3.0 / np.sqrt(1 + 10**4),
                                                                rel=0.02)


def test_a_constant_offset_from_target_is_not_felt():
    # W_d is a band-pass from 0.4 Hz: a steady deviation leaves no weighted RMS once the
    # filter has settled, unlike the unweighted VDV.
    t = np.linspace(0, 60, 6001)
    m = comfort.comfort_metrics(t, np.ones_like(t), np.zeros_like(t))
    _, a_w = comfort.weighted_acceleration(t, np.ones_like(t))
    assert np.max(np.abs(a_w[-4000:])) < 1e-3
    assert m["rms_wd"] < 0.2
