"""Issue 8.4: one verdict everywhere. Across the envelope (speeds x accelerations, several
built-ins), ``check``, the batch functions (theorem1_batch, theorem3_batch), LIMdownshift
(paper/limits.py), the phase-wise ``trajectory`` and the generated C agree on the verdict and
the times. Tolerances: t_s between check, batch and figure to 1e-9 (the same computation);
trajectory (an independent integration of the full residuals, solve_phase) to 1e-6 relative;
C to 1e-9 relative where it decides (closed form admissible)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_c_code import (  # noqa: F401 (harness is a fixture)
    FEASIBLE,
    INFEASIBLE,
    MODULES,
    NOT_APPLICABLE,
    harness,
    request,
    run_harness,
)

from gearsym.numeric import check as dispatch
from gearsym.numeric import theorem1, theorem3, trajectory
from gearsym.numeric.setup import setup
from gearsym.paper.limits import lim_downshift

SPEEDS = (10.0, 18.0, 30.0)
ACCELS = (0.3, 0.5, 1.0, 1.15, 1.5, 2.5)


def _checks(arch: str, shift: str, kmh: float, accels) -> list:
    out = []
    for a in accels:
        s = setup(arch, shift, kmh, accel=a)
        out.append((s, dispatch.check(s.shift, s.scenario, s.motor)))
    return out


@pytest.mark.parametrize("arch", ["dct", "dbt"])
@pytest.mark.parametrize("kmh", SPEEDS)
def test_theorem3_check_batch_and_figure_agree(arch, kmh):
    rows = _checks(arch, "down", kmh, ACCELS)
    s = rows[0][0]
    sc = [r[0].scenario for r in rows]
    b = theorem3.theorem3_batch(s.shift, s.motor, np.array([x.w_out0 for x in sc]),
                                np.array([x.a_out for x in sc]), np.array([x.T_o for x in sc]))
    fig = lim_downshift((arch,), kmh, ACCELS)["t_s"][arch]
    for i, (_, v) in enumerate(rows):
        if v.theorem != "3":
            continue
        batch = None if b["no_verdict"][i] else bool(b["feasible"][i])
        assert v.feasible is batch, (ACCELS[i], v.reason)
        if v.feasible:
            assert float(b["t_s"][i]) == pytest.approx(v.values["sync_time_s"], rel=1e-9)
            assert fig[i] == pytest.approx(v.values["sync_time_s"], rel=1e-9)
        else:
            assert math.isnan(fig[i])


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_trajectory_agrees_with_check(arch):
    """The trajectory's inertia phase runs the same law (theorem3.held_torque_law) on the
    full residuals: where check says feasible the trajectory is not saturated and syncs at
    the same time; where check says infeasible it is saturated or never synchronises."""
    seen = set()
    for kmh in (18.0, 30.0):
        for s, v in _checks(arch, "down", kmh, (0.5, 1.0, 1.5)):
            if v.feasible is None or v.theorem != "3":
                continue
            tr = trajectory.for_setup(s.shift, s.scenario, s.motor)
            seen.add(v.feasible)
            if v.feasible:
                assert tr.summary()["feasible"], (kmh, v.reason)
                _same_law(s, tr, v.values["sync_time_s"])
            else:
                assert not tr.summary()["feasible"] or v.values["sync_time_s"] is None
    assert seen == {True, False}  # the sample crosses the boundary


def test_the_issue_numbers(arch="dbt"):
    """The issue's figures on the dbt: check, trajectory and LIMdownshift now give the held-
    torque time (0.361 s at 1.0 m/s^2; 0.661 s at 0.5 m/s^2), not the inadmissible closed
    form (0.302 s, 0.094 s)."""
    fig = lim_downshift(("dbt",), 18.0, (0.5, 1.0))["t_s"]["dbt"]
    for i, a in enumerate((0.5, 1.0)):
        s = setup("dbt", "down", 18.0, accel=a)
        v = dispatch.check(s.shift, s.scenario, s.motor)
        assert v.feasible and "sync_time_closed_form_s" in v.values
        assert v.values["sync_time_s"] > v.values["sync_time_closed_form_s"]
        assert fig[i] == pytest.approx(v.values["sync_time_s"], rel=1e-9)
    tr = trajectory.for_setup(s.shift, s.scenario, s.motor)
    assert tr.summary()["feasible"]
    _same_law(s, tr, v.values["sync_time_s"])


def _same_law(s, tr, t_s: float) -> None:
    """The trajectory's inertia phase under the held-torque law synchronises when check
    says (1e-6); check's witness (``for_setup``), which on a coupled model leaves the law a
    little below gear-B speed for a smooth approach (the on-coming element then locks
    without a step of its reaction), synchronises no earlier (the law is the fastest) and
    at most 20 % later."""
    law = trajectory.power_on_downshift(s.shift, s.scenario, s.motor)
    assert law.info["sync_time_s"] == pytest.approx(t_s, rel=1e-6)
    assert t_s * (1 - 1e-6) <= tr.info["sync_time_s"] <= 1.2 * t_s


@pytest.mark.parametrize("arch", ["dct-owc", "dbt-owc"])
def test_theorem1_check_and_batch_agree(arch):
    for kmh in (30.0, 65.0, 90.0):
        rows = _checks(arch, "up", kmh, (0.3, 1.0, 1.5, 2.5))
        for s, v in rows:
            if v.theorem != "1" or v.feasible is None:
                continue
            sc = s.scenario
            b = theorem1.theorem1_batch(s.shift, s.motor, sc.w_out0, sc.a_out, sc.T_o, 0.2)
            assert bool(b["applies"])
            started = v.values["scenario"]["dtd_percent"] <= 100 + 1e-7
            assert v.feasible is (bool(b["feasible"]) and started), v.reason


@pytest.mark.parametrize("arch", ["dct", "dbt"])
def test_c_theorem3_agrees_where_it_decides(harness, arch):  # noqa: F811
    """The generated C gives check's verdict and time: the closed form where it is admissible,
    its own fixed-step integration of the held-torque inertia phase where T_max would make the
    off-going element drive (a TCU has no Python to fall back on)."""
    mod = MODULES[arch]
    reqs, rows = [], []
    for kmh in SPEEDS:
        for s, v in _checks(arch, "down", kmh, ACCELS):
            if v.theorem != "3":
                continue
            index = list(mod.SHIFTS).index(s.shift.name)
            sc = s.scenario
            reqs.append(request("3", arch, index, dict(mod.PARAMETERS), s.motor, sc.w_out0,
                                sc.a_out, sc.T_o))
            rows.append(v)
    held = 0
    for (rc, t_s), v in zip(run_harness(harness, reqs), rows):
        want = {True: FEASIBLE, False: INFEASIBLE, None: NOT_APPLICABLE}[v.feasible]
        assert rc == want, v.reason
        if "sync_time_closed_form_s" in v.values:  # held torque: C's own RK4
            held += 1
            if v.values["sync_time_s"] is not None:
                assert t_s == pytest.approx(v.values["sync_time_s"], rel=1e-6)
        elif v.values.get("sync_time_s") is not None:
            assert t_s == pytest.approx(v.values["sync_time_s"], rel=1e-9)
    assert held > 0 or arch == "dct"  # the dbt's sample includes the held-torque phase
