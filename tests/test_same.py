"""`gearsym same` (issue 17 item 6): two files are the same gearbox structurally (a mapping of
shafts, sets, elements and gears) and dynamically (ratios, reduced equations, C1..C8).

The expected answers are known by construction: a copy written with every name changed, the
tables reordered and a clutch's sides swapped is the same gearbox; a clutch moved to other
shafts is not; a sun on the housing and a sun held by a brake in every gear are the same
dynamics (the held shaft never turns in any gear or shift) but not the same structure. The
mappings are checked against the renaming the copy was made with, and the dynamic answer
against the ratios written here from the set's speed law (format page, "Kinematics").
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("networkx")

from gearsym.same import permanent_elements, same  # noqa: E402
from gearsym.symbolic.topology import load  # noqa: E402

HERE = Path(__file__).resolve().parent / "same"
ROOT = Path(__file__).resolve().parent.parent
SIMPSON = ROOT / "docs" / "topologies" / "simpson.toml"


def test_renamed_reordered_swapped_copy_is_the_same():
    r = same(str(HERE / "two_speed.toml"), str(HERE / "two_speed_renamed.toml"))
    assert r["same"] is True and r["structure"] is True
    m = r["mapping"]
    assert m["shafts"] == {"input": "motor", "output": "drive", "ring": "annulus"}
    assert m["sets"] == {"P1": "PX"}
    assert m["elements"] == {"B1": "HOLD", "C2": "LOCK"}
    assert m["gears"] == {"1": "low", "2": "high"}
    assert m["reversed"] == ["C2"]          # input-output became drive(output)-motor(input)
    assert m["parameters"]["beta"] == "b0" and m["parameters"]["I_r"] == "J_a"
    assert m["parameters"]["i_fd"] == "k"


def test_changed_connection_is_not_the_same():
    r = same(str(HERE / "two_speed.toml"), str(HERE / "two_speed_rewired.toml"))
    assert r["same"] is False and r["structure"] is False
    assert r["why"]


def test_sun_on_housing_equals_sun_held_in_every_gear():
    a, b = HERE / "sun_on_housing.toml", HERE / "sun_held_by_brake.toml"
    assert permanent_elements(load(str(b))) == ("B0",)
    r = same(str(a), str(b))
    assert r["structure"] is False          # B has one more shaft and one more element
    assert r["same"] is True
    m = r["mapping"]
    assert m["fused"] == {"a": [], "b": ["B0"]}
    assert m["elements"] == {"B1": "B1", "C2": "C2"}
    # Independently, from the speed law w_s + b w_r = (1 + b) w_c with P1's sun still:
    # gear 1 (r2 held) w_in / w_out = ((1 + b1) / b1) (1 + b2), gear 2 (P2 locked)
    # (1 + b1) / b1 -- the same for both files, whatever holds the sun.
    b1, b2 = 2.13, 2.87
    from gearsym.symbolic.model import analyze

    for path in (a, b):
        top = load(str(path))
        ratios = {g.name: float(g.ratio.subs(top.defaults())) for g in analyze(top).gears}
        assert ratios["1"] == pytest.approx((1 + b1) / b1 * (1 + b2), rel=1e-12)
        assert ratios["2"] == pytest.approx((1 + b1) / b1, rel=1e-12)


def test_sun_held_is_not_the_same_as_a_different_fixed_member(tmp_path):
    # The sun held by a brake in every gear, against the carrier of P1 on the housing (a
    # reverse first stage): no mapping makes them the same.
    text = (HERE / "sun_on_housing.toml").read_text()
    text = text.replace('sun = "housing"\nring = "input"\ncarrier = "mid"',
                        'sun = "mid"\nring = "input"\ncarrier = "housing"')
    p = tmp_path / "carrier_held.toml"
    p.write_text(text)
    r = same(str(HERE / "sun_held_by_brake.toml"), str(p))
    assert r["same"] is False


def _simpson_copy(text: str) -> str:
    """The Simpson file with every name changed, its elements and gears listed in another
    order, and both clutches' sides swapped."""
    names = {"front_ring": "fr", "rear_carrier": "rc", "sun": "s", "input": "mot",
             "output": "axle", "front": "PA", "rear": "PB", "CF": "K1", "CR": "K2",
             "B2": "H2", "BLR": "H1"}
    for old, new in names.items():
        text = re.sub(rf'"{old}"', f'"{new}"', text)
        text = re.sub(rf"^{old}\s+= {{", f"{new} = {{", text, flags=re.M)   # a key
    text = text.replace('role = "mot"', 'role = "input"').replace('role = "axle"',
                                                                  'role = "output"')
    head, rest = text.split("[elements]")
    elements, gears = rest.split("[gears]")
    lines = [x for x in elements.strip().splitlines()]
    lines = [re.sub(r'a = "(\w+)", b = "(\w+)"', r'a = "\2", b = "\1"', x) for x in lines]
    gl = gears.strip().splitlines()
    return head + "[elements]\n" + "\n".join(reversed(lines)) + "\n\n[gears]\n" \
        + "\n".join(reversed(gl)) + "\n"


def test_simpson_and_its_disguised_copy(tmp_path):
    p = tmp_path / "copy.toml"
    p.write_text(_simpson_copy(SIMPSON.read_text()))
    r = same(str(SIMPSON), str(p))
    assert r["same"] is True and r["structure"] is True
    m = r["mapping"]
    assert m["elements"] == {"CF": "K1", "CR": "K2", "B2": "H2", "BLR": "H1"}
    assert m["gears"] == {"1": "1", "2": "2", "3": "3", "R": "R"}
    assert sorted(m["reversed"]) == ["CF", "CR"]
    # The same copy with the forward clutch moved from the front ring to the rear carrier
    # is another gearbox.
    q = tmp_path / "moved.toml"
    q.write_text(p.read_text().replace('K1 = { kind = "clutch", a = "fr"',
                                       'K1 = { kind = "clutch", a = "rc"'))
    r = same(str(SIMPSON), str(q))
    assert r["same"] is False and r["structure"] is False


def test_cli_json_and_bad_input(tmp_path):
    exe = [sys.executable, "-m", "gearsym", "same"]
    out = subprocess.run([*exe, str(HERE / "two_speed.toml"),
                          str(HERE / "two_speed_renamed.toml"), "--format", "json"],
                         capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    assert set(d) >= {"same", "structure", "mapping"} and d["same"] and d["structure"]
    bad = subprocess.run([*exe, str(HERE / "two_speed.toml"), str(tmp_path / "nope.toml")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and bad.stderr.strip()


def _candidate_file(tmp_path, layout, elements, gears, space, betas, name):
    from gearsym.synth.canonical import structural_key
    from gearsym.synth.run import screen_layout
    from gearsym.synth.toml_out import to_toml

    key = structural_key(layout, elements, gears)
    (c,) = [c for c in screen_layout(layout, space, betas)
            if structural_key(c.layout, c.elements, c.gears) == key]
    p = tmp_path / f"{name}.toml"
    p.write_text(to_toml(c, name))
    return p


def test_search_rediscovers_simpson_up_to_same(tmp_path):
    """The synthesis' candidate of the Simpson's layout, written as a file at its teeth
    (72/30 on both sets), is docs/topologies/simpson.toml structurally and dynamically."""
    from test_synth import _simpson

    from gearsym.synth.space import SIMPLE, Space

    layout, elements, gears = _simpson()
    p = _candidate_file(tmp_path, layout, elements, gears,
                        Space((SIMPLE, SIMPLE), 4, 3, reverse=True), (2.4, 2.4), "simpson")
    r = same(str(SIMPSON), str(p))
    assert r["same"] is True and r["structure"] is True
    assert r["mapping"]["gears"] == {"1": "1", "2": "2", "3": "3", "R": "R"}
    assert r["mapping"]["parameters_b"] == {"beta1": "12/5", "beta2": "12/5"}


def test_search_rediscovers_dbt_up_to_same(tmp_path):
    """The synthesis' candidate of the dbt's layout is the built-in dbt (its set ratios as
    parameters beta1, beta2 mapped onto the built-in's)."""
    from test_synth import _dbt

    from gearsym.synth.space import SIMPLE, Space

    layout, elements, gears = _dbt()
    p = _candidate_file(tmp_path, layout, elements, gears,
                        Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False),
                        (2.0, 4.0), "dbt")
    r = same("dbt", str(p))
    assert r["same"] is True and r["structure"] is True
    assert r["mapping"]["parameters"]["I_F"] == "i_fd"
