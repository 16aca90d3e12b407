"""Free names (format v2, issue 8.5): any identifier is a valid name, Python and C keywords
and SymPy's special names included, and none of them changes a derivation.

Each case renames every parameter, shaft, planetary set and element of a file to such names
(``lambda``, ``class``, ``int``, a Ravigneaux set ``long``, ``I``, ``E``, ``pi``, ``S``, ``N``,
``zoo``, ``oo``, ``nan``, ...; also ``X``, ``t``, ``T_m``, ``w_in``, the model's own variable
names, and elements ``m`` and ``o`` whose torques are ``T_m`` and ``T_o``), derives both
files and compares after mapping the symbols back: ratios, matrices, forcing and C1..C8 must
be the same rational functions.
"""

from __future__ import annotations

import io
import json
import re
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import sympy as sp

import gearsym
from gearsym import cli
from gearsym.symbolic.model import analyze, element_torque
from gearsym.symbolic.topology import resolve

sys.path.insert(0, str(Path(__file__).resolve().parent))
import topogen  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ["dbt", "dct-owc", str(ROOT / "docs" / "topologies" / "ravigneaux.toml")]

KEYWORDS = {
    "parameters": ["lambda", "class", "int", "I", "E", "pi", "S", "N", "beta", "gamma", "zoo",
                   "oo", "nan", "Q", "X", "t", "T_m", "T_o", "w_in", "None", "True", "def2"],
    "shafts": ["def", "static", "if", "Y", "double", "float", "return", "w_out", "while"],
    "planetary": ["long", "short", "struct", "import"],
    "elements": ["m", "o", "for", "switch", "goto", "yield", "is"],
}
# SymPy's special names and the model's own, none a keyword of Python or C: generated code
# needs no mangling for these, so `check` runs on them in this branch.
SPECIAL = {
    "parameters": ["I", "E", "pi", "S", "N", "oo", "zoo", "nan", "Q", "beta", "gamma", "X",
                   "t", "T_m", "T_o", "w_in", "Y", "O", "C1", "F"],
    "shafts": ["Symbol", "Integer", "w_out", "Float", "Rational"],
    "planetary": ["Ravigneaux", "Pow", "Mul", "Add"],
    "elements": ["m", "o", "Abs", "sin", "exp"],
}


def _rename(text: str, pools: dict[str, list[str]]) -> tuple[str, dict[str, str]]:
    """The file with every declared name replaced from ``pools``, and the map new -> old."""
    data = tomllib.loads(text)
    taken = set()
    for key in ("parameters", "shafts", "elements"):
        taken |= set(data.get(key, {}))
    taken |= {p.get("name", "") for p in data.get("planetary", [])}
    new: dict[str, str] = {}
    for category in ("parameters", "shafts", "planetary", "elements"):
        if category == "planetary":
            names = [p.get("name", f"P{i + 1}") for i, p in enumerate(data.get("planetary", []))]
        else:
            names = list(data.get(category, {}))
        pool = [n for n in pools[category] if n not in taken and n not in new.values()]
        assert len(pool) >= len(names), category
        new.update(zip(names, pool))

    def expr(value):  # an expression: rename the parameter names in it
        if isinstance(value, str):
            return re.sub(r"[A-Za-z_]\w*", lambda m: new.get(m[0], m[0]), value)
        return value

    out = dict(data)
    out["parameters"] = {new[k]: v for k, v in data.get("parameters", {}).items()}
    if "final_drive" in data:
        out["final_drive"] = expr(data["final_drive"])
    out["shafts"] = {new[k]: {f: (v if f == "role" else expr(v)) for f, v in spec.items()}
                     for k, spec in data["shafts"].items()}
    planetary = []
    for i, p in enumerate(data.get("planetary", [])):
        q = {**p, "name": new[p.get("name", f"P{i + 1}")]}
        for member in ("sun", "ring", "carrier"):
            q[member] = new[p[member]]
        if "ratio" in p:
            q["ratio"] = expr(p["ratio"])
        planetary.append(q)
    if planetary:
        out["planetary"] = planetary
    if "mesh" in data:
        out["mesh"] = [{"a": new[m["a"]], "b": new[m["b"]], "ratio": expr(m["ratio"])}
                       for m in data["mesh"]]
    out["elements"] = {new[k]: {f: (v if f == "kind" else new[v]) for f, v in spec.items()}
                       for k, spec in data["elements"].items()}
    out["gears"] = {g: [new[e] for e in engaged] for g, engaged in data["gears"].items()}
    return topogen.dump(out), {v: k for k, v in new.items()}


def _back(renamed: gearsym.Topology, plain: gearsym.Topology, old: dict[str, str]) -> dict:
    """Symbols of the renamed file -> the plain file's: parameters and element torques."""
    back = {renamed.symbols[n]: plain.symbols[old[n]] for n in renamed.symbols}
    for e in renamed.elements:
        back[element_torque(e.name)] = element_torque(old[e.name])
    return back


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.cancel(a - b) == 0


@pytest.mark.parametrize("pools", [KEYWORDS, SPECIAL], ids=["keywords", "sympy-special"])
@pytest.mark.parametrize("source", SOURCES, ids=lambda s: Path(s).stem)
def test_renamed_file_derives_the_same(source: str, pools: dict) -> None:
    text, _ = resolve(source)
    renamed_text, old = _rename(text, pools)
    plain, renamed = gearsym.parse(text), gearsym.parse(renamed_text, "<renamed>")
    assert set(renamed.symbols) <= set(pools["parameters"])
    assert all(type(s) is not sp.Symbol for s in renamed.symbols.values())
    back = _back(renamed, plain, old)
    a, b = analyze(plain), analyze(renamed)
    for ga, gb in zip(a.gears, b.gears, strict=True):
        assert ga.name == gb.name
        assert _same(gb.ratio.xreplace(back), ga.ratio)
    assert list(a.shifts) == list(b.shifts)
    for name, sa in a.shifts.items():
        sb = b.shifts[name]
        assert old[sb.element_a] == sa.element_a and old[sb.element_b] == sa.element_b
        for k, v in sa.coefficients.items():
            assert _same(sb.coefficients[k].xreplace(back), v), (name, k)
        for ma, mb in ((sa.mass_matrix, sb.mass_matrix), (sa.damping_matrix, sb.damping_matrix),
                       (sa.element_matrix, sb.element_matrix)):
            assert all(_same(y.xreplace(back), x) for x, y in zip(ma, mb, strict=True))
        # The forcing mixes parameters with T_m, T_o, w_in and the element torques: a name
        # clash would show here.
        for fa, fb in zip(sa.forcing(), sb.forcing(), strict=True):
            assert _same(fb.xreplace(back), fa), name
        for fa, fb in zip(sa.c_form(), sb.c_form(), strict=True):
            assert _same(fb.xreplace(back), fa), name


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("pools", [KEYWORDS, SPECIAL], ids=["keywords", "sympy-special"])
def test_ratios_and_coeffs_json_on_renamed_file(tmp_path: Path, pools: dict) -> None:
    text, _ = resolve("dbt")
    renamed_text, _ = _rename(text, pools)
    (tmp_path / "plain.toml").write_text(text, encoding="utf-8")
    (tmp_path / "renamed.toml").write_text(renamed_text, encoding="utf-8")
    answers = {}
    for tag in ("plain", "renamed"):
        path = str(tmp_path / f"{tag}.toml")
        rc, out, err = _run(["ratios", path, "--format", "json"])
        assert rc == 0, err
        ratios = json.loads(out)
        coeffs = []
        for shift in ratios["shifts"]:
            rc, out, err = _run(["coeffs", path, "--shift", shift, "--format", "json"])
            assert rc == 0, err
            coeffs.append(json.loads(out))
        answers[tag] = (ratios, coeffs)
    (ra, ca), (rb, cb) = answers["plain"], answers["renamed"]
    assert [g["ratio"] for g in ra["gears"]] == pytest.approx([g["ratio"] for g in rb["gears"]],
                                                              rel=1e-12)
    assert ra["final_drive"] == pytest.approx(rb["final_drive"], rel=1e-12)
    for a, b in zip(ca, cb, strict=True):
        for k in a["coefficients"]:
            assert a["coefficients"][k]["value"] == pytest.approx(
                b["coefficients"][k]["value"], rel=1e-12, abs=1e-15)


def _close(a: object, b: object) -> None:
    """The same JSON up to float round-off (renamed symbols print and group differently)."""
    if isinstance(a, dict):
        assert set(a) == set(b)
        for k in a:
            _close(a[k], b[k])
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _close(x, y)
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12)
    else:
        assert a == b


def _check_json(path: Path, out_dir: Path) -> list[dict]:
    rc, _, err = _run(["derive", str(path), "--out", str(out_dir)])
    assert rc == 0, err
    answers = []
    for shift in ("1:2", "2:1"):
        rc, out, err = _run(["check", str(out_dir), "--shift", shift, "--speed", "40",
                             "--accel", "1.0", "--format", "json"])
        assert rc == 0, err
        answer = json.loads(out)
        # The parameters used carry the file's own names: compare their values, in order.
        answer["parameters"]["topology"] = list(answer["parameters"]["topology"].values())
        answers.append(answer)
    return answers


def test_check_on_sympy_special_names(tmp_path: Path) -> None:
    text, _ = resolve("dbt")
    renamed_text, old = _rename(text, SPECIAL)
    (tmp_path / "plain.toml").write_text(text, encoding="utf-8")
    (tmp_path / "renamed.toml").write_text(renamed_text, encoding="utf-8")
    plain = _check_json(tmp_path / "plain.toml", tmp_path / "plain")
    renamed = _check_json(tmp_path / "renamed.toml", tmp_path / "renamed")
    _close(plain, renamed)


def test_check_on_keyword_names(tmp_path: Path) -> None:
    text, _ = resolve("dbt")
    renamed_text, _ = _rename(text, KEYWORDS)
    (tmp_path / "plain.toml").write_text(text, encoding="utf-8")
    (tmp_path / "renamed.toml").write_text(renamed_text, encoding="utf-8")
    _close(_check_json(tmp_path / "plain.toml", tmp_path / "plain"),
           _check_json(tmp_path / "renamed.toml", tmp_path / "renamed"))


def test_special_names_are_symbols_not_constants(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every name becomes a real symbol by construction, never by parsing it: sympify and
    parse_expr refuse during the parse, and I, E, pi, oo, zoo, nan stay symbols."""
    import sympy.parsing.sympy_parser

    def refuse(*args, **kwargs):
        raise AssertionError("sympify or parse_expr was called")

    text, _ = resolve("dbt")
    renamed_text, old = _rename(text, SPECIAL)
    monkeypatch.setattr(sp, "sympify", refuse)
    monkeypatch.setattr(sympy.parsing.sympy_parser, "parse_expr", refuse)
    top = gearsym.parse(renamed_text, "<renamed>")
    for name in ("I", "E", "pi", "oo", "zoo", "nan", "S", "N"):
        s = top.symbols[name]
        assert s.is_Symbol and s.name == name and not s.is_number and s.is_real, name
        assert s not in (sp.I, sp.E, sp.pi, sp.oo, sp.zoo, sp.nan)
    new = {v: k for k, v in old.items()}
    assert top.final_drive == top.symbols[new["I_F"]]  # the parameter, not a constant
