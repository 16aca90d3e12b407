"""The housing (format v2, issue 8.5): a member, mesh side or clutch side named ``housing``
turns at speed 0, exactly as if a brake held it in every gear.

Each case writes the same gearbox twice, once with the housing and once the version-1 way
(a dummy shaft and a brake engaged in every gear, or a brake in place of a clutch to the
housing), and asserts that the derivations are symbolically identical (ratios, mass, damping
and element matrices, C1..C8) and that ``gearsym check`` gives the same JSON.
"""

from __future__ import annotations

import io
import json
import string
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import sympy as sp

import gearsym
from gearsym import cli
from gearsym.symbolic.model import analyze

# A Lepelletier-like front set: its sun fixed, it drives the dbt's input at a reduced speed.
_COMMON = """
name = "front"
[parameters]
I_m = 0.3
I_c = 0.02
I_out = 0.05
I_r = 0.03
I_s = 0.03
I_x = 0.01
c_m = 0.02
c_o = 0.04
beta0 = 1.8
beta1 = 2
beta2 = 4
[shafts]
input  = { inertia = "I_m", damping = "c_m", role = "input" }
mid    = { inertia = "I_c" }
output = { inertia = "I_out", damping = "c_o", role = "output" }
ring   = { inertia = "I_r" }
sun    = { inertia = "I_s" }
$extra_shaft
[[planetary]]
name = "P0"
sun = "$fixed"
ring = "input"
carrier = "mid"
ratio = "beta0"
[[planetary]]
name = "P1"
sun = "sun"
ring = "ring"
carrier = "mid"
ratio = "beta1"
[[planetary]]
name = "P2"
sun = "sun"
ring = "ring"
carrier = "output"
ratio = "beta2"
[elements]
B1 = { kind = "brake", shaft = "ring" }
B2 = { kind = "brake", shaft = "sun" }
$extra_element
[gears]
1 = [$extra_gear"B1"]
2 = [$extra_gear"B2"]
"""


def _front(housing: bool) -> str:
    if housing:
        fill = {"extra_shaft": "", "fixed": "housing", "extra_element": "", "extra_gear": ""}
    else:
        fill = {"extra_shaft": 'fixed = { inertia = "I_x", damping = "c_m" }', "fixed": "fixed",
                "extra_element": 'B0 = { kind = "brake", shaft = "fixed" }',
                "extra_gear": '"B0", '}
    return string.Template(_COMMON).substitute(fill)


def _dbt(elements: str, builtin: str = "dbt") -> str:
    text, _ = gearsym.symbolic.topology.resolve(builtin)
    head, _, _ = text.partition("[elements]")
    return head + "[elements]\n" + elements + '\n[gears]\n1 = ["B1"]\n2 = ["B2"]\n'


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def _checks(text: str, tmp: Path, tag: str) -> list[dict]:
    path = tmp / f"{tag}.toml"
    path.write_text(text, encoding="utf-8")
    rc, _, err = _run(["derive", str(path), "--out", str(tmp / tag)])
    assert rc == 0, err
    answers = []
    for shift in ("1:2", "2:1"):
        for how, value in (("--accel", "1.0"), ("--accel", "-1.0"), ("--dtd", "60")):
            rc, out, err = _run(["check", str(tmp / tag), "--shift", shift, "--speed", "40",
                                 how, value, "--format", "json"])
            assert rc == 0, err
            answers.append(json.loads(out))
    return answers


def _same_derivation(a: gearsym.Analysis, b: gearsym.Analysis, flip: str | None = None) -> None:
    """Identical closed forms; with ``flip``, that element's torque enters with the opposite
    sign (its a/b orientation is the other way round)."""
    assert [(g.name, g.ratio) for g in a.gears] == [(g.name, g.ratio) for g in b.gears]
    assert list(a.shifts) == list(b.shifts)
    for name, sa in a.shifts.items():
        sb = b.shifts[name]
        assert sa.mass_matrix == sb.mass_matrix
        assert sa.damping_matrix == sb.damping_matrix
        sign = [-1 if e == flip else 1 for e in (sb.element_a, sb.element_b)]
        assert sa.element_matrix == sb.element_matrix * sp.diag(*sign)
        for k, v in sa.coefficients.items():
            column = {"C3": 0, "C7": 0, "C4": 1, "C8": 1}.get(k)
            expected = sb.coefficients[k] * (1 if column is None else sign[column])
            assert v == expected, (name, k)


def test_member_on_housing_is_a_brake_engaged_in_every_gear(tmp_path: Path) -> None:
    on_housing = analyze(gearsym.parse(_front(housing=True)))
    braked = analyze(gearsym.parse(_front(housing=False)))
    _same_derivation(on_housing, braked)
    # The front set really reduces: input / mid = 1 + beta0 (sun fixed) in both gears.
    assert all(g.ratio.has(on_housing.topology.symbols["beta0"]) for g in on_housing.gears)
    assert _checks(_front(True), tmp_path, "housing") == _checks(_front(False), tmp_path,
                                                                 "braked")


def test_clutch_to_the_housing_is_a_brake(tmp_path: Path) -> None:
    brake = 'B1 = { kind = "brake", shaft = "ring" }\nB2 = { kind = "brake", shaft = "sun" }'
    clutch = ('B1 = { kind = "brake", shaft = "ring" }\n'
              'B2 = { kind = "clutch", a = "housing", b = "sun" }')
    _same_derivation(analyze(gearsym.parse(_dbt(clutch))), analyze(gearsym.parse(_dbt(brake))))
    assert _checks(_dbt(clutch), tmp_path, "clutch") == _checks(_dbt(brake), tmp_path, "brake")


def test_clutch_from_the_housing_flips_only_its_own_torque() -> None:
    brake = 'B1 = { kind = "brake", shaft = "ring" }\nB2 = { kind = "brake", shaft = "sun" }'
    reversed_ = ('B1 = { kind = "brake", shaft = "ring" }\n'
                 'B2 = { kind = "clutch", a = "sun", b = "housing" }')
    _same_derivation(analyze(gearsym.parse(_dbt(reversed_))), analyze(gearsym.parse(_dbt(brake))),
                     flip="B2")


def test_one_way_clutch_to_the_housing_is_a_one_way_brake(tmp_path: Path) -> None:
    brake = ('B1 = { kind = "one-way-brake", shaft = "ring" }\n'
             'B2 = { kind = "brake", shaft = "sun" }')
    clutch = ('B1 = { kind = "one-way-clutch", a = "housing", b = "ring" }\n'
              'B2 = { kind = "brake", shaft = "sun" }')
    one_way = _dbt(clutch, "dbt-owc")
    _same_derivation(analyze(gearsym.parse(one_way)),
                     analyze(gearsym.parse(_dbt(brake, "dbt-owc"))))
    assert _checks(one_way, tmp_path, "owc") == _checks(_dbt(brake, "dbt-owc"), tmp_path, "owb")


@pytest.mark.parametrize("side", ["a", "b"])
def test_mesh_to_the_housing_holds_its_shaft(side: str) -> None:
    """A mesh side on the housing fixes the other shaft: the same as braking it always."""
    text, _ = gearsym.symbolic.topology.resolve("dbt")
    head, _, _ = text.partition("[[planetary]]")
    _, _, sets = text.partition(head)
    sets, _, _ = sets.partition("[elements]")
    head = head.replace("[shafts]", '[shafts]\nx = { inertia = "I_s" }')
    mesh = ('[[mesh]]\na = "housing"\nb = "x"\nratio = "beta1"\n' if side == "a" else
            '[[mesh]]\na = "x"\nb = "housing"\nratio = "beta1"\n')
    elements = ('[elements]\nB1 = { kind = "clutch", a = "x", b = "ring" }\n'
                'B2 = { kind = "brake", shaft = "sun" }\n')
    fixed = head + sets + mesh + elements + '[gears]\n1 = ["B1"]\n2 = ["B2"]\n'
    braked = (head + sets + elements + 'Bx = { kind = "brake", shaft = "x" }\n'
              '[gears]\n1 = ["Bx", "B1"]\n2 = ["Bx", "B2"]\n')
    _same_derivation(analyze(gearsym.parse(fixed)), analyze(gearsym.parse(braked)))
