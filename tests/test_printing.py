"""Printable closed forms (gearsym.symbolic.printing) and symbolic substitution
(gearsym.symbolic.subs, ``--subs``).

Oracles: the paper's Eq:DBT_simp1-2 (transcribed in test_paper_equations.py's comment, here
again by hand), its typesetting of names (I_\\mathrm{out}, \\beta_1, c_\\mathrm{m}), SymPy's own
``xreplace`` + ``cancel`` for substitutions, and a TeX engine for overfull boxes.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
import sympy as sp

import gearsym
from gearsym.cli import main
from gearsym.errors import GearsymError
from gearsym.symbolic import printing


def parse_expression(text: str, symbols: dict, _context: str) -> sp.Expr:
    """gearsym's own output read back (trusted text, so SymPy's parser; the whitelist parser
    caps expressions at 500 characters)."""
    return sp.parse_expr(text, local_dict=dict(symbols))


def run(capsys, *argv) -> str:
    assert main(list(argv)) == 0
    return capsys.readouterr().out


def test_names_are_typeset_as_the_paper_does():
    assert printing.latex_name("I_out") == r"I_{\mathrm{out}}"
    assert printing.latex_name("I_m") == r"I_{\mathrm{m}}"
    assert printing.latex_name("beta1") == r"\beta_1"
    assert printing.latex_name("c_m") == r"c_{\mathrm{m}}"
    assert printing.latex_name("w_in") == r"\omega_{\mathrm{in}}"
    assert printing.latex_name("i2") == "i_2"
    sm = gearsym.shift_model("dbt", "1:2")
    tex = printing.to_latex(sm.coefficients["C3"], printing.symbol_names(sm))
    assert r"\beta_1" in tex and r"I_{\mathrm{out}}" in tex and "beta1" not in tex


def test_text_prints_the_denominator_once_and_the_numerators_over_it(capsys):
    out = run(capsys, "coeffs", "dbt")
    top = gearsym.load("dbt")
    sm = gearsym.shift_model(top, "1:2")
    den = sp.fraction(sm.coefficients["C1"])[1]
    assert out.count("Delta =") == 1
    # Read the printed text back through the whitelist parser and compare with the model.
    blocks, current = {}, None
    for line in out.splitlines():
        if line.startswith(("  Delta = ", "C")) and " = " in line and not line.startswith(" " * 4):
            current, _, text = line.strip().partition(" = ")
            blocks[current] = text
        elif line.startswith("      ") and current:
            blocks[current] += " " + line.strip()
        elif line.startswith("    = "):
            current = None
    symbols = dict(top.symbols, Delta=sp.Symbol("Delta"))
    delta = parse_expression(blocks["Delta"], symbols, "test")
    assert sp.expand(delta - den) == 0
    for k, v in sm.coefficients.items():
        printed = parse_expression(blocks[k], symbols, "test").xreplace({symbols["Delta"]: den})
        assert sp.cancel(printed - v) == 0, k
    assert max(len(line) for line in out.splitlines()) <= 100


def test_latex_has_delta_once_x_y_and_the_papers_T1_T2(capsys):
    out = run(capsys, "coeffs", "dbt", "--format", "latex")
    assert out.count(r"\Delta &=") == 1
    assert r"X &= T_{\mathrm{m}} - c_{\mathrm{m}} \omega_{\mathrm{in}}" in out
    assert "Y &=" in out and r"\frac{T_{\mathrm{o}}}{I_{\mathrm{F}}}" in out
    assert "the paper's T_1" in out and "the paper's T_2" in out
    # Before: each full fraction in the align, the 30-term denominator eight times.
    full = sum(len(sp.latex(c)) for c in gearsym.shift_model("dbt").coefficients.values())
    assert len(out) < 0.6 * full
    out21 = run(capsys, "coeffs", "dbt", "--shift", "2:1", "--format", "latex")
    assert "T_off = T_{\\mathrm{B2}} (B2 off-going, the paper's T_2)" in out21


def test_json_keeps_full_forms_and_adds_the_shared_denominator(capsys):
    data = json.loads(run(capsys, "coeffs", "dbt", "--format", "json"))
    top = gearsym.load("dbt")
    s = {k: v for k, v in top.symbols.items()}
    den = parse_expression(data["common_denominator"]["expr"], s, "test")
    for k, c in data["coefficients"].items():
        full = parse_expression(c["expr"], s, "test")
        num = parse_expression(data["common_denominator"]["numerators"][k], s, "test")
        assert sp.cancel(full - num / den) == 0
    assert data["X"]["expr"] == "T_m - c_m*w_in"
    assert data["T_A"] == {"symbol": "T_B1", "element": "B1", "paper": "T_1", "slot": "T_off"}


DAMPED_RING = """
name = "dbt-damped"
final_drive = "I_F"
[parameters]
I_m = 0.3
I_out = 0.05
I_r = 0.03
I_s = 0.03
c_m = 0.02
c_o = 0.04
c_r = 0.01
beta1 = 2
beta2 = 4
I_F = 7.2
[shafts]
input  = { inertia = "I_m",   damping = "c_m", role = "input" }
output = { inertia = "I_out", damping = "c_o", role = "output" }
ring   = { inertia = "I_r", damping = "c_r" }
sun    = { inertia = "I_s" }
[[planetary]]
name = "P1"
sun = "sun"
ring = "ring"
carrier = "input"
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
[gears]
1 = ["B1"]
2 = ["B2"]
"""


def test_every_format_says_x_and_y_gain_the_damped_intermediate_shaft(capsys, tmp_path):
    path = tmp_path / "damped.toml"
    path.write_text(DAMPED_RING)
    # Independently: the ring turns at w_ring = a w_in + b w_out, so its damping c_r adds
    # -c_r a (a w_in + b w_out) to X.
    sm = gearsym.shift_model(str(path), "1:2")
    a, b = sm.speed["ring"]
    c_r, c_m = sm.topology.symbols["c_r"], sm.topology.symbols["c_m"]
    from gearsym.symbolic.model import T_m, w_in, w_out
    X_expected = T_m - c_m * w_in - c_r * a * (a * w_in + b * w_out)
    text = run(capsys, "coeffs", str(path))
    assert "include the damping of ring" in text
    tex = run(capsys, "coeffs", str(path), "--format", "latex")
    assert "damping of ring" in tex and r"c_{\mathrm{r}}" in tex.split("X &=")[1].split(r"\\")[0]
    data = json.loads(run(capsys, "coeffs", str(path), "--format", "json"))
    assert data["damped_intermediate_shafts"] == ["ring"]
    X = parse_expression(data["X"]["expr"], dict(sm.topology.symbols, T_m=T_m, w_in=w_in,
                                                 w_out=w_out), "test")
    assert sp.cancel(X - X_expected) == 0
    eq = json.loads(run(capsys, "equations", str(path), "--format", "json"))
    assert eq["c_form"]["damped_intermediate_shafts"] == ["ring"]


def _compile(tmp_path, body: str) -> str:
    (tmp_path / "body.tex").write_text(body)
    (tmp_path / "doc.tex").write_text(
        "\\documentclass[11pt]{article}\n\\usepackage{amsmath}\n\\begin{document}\n"
        "\\input{body}\n\\end{document}\n")
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "doc.tex"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    log = (tmp_path / "doc.log").read_text(errors="replace")
    assert proc.returncode == 0, log[-2000:]
    return log


@pytest.mark.skipif(shutil.which("pdflatex") is None,
                    reason="no TeX engine (apt-get install texlive-latex-base)")
@pytest.mark.parametrize("argv", [
    ("dbt",), ("dbt", "--shift", "2:1"), ("dct",), ("dbt-owc",),
    ("docs/topologies/ravigneaux.toml",), ("docs/topologies/zf8hp.toml",),
    ("dbt", "--subs", "I_r=0", "--subs", "I_s=0"),
])
def test_latex_compiles_without_overfull_boxes(capsys, tmp_path, argv):
    body = run(capsys, "coeffs", *argv, "--format", "latex")
    log = _compile(tmp_path, body)
    assert "Overfull" not in log, [ln for ln in log.splitlines() if "Overfull" in ln]


@pytest.mark.skipif(shutil.which("pdflatex") is None, reason="no TeX engine")
def test_the_overfull_check_can_fail(tmp_path):
    sm = gearsym.shift_model("dbt", "1:2")
    log = _compile(tmp_path, "\\begin{align}C_1 &= " + sp.latex(sm.coefficients["C1"])
                   + "\\end{align}")
    assert "Overfull" in log


# ---------------------------------------------------------------- substitution
def paper_dbt_simp(s):
    """Eq:DBT_simp1-2 as printed: C1 = C6 = 1, C2 = C5 = 0, C3 = (1+b1)/(b1-b2),
    C4 = -b2 (1+b1)/(b1-b2), C7 = (1+b2)/(b2-b1), C8 = -b1 (1+b2)/(b2-b1)."""
    b1, b2 = s["beta1"], s["beta2"]
    return {"C1": 1, "C2": 0, "C3": (1 + b1) / (b1 - b2), "C4": -b2 * (1 + b1) / (b1 - b2),
            "C5": 0, "C6": 1, "C7": (1 + b2) / (b2 - b1), "C8": -b1 * (1 + b2) / (b2 - b1)}


def test_subs_massless_ring_and_sun_prints_eq_dbt_simp(capsys):
    top = gearsym.load("dbt")
    paper = paper_dbt_simp(top.symbols)
    data = json.loads(run(capsys, "coeffs", "dbt", "--subs", "I_r=0", "--subs", "I_s=0",
                          "--format", "json"))
    assert data["substitutions"] == {"I_r": "0", "I_s": "0"}
    assert data["common_denominator"] is None  # the 30-term Delta is gone
    for k, c in data["coefficients"].items():
        got = parse_expression(c["expr"], top.symbols, "test")
        assert sp.cancel(got - paper[k]) == 0, (k, c["expr"])
        assert c["value"] == pytest.approx(float(sp.sympify(paper[k]).xreplace(
            {top.symbols["beta1"]: 2, top.symbols["beta2"]: 4})))
    text = run(capsys, "coeffs", "dbt", "--subs", "I_r=0", "--subs", "I_s=0")
    assert "C1 = 1\n" in text and "Delta" not in text and "substituted: I_r = 0" in text
    eq = run(capsys, "equations", "dbt", "--subs", "I_r=0", "--subs", "I_s=0")
    assert "C2 = 0" in eq and "I_r" not in eq.split("Vehicle")[0].split("substituted")[1][12:]


def test_subs_of_an_expression_is_substitute_then_cancel(capsys):
    top = gearsym.load("dbt")
    s = top.symbols
    sm = gearsym.shift_model(top, "1:2")
    data = json.loads(run(capsys, "coeffs", "dbt", "--subs", "beta2=2*beta1",
                          "--format", "json"))
    for k, v in sm.coefficients.items():
        expected = sp.cancel(v.xreplace({s["beta2"]: 2 * s["beta1"]}))
        got = parse_expression(data["coefficients"][k]["expr"], s, "test")
        assert "beta2" not in data["coefficients"][k]["expr"]
        assert sp.cancel(got - expected) == 0, k


def test_api_substitutes_by_name():
    top = gearsym.load("dbt")
    C3 = gearsym.shift_model(top, "1:2").coefficients["C3"]
    assert C3.subs({"I_r": 0}) == C3  # the trap: a plain Symbol('I_r') matches nothing
    b1, b2 = top.symbols["beta1"], top.symbols["beta2"]
    got = gearsym.substitute(C3, top, {"I_r": 0, "I_s": 0})
    assert sp.cancel(got - (1 + b1) / (b1 - b2)) == 0
    assert gearsym.substitute(C3, "dbt", {"I_s": "I_r"}).free_symbols == C3.free_symbols - {
        top.symbols["I_s"]}
    assert C3.subs({top.symbols["I_r"]: 0}) != C3  # top.symbols is the documented way


@pytest.mark.parametrize("item, message", [
    ("I_rr=0", "did you mean 'I_r'"),
    ("I_r=__import__('os')", "not allowed"),
    ("I_r=foo", "not declared"),
    ("I_r", "expected NAME=EXPRESSION"),
])
def test_bad_subs_exit_2_with_a_reason(capsys, item, message):
    assert main(["coeffs", "dbt", "--subs", item]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_subs_that_zeroes_the_denominator_is_refused():
    top = gearsym.load("dct")
    sm = gearsym.shift_model(top, "1:2")
    with pytest.raises(GearsymError, match="limit"):
        gearsym.substitute(sm.coefficients["C3"] / top.symbols["i1"], top, {"i1": 0})
