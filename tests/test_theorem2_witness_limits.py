"""Theorem 2's witness within the motor's limits (issue 16 item 1, docs/certify.md "Known
failures", item 2): both classes of the cells that failed the replay, each checked
against a model typed in here from the topology file (tomllib) and the vehicle file.

- **The transfer at the motor speed limit** (random topology 2 of tests/topogen.py, 1:2 at
  30 km/h): gear A's motor speed by hand kinematics (Willis, the final drive, the wheel) is
  4.4 rad/s below n_max. The verdict's transfer holds the motor there; the witness ran on at
  the motor limit, up to 32 rad/s over it. The replay now stays within n_max and the off-going
  brake still slips forward (``Delta_S >= 0`` against gear A's speed by hand) when the
  transfer ends.
- **Gear B running out after a long inertia phase** (the 8HP's 1:2 at 10 km/h, 70 %): gear
  2's motor torque by a power balance over the 8HP's shafts (their speeds in gear 2 by hand,
  their inertias and dampings from the file) rises with the output speed and reaches T_max
  0.140 s into the shift, and 451 N m at 1 s, where the witness's inertia phase used to end.
  The witness now locks gear 2 and holds it before then, its gear-2 torque is the power
  balance's, and the replay certifies.
- **An inertia phase that starts upwards** just below n_max (the dct's 1:2 at 75.1 km/h,
  0.1 m/s^2, hand kinematics of dct.toml): now level.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import tomllib
from scipy.optimize import brentq
from test_certify import ROOT, VEH, _topogen_file, gear_speeds, judge, wheel_load

from gearsym.numeric import certify
from gearsym.numeric.check import check
from gearsym.numeric.setup import setup

W_MAX = VEH["n_max"] * 2 * math.pi / 60
LIMIT = 1e-4  # docs/certify.md, "The tolerances": the motor's limits


def _value(topo: dict, x) -> float:
    return float(topo.get("parameters", {}).get(x, x))


def _cell(arch: str, kmh: float, axis: str, x: float):
    s = setup(arch, "1:2", kmh, **({"accel": x} if axis == "accel" else {"dtd_percent": x}))
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.feasible is True and v.theorem == "2", v.reason
    return s, v.witness


@pytest.mark.parametrize("axis,x", [("accel", 0.25), ("accel", 0.94), ("dtd", 10.0)])
def test_the_transfer_is_held_at_the_motor_speed_limit(axis, x, tmp_path):
    arch = _topogen_file(tmp_path, 2)
    topo = tomllib.loads(Path(arch).read_text())
    F = _value(topo, topo["final_drive"])
    r_A = gear_speeds(topo, "1")["input"]  # the input's speed per rad/s of the output
    v0 = 30 / 3.6
    assert r_A * F * v0 / VEH["r_w"] == pytest.approx(833.33, abs=0.01)
    assert W_MAX - r_A * F * v0 / VEH["r_w"] == pytest.approx(4.42, abs=0.01)

    assert judge(arch, "1:2", 30.0, axis, x) == []
    s, w = _cell(arch, 30.0, axis, x)
    res = certify.replay(s, w)
    assert np.max(res.w_in) <= W_MAX * (1 + LIMIT)
    a = s.scenario.a
    if axis == "accel":
        assert a == x
    t_end = next(p["start_s"] for p in w["phases"] if p["name"] == "inertia")
    w_end = float(np.interp(t_end, res.t, res.w_in))
    gear_A = r_A * F * (v0 + a * t_end) / VEH["r_w"]
    # the brake still slips forward (no torque reversal, Eq:T1), the motor at its limit
    assert 0.5 < w_end - gear_A < W_MAX - gear_A
    assert w_end > W_MAX - 0.5


def _gear_torque(topo: dict, gear: str, w_out: float, a_out: float, T_o: float) -> float:
    """The motor torque that keeps every shaft of ``gear`` on the output's trajectory (a power
    balance: the inertias and dampings of the file, the load T_o / final drive on the
    output shaft)."""
    w = gear_speeds(topo, gear)
    shafts = topo["shafts"].items()
    J = sum(_value(topo, sh.get("inertia", 0.0)) * w[n] ** 2 for n, sh in shafts)
    c = sum(_value(topo, sh.get("damping", 0.0)) * w[n] ** 2 for n, sh in shafts)
    return (J * a_out + c * w_out + T_o / _value(topo, topo["final_drive"])) / w["input"]


def test_the_inertia_phase_ends_before_gear_b_runs_out():
    arch = str(ROOT / "docs" / "topologies" / "zf8hp.toml")
    topo = tomllib.loads(Path(arch).read_text())
    F = _value(topo, topo["final_drive"])
    s, w = _cell(arch, 10.0, "dtd", 70.0)
    v0, a = 10 / 3.6, s.scenario.a
    T_o = wheel_load(a, v0)
    w_out0, a_out = F * v0 / VEH["r_w"], F * a / VEH["r_w"]

    def gear2(t):
        return _gear_torque(topo, "2", w_out0 + a_out * t, a_out, T_o)

    # 70 % of T_max in gear 1 at the start, by the same balance
    assert _gear_torque(topo, "1", w_out0, a_out, T_o) == pytest.approx(0.7 * VEH["T_max"])
    runs_out = brentq(lambda t: gear2(t) - VEH["T_max"], 0.0, 1.0)
    assert runs_out == pytest.approx(0.140, abs=0.001)
    assert gear2(1.0) > VEH["T_max"] + 0.9  # the 1 s inertia phase's end: no witness

    assert judge(arch, "1:2", 10.0, "dtd", 70.0) == []
    smp = w["samples"]
    in_B = [(t, T) for t, T, p in zip(smp["t_s"], smp["motor_torque_Nm"], smp["phase"])
            if p == "gear B"]
    assert in_B[-1][0] <= runs_out
    for t, T in in_B:
        assert T == pytest.approx(gear2(t), abs=1e-6)


def test_the_inertia_phase_does_not_start_upwards_at_the_speed_limit():
    """The dct's 1:2 at 75.1 km/h, 0.1 m/s^2 (off the full run's grid, the same limit): gear
    1 (``i1`` of dct.toml, no final drive) turns the motor 3.3 rad/s below n_max, and the
    transfer ends just below it with the input still speeding up. The inertia phase's
    Hermite from that slope rose 4.8 rad/s over n_max; it now starts level, the motor torque
    stepping down at the phase boundary (the dct's clutch torque does not follow it)."""
    topo = tomllib.loads((resources.files("gearsym") / "builtin" / "dct.toml").read_text())
    i1 = gear_speeds(topo, "1")["input"]
    assert i1 == pytest.approx(12.0)
    assert W_MAX - i1 * 75.1 / 3.6 / VEH["r_w"] == pytest.approx(3.31, abs=0.01)
    assert judge("dct", "1:2", 75.1, "accel", 0.1) == []
    _, w = _cell("dct", 75.1, "accel", 0.1)
    smp = w["samples"]
    inertia = [(x, T) for x, T, p in zip(smp["motor_speed_rad_s"], smp["motor_torque_Nm"],
                                         smp["phase"]) if p == "inertia"]
    assert max(x for x, _ in inertia) <= inertia[0][0] <= W_MAX
