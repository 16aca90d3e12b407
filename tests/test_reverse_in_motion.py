"""A shift between two reverse gears with the vehicle moving forward (docs/certify.md,
"Random topologies hunted"): the motor turns backwards, and the theorems' constructions take
a forward-turning input (Theorem 3's inertia phase at +T_max, Theorem 2's speed phase above
gear-A speed, the braking order by the sign of the off-going torque).

Random topology 11 of tests/topogen.py: gear 1 the clutch E3, R1 the clutch E2, R2 the
clutch E1. Its R2:R1 needs the input to turn faster backwards (hand kinematics below), which
Theorem 3's +T_max never does: "never synchronises", where the oracle finds a shift; its
R1:R2's braking witness carried torque against its slip in the replay. No verdict now.
"""

from __future__ import annotations

import numpy as np
import pytest
import tomllib
from test_certify import gear_speeds
from topogen import generate

import gearsym


@pytest.fixture(scope="module")
def random11(tmp_path_factory):
    p = tmp_path_factory.mktemp("reverse") / "random11.toml"
    p.write_text(generate(11).text)
    return str(p), tomllib.loads(p.read_text())


@pytest.mark.parametrize("shift", ["R2:R1", "R1:R2"])
def test_a_backwards_input_leaves_the_theorems_without_a_verdict(random11, shift):
    path, topo = random11
    a, b = shift.split(":")
    w_a, w_b = (gear_speeds(topo, g)["input"] for g in (a, b))
    assert w_a < 0 and w_b < 0  # the motor turns backwards in both, the output forward
    if shift == "R2:R1":  # the downshift's input must fall, away from where +T_max drives it
        assert w_b < w_a
    m = gearsym.map(path, shift, speed_kmh="10:110:6", dtd="-80:100:7", boundary=False,
                    figures=False)
    binding = np.asarray(m["binding"])
    decided = binding != "premise"
    assert set(binding[decided]) <= {"demand over 100 %", "motor speed"}
    assert np.all(np.isnan(m.feasible[~decided])) and (~decided).sum() > 20
    i, j = np.argwhere(~decided)[0]
    v = gearsym.check(path, shift, speed_kmh=float(m.speed_kmh[i]), dtd=float(m.values[j]))
    assert v.feasible is None and v.values["premise_failed"] == "input_turns_forward"


@pytest.mark.full
def test_the_oracle_finds_the_downshift_theorem_3_missed(random11):
    """43.46 km/h, 38.07 %: once Theorem 3's "not feasible"; `--method auto` asks the oracle,
    which finds a no-jerk shift (a 0.29 s inertia phase)."""
    v = gearsym.check(random11[0], "R2:R1", speed_kmh=43.46, dtd=38.07, method="auto")
    assert v.feasible is True and v.values["method"] == "ocp"
