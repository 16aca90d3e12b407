"""Theorem 2 without a proof that the rate-limited transfer is the best one: no verdict, not
"infeasible" (docs/theorem2.md). In the typed-in dbt (tests/_dbt_model.py) the on-coming sun
brake's torque in the 1:2 transfer depends on the motor torque, so the proof's premise fails;
where no transfer suffices (dbt 1:2, 70 km/h, 96 %) check and map give no verdict."""

from __future__ import annotations

import numpy as np
from _dbt_model import GEAR_1, load, torque_for

import gearsym

CELL = (70.0, 96.0)


def test_the_on_coming_torque_of_the_dbt_transfer_depends_on_the_motor_torque():
    w_o, a_o, T_o = load(70.0, 0.5)
    w = GEAR_1 * w_o + 5.0
    sun = [torque_for(w, w_o, a_o, T_o, {"T_m": T_m, "T_ring": -20.0}, "T_sun")
           for T_m in (0.0, 100.0)]
    assert abs(sun[1] - sun[0]) > 1.0


def test_an_unproved_transfer_gives_no_verdict_in_check_and_map():
    v = gearsym.check("dbt", "up", speed_kmh=CELL[0], dtd=CELL[1])
    assert v.feasible is None
    assert v.values["premise_failed"] == "on_coming_torque_independent_of_input"
    m = gearsym.map("dbt", "up", speed_kmh=[CELL[0]], dtd=[CELL[1]], boundary=False)
    assert np.isnan(float(m["feasible"][0, 0]))
    assert str(m["binding"][0, 0]) == "premise"
