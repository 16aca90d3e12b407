"""Bounded work everywhere (issue 19 item 5): every integration and the symbolic derivation
have a budget and a named outcome when it is spent, never a hang and never exit 1.

- Theorem 3's held-torque inertia phase (numeric/theorem3.py held_torque_batch) takes at most
  HELD_MAX_STEPS Dormand-Prince steps a point, the braking downshift's (numeric/regen.py
  _inertia) MAX_STEPS: a point that spends them is "not decided" (no verdict), in check as in
  the map. The case of the issue (``check dbt --shift 2:1 --speed 139.6 ...`` ran past 600 s)
  is such a point: SciPy's own RK45 and Radau, independently, need tens of steps for its
  first 0.2 ms, so the 60 s horizon is millions of steps away.
- The symbolic commands run under a time budget (gearsym.budget): the issue's shapes (a dbt
  P2 ratio that is a fourth power, a cubic in the set ratios on an 8-speed, a product of many
  terms, ``--subs`` of high degree) end with exit status 2 and the sentence naming the budget.
  Here the budget is 1 s (GEARSYM_SYMBOLIC_BUDGET_S) so each case runs in seconds; each took
  over 20 s (a fourth power: over 300 s) without one.
- ``trajectory`` at standstill (found by the fuzz test at 2000 examples): the downshift exits
  2 with a sentence, the upshift draws its trajectory.
"""

from __future__ import annotations

import io
import json
import math
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import gearsym
from gearsym import cli
from gearsym.numeric import regen, theorem3
from gearsym.numeric.setup import setup

ROOT = Path(__file__).resolve().parent.parent
DBT = (ROOT / "src" / "gearsym" / "builtin" / "dbt.toml").read_text(encoding="utf-8")
ZF8 = (ROOT / "docs" / "topologies" / "zf8hp.toml").read_text(encoding="utf-8")

#: The issue's case: dbt 2:1 at 139.6 km/h, 0.57 m/s^2, with these --set values.
STIFF = {"I_m": 0.0178, "I_r": 0.000436, "c_o": 0.00716, "beta1": 0.0417, "P_max": 5028.0,
         "T_max": 9647.0}


def run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


# ------------------------------------------------------------------ integrations
@pytest.fixture(scope="module")
def stiff():
    s = setup("dbt", "2:1", 139.6, accel=0.57, params=STIFF)
    return s.shift, s.scenario, s.motor


def test_the_issues_held_torque_phase_is_beyond_any_step_budget(stiff):
    """Independently of gearsym's integrator: SciPy's explicit RK45 and implicit Radau both
    need tens of steps for the first 0.2 ms of the phase under the held-torque law
    (the law itself, T_avail lowered where the off-going element would drive, switches:
    implicit steps do not help), so the 60 s horizon needs millions, far over the budget."""
    sh, sc, motor = stiff
    _, dw_in = theorem3.held_torque_law(sh, motor, sc.w_out0, sc.a_out, sc.T_o)
    w0 = sh.consts["r_A"] * sc.w_out0
    window = 2e-4
    for method in ("RK45", "Radau"):
        sol = solve_ivp(lambda t, y: [dw_in(t, y[0])], (0.0, window), [w0], method=method,
                        rtol=theorem3.HELD_RTOL, atol=theorem3.HELD_ATOL)
        assert sol.success
        steps = len(sol.t) - 1
        assert steps > 20, method
        assert steps * theorem3.HELD_HORIZON / window > 100 * theorem3.HELD_MAX_STEPS, method


def test_a_spent_held_torque_budget_is_not_decided(stiff, monkeypatch):
    """With the budget lowered (so the test is quick: the real one, 20,000 steps, ends the
    same way), the phase is not decided: Theorem 3 gives no verdict and says why, and the
    batch (the map's logic) flags the point ``undecided`` and ``no_verdict``, not
    infeasible. A phase that ends within the budget is decided as before."""
    sh, sc, motor = stiff
    monkeypatch.setattr(theorem3, "HELD_MAX_STEPS", 300)
    v = theorem3.theorem3(sh, sc, motor)
    assert v.feasible is None
    assert v.values["not_decided_after_steps"] == 300
    assert v.reason.startswith("not decided:") and "300 integration steps" in v.reason
    b = theorem3.theorem3_batch(sh, motor, [sc.w_out0], [sc.a_out], [sc.T_o])
    assert b["undecided"].tolist() == [True] and b["no_verdict"].tolist() == [True]
    assert not b["feasible"][0] and math.isnan(b["t_s"][0])
    # the default dbt 2:1 at 30 km/h, 1 m/s^2 is integrated (held torque) and decided: its
    # synchronisation agrees with SciPy's integration of the same law (held_torque_sync)
    ok = setup("dbt", "2:1", 30.0, accel=1.0)
    out = theorem3.held_torque_batch(ok.shift, ok.motor, ok.scenario.w_out0,
                                     ok.scenario.a_out, ok.scenario.T_o, full=True,
                                     max_steps=20_000)
    ref, _ = theorem3.held_torque_sync(ok.shift, ok.motor, ok.scenario.w_out0,
                                       ok.scenario.a_out, ok.scenario.T_o)
    assert not out["undecided"][0]
    assert ref is not None and out["t_s"][0] == pytest.approx(ref, abs=1e-6)


def test_a_spent_regen_budget_is_not_decided(monkeypatch):
    """The braking downshift's inertia phase: dct 2:1 at 60 km/h, -1 m/s^2 synchronises
    after 0.39 s, 0.19 s of inertia phase after the 0.2 s torque phase, more than two steps
    of at most MAX_STEP = 0.05 s can cover: with a budget of 2 it is not decided (no
    verdict, its cause named), in check and in the batch the map runs."""
    v = gearsym.check("dct", "2:1", speed_kmh=60.0, accel=-1.0)
    assert v.theorem == "regen" and v.feasible is True
    assert v.values["sync_time_s"] - 0.2 > 2 * regen.MAX_STEP
    monkeypatch.setattr(regen, "MAX_STEPS", 2)
    v = gearsym.check("dct", "2:1", speed_kmh=60.0, accel=-1.0)
    assert v.feasible is None and v.values["not_decided_after_steps"] == 2
    assert v.reason.startswith("not decided:")
    m = gearsym.map("dct", "2:1", speed_kmh=[60.0], accel=[-1.0])
    assert math.isnan(m.feasible[0][0])
    assert m["binding"][0][0] == "not decided"


# ------------------------------------------------------------------ the symbolic budget
def _p2_power(n: int) -> str:
    factor = "(beta1+beta2+I_m+I_s)"
    return DBT.replace('ratio = "beta2"', f'ratio = "{"*".join([factor] * n)}"')


def _zf8_cubic() -> str:
    text = ZF8.replace("i_fd = 2.65", "i_fd = 2.65\nb1 = 2\nb2 = 2\nb3 = 1.6")
    for teeth, name in (("{ sun = 48, ring = 96 }", "b1"), ("{ sun = 48, ring = 96 }", "b2"),
                        ("{ sun = 69, ring = 111 }", "b3")):
        text = text.replace(f"teeth = {teeth}", f'ratio = "{name}"', 1)
    return text.replace("teeth = { sun = 23, ring = 85 }",
                        'ratio = "b1*b2*b3 - b1*b1 + b3 - 0.7"', 1)


def _product() -> str:
    return DBT.replace('ratio = "beta2"', 'ratio = "(beta2+I_m)*(beta2+I_s)*(beta2+I_r)*'
                       '(beta1+c_m)*(beta1+I_out)*(beta2+c_o)/((1+I_m)*(1+I_s)*(1+I_r)*'
                       '(1+c_m)*(1+I_out))"')


SHAPES = {"p2-fourth-power": (lambda: _p2_power(4), "ratios"),
          "zf8hp-cubic-ratio": (_zf8_cubic, "ratios"),
          "product-of-terms": (_product, "ratios")}


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_high_degree_topologies_end_within_the_symbolic_budget(shape, tmp_path, monkeypatch):
    monkeypatch.setenv("GEARSYM_SYMBOLIC_BUDGET_S", "1")
    make, command = SHAPES[shape]
    path = tmp_path / f"{shape}.toml"
    path.write_text(make(), encoding="utf-8")
    rc, out, err = run([command, str(path), "--format", "json"])
    assert rc == 2 and out == ""
    assert "more than its budget of 1 s" in err and "GEARSYM_SYMBOLIC_BUDGET_S" in err
    assert "Traceback" not in err and err.count("\n") == 1


def test_high_degree_subs_end_within_the_symbolic_budget(monkeypatch):
    monkeypatch.setenv("GEARSYM_SYMBOLIC_BUDGET_S", "1")
    rc, out, err = run(["coeffs", "dbt", "--subs", "beta1=(beta2+I_m)**4*(I_s+1)**3",
                        "--subs", "I_r=(beta2+I_s)**4*(I_m+beta2)**2"])
    assert rc == 2 and "more than its budget of 1 s" in err, err


def test_the_budget_leaves_quick_work_alone_and_a_callers_timer_too(monkeypatch):
    """Within the budget the answer is the usual one (dbt's gear ratios, 1 + beta1 over ...
    are checked elsewhere: here only that they come); a caller's earlier SIGALRM timer keeps
    running through the budget's, and a bad budget value is an error naming it."""
    import signal

    monkeypatch.setenv("GEARSYM_SYMBOLIC_BUDGET_S", "30")
    if hasattr(signal, "setitimer"):
        signal.setitimer(signal.ITIMER_REAL, 1000.0)
        try:
            rc, out, _ = run(["ratios", "dbt", "--format", "json"])
            left, _ = signal.getitimer(signal.ITIMER_REAL)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        assert 900 < left <= 1000.0
    else:  # pragma: no cover
        rc, out, _ = run(["ratios", "dbt", "--format", "json"])
    assert rc == 0
    gears = json.loads(out)
    text = json.dumps(gears)
    assert "beta1" in text and "beta2" in text
    monkeypatch.setenv("GEARSYM_SYMBOLIC_BUDGET_S", "-1")
    rc, _, err = run(["ratios", "dbt"])
    assert rc == 2 and "GEARSYM_SYMBOLIC_BUDGET_S='-1'" in err


# ------------------------------------------------------------------ trajectory at standstill
@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_trajectory_downshift_at_standstill_is_a_sentence(arch):
    rc, out, err = run(["trajectory", arch, "--shift", "down", "--speed", "0", "--accel", "0"])
    assert rc == 2 and out == ""
    assert "standstill" in err and "Traceback" not in err and err.count("\n") == 1
    # check agrees that there is no no-jerk downshift from rest (nothing to synchronise)
    assert gearsym.check(arch, "down", speed_kmh=0.0, accel=0.0).feasible is False


def test_trajectory_upshift_at_standstill_ends_at_rest_in_gear_b():
    """The upshift from rest (a torque phase shorter than the 1 ms grid, which once left the
    inertia phase one sample to take its slope from: IndexError, exit 1): the vehicle does
    not move (w_out = 0 throughout), the motor's speed phase and the torque phase raise the
    input, and the inertia phase brings it back, continuously, to gear-B speed r_B * 0 = 0."""
    rc, out, err = run(["trajectory", "dct", "--shift", "up", "--speed", "0", "--accel", "0",
                        "--format", "json"])
    assert rc == 0, err
    cols = json.loads(out)["columns"]
    phase, w_in = np.array(cols["phase"]), np.array(cols["w_in_rad_s"])
    assert np.allclose(cols["w_out_rad_s"], 0.0)
    assert np.allclose(w_in[phase == "gear B"], 0.0, atol=1e-9)
    first = int(np.flatnonzero(phase == "inertia")[0])
    assert w_in[first - 1] > 1.0  # the torque phase ended above gear-B speed
    # no jump: one 1 ms sample moves the input by its slope (the motor torque held across
    # the phase boundary, about 1.4 krad/s^2 here), far from a drop to gear-B speed 0
    assert abs(w_in[first] - w_in[first - 1]) < 0.05 * w_in[first - 1]


if sys.platform == "win32":  # pragma: no cover
    pytestmark = pytest.mark.skip(reason="SIGALRM")
