"""A one-way element where a power-on construction needs a slipping friction element
(docs/certify.md, "Random topologies hunted"; docs/theorems.md, the premises).

Theorems 1 and 2 hand the output torque over to the on-coming element while it still slips
at gear-A speed; Theorem 3 holds the output through the off-going element while it slips in
the inertia phase (Eq:T1). A one-way element carries no torque while it slips (Eq:torqueOWC),
so where that element is a one-way one the construction does not exist: random topology 4 of
tests/topogen.py (gear 1 the one-way clutch E3, gear 2 the one-way clutch E1, gear 3 the
brake E4) and 7 (gear 1 the one-way clutch E6, gear 2 the one-way brake E7). The theorems
once called their 1:2 and 2:1 feasible; the replay of the witness found the one-way element
carrying torque while it slipped (378 N m off at 30 km/h, 0.25 m/s^2), and the oracle found
no shift. The slips below come from the topology file's kinematics solved by hand. Their
one-way elements of no gear (random topology 4's E2, 7's E4) are made friction ones, which
changes no C-form: engaged in no gear they would lock the shifts first (docs/certify.md,
item 20), and the premise is what is tested here.
"""

from __future__ import annotations

import numpy as np
import pytest
import tomllib
from test_certify import one_way_slip
from topogen import generate, idle_one_way_as_friction

import gearsym


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("one_way_premise")
    out = {}
    for seed in (4, 7):
        p = tmp / f"random{seed}.toml"
        p.write_text(idle_one_way_as_friction(generate(seed).text))
        out[seed] = (str(p), tomllib.loads(p.read_text()))
    return out


#: (seed, shift, the element the construction makes carry torque while slipping, the gear
#: whose speed the input is at while it must carry)
CASES = [(4, "1:2", "E1", "1"), (4, "2:1", "E1", "1"), (7, "1:2", "E7", "1")]


@pytest.mark.parametrize("seed,shift,element,gear", CASES)
def test_a_slipping_one_way_element_leaves_the_theorem_without_a_verdict(
        files, seed, shift, element, gear):
    path, topo = files[seed]
    a, b = shift.split(":")
    assert topo["elements"][element]["kind"].startswith("one-way")
    # by hand: the element slips (freewheels) with the input at that gear's speed, so it
    # carries nothing there (Eq:torqueOWC); in the downshift the off-going E1 slips as soon
    # as the input leaves gear 2's speed for gear 1's (its slip is affine in the input speed)
    assert one_way_slip(topo, element, gear) < -1e-3
    if shift == "2:1":
        assert topo["gears"][a] == [element] and one_way_slip(topo, element, a) == \
            pytest.approx(0.0, abs=1e-9)
    else:
        assert topo["gears"][b] == [element]
    m = gearsym.map(path, shift, speed_kmh="10:110:6", dtd="10:100:4", boundary=False,
                    figures=False)
    driving = np.asarray(m["theorem"]) != "regen"
    assert driving.all()
    assert not np.any(m.feasible == 1.0)  # never "feasible" on a construction that cannot be
    binding = np.asarray(m["binding"])
    decided = binding != "premise"  # a cell decided before the theorem, or gear B's own test
    assert set(binding[decided]) <= {"demand over 100 %", "gear B cannot carry the demand"}
    assert np.all(np.isnan(m.feasible[~decided])) and (~decided).sum() > 0
    i, j = np.argwhere(~decided)[0]  # check says what the map says
    v = gearsym.check(path, shift, speed_kmh=float(m.speed_kmh[i]), dtd=float(m.values[j]))
    assert v.feasible is None and element in v.reason
    assert v.values["premise_failed"] == ("on_coming_friction" if shift == "1:2"
                                          else "off_going_friction")


def test_a_friction_element_in_the_same_file_keeps_its_verdicts(files):
    """Random topology 4's 1:3 and 3:1 (gear 3 the brake E4): the on-coming E4 of the upshift
    and the off-going E4 of the downshift are friction elements, and the theorems decide.
    Gear 2's one-way clutch E1, engaged in neither gear of these shifts, would lock them
    (item 20); made a friction clutch here (no C-form of theirs changes) it cannot."""
    path, topo = files[4]
    assert topo["gears"]["3"] == ["E4"] and topo["elements"]["E4"]["kind"] == "brake"
    assert topo["gears"]["2"] == ["E1"]
    text = open(path).read()
    line = next(x for x in text.splitlines() if x.startswith("E1 = {"))
    path = path.replace(".toml", "-E1-clutch.toml")
    with open(path, "w") as f:
        f.write(text.replace(line, line.replace('"one-way-clutch"', '"clutch"')))
    for shift in ("1:3", "3:1"):
        m = gearsym.map(path, shift, speed_kmh="10:110:6", dtd="10:100:4", boundary=False,
                        figures=False)
        assert np.any(m.feasible == 1.0) and not np.any(np.isnan(m.feasible))
