"""gearsym's reduced models against the equations printed in the paper.

Oracles are transcribed by hand from ``/work/shared/paper/no-jerk-gearshift-limitations.tex``
(section 2: Eq:dct1, Eq:dct2, Eq:DBT_simp1, Eq:DBT_simp2, Eq:DBTcom1, Eq:DBTcom2; section
4.2.1 "Theorem 1 adaptation"), never copied from the engine's output.
"""

from __future__ import annotations

import pytest
import sympy as sp
from _analysis_cache import analysis

import gearsym
from gearsym.symbolic.model import T_m, T_o, X, Y, w_in, w_out

NAMES = ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8")


def zero(expr) -> bool:
    return sp.cancel(sp.together(expr)) == 0


def rhs(sm):
    """The C-form right-hand sides with X and Y written out in speeds and torques."""
    x, y = sm.xy()
    return tuple(e.xreplace({X: x, Y: y}) for e in sm.c_form())


# --------------------------------------------------------------------------------------------
# (a) dct, shift 1:2, against Eq:dct1 / Eq:dct2
#
#   I_m  w_m'   = -c_m w_m + T_m - T_1 - T_2                  (Eq:dct1)
#   I_out w_out' = -c_o w_out - T_o + i_1 T_1 + i_2 T_2       (Eq:dct2)
#
# so in C-form (X = -c_m w_m + T_m, Y = -c_o w_out - T_o, dct has no final drive):
#   C1 = 1, C2 = 0, C3 = -1, C4 = -1, C5 = 0, C6 = 1, C7 = i1, C8 = i2.
# --------------------------------------------------------------------------------------------


def test_dct_upshift_c_form_is_eq_dct1_dct2():
    top = gearsym.load("dct")
    s = top.symbols
    sm = gearsym.shift_model(top, "1:2")
    assert (sm.element_a, sm.element_b) == ("C1", "C2")
    paper = {"C1": 1, "C2": 0, "C3": -1, "C4": -1,
             "C5": 0, "C6": 1, "C7": s["i1"], "C8": s["i2"]}
    for name in NAMES:
        assert zero(sm.coefficients[name] - paper[name]), (name, sm.coefficients[name])

    # The whole equations, X and Y written out.
    T1, T2 = sm.T_A, sm.T_B
    eq1 = -s["c_m"] * w_in + T_m - T1 - T2
    eq2 = -s["c_o"] * w_out - T_o + s["i1"] * T1 + s["i2"] * T2
    got1, got2 = rhs(sm)
    assert zero(got1 - eq1)
    assert zero(got2 - eq2)


def test_dct_x_y_are_the_papers():
    top = gearsym.load("dct")
    s = top.symbols
    x, y = gearsym.shift_model(top, "1:2").xy()
    assert zero(x - (-s["c_m"] * w_in + T_m))
    assert zero(y - (-s["c_o"] * w_out - T_o))


# --------------------------------------------------------------------------------------------
# (b) dbt with I_r = I_s = 0, against Eq:DBT_simp1 / Eq:DBT_simp2
#
#   I_m  w_m'   = -c_m w_m + T_m + (1+b1)/(b1-b2) T_1 - b2 (1+b1)/(b1-b2) T_2
#   I_out w_out' = -c_o w_out - T_o/I_F + (1+b2)/(b2-b1) T_1 - b1 (1+b2)/(b2-b1) T_2
#
# T_1 is brake B1 (first gear, on the ring), T_2 brake B2 (second gear, on the sun).
# --------------------------------------------------------------------------------------------


def dbt_simplified_oracle(s):
    b1, b2 = s["beta1"], s["beta2"]
    return {"C1": sp.Integer(1), "C2": sp.Integer(0),
            "C3": (1 + b1) / (b1 - b2), "C4": -b2 * (1 + b1) / (b1 - b2),
            "C5": sp.Integer(0), "C6": sp.Integer(1),
            "C7": (1 + b2) / (b2 - b1), "C8": -b1 * (1 + b2) / (b2 - b1)}


@pytest.mark.parametrize("arch", ["dbt", "dbt-owc"])
def test_dbt_massless_ring_and_sun_is_eq_dbt_simp(arch):
    top = gearsym.load(arch)
    s = top.symbols
    sm = gearsym.shift_model(top, "1:2")
    assert (sm.element_a, sm.element_b) == ("B1", "B2")
    massless = {s["I_r"]: 0, s["I_s"]: 0}
    paper = dbt_simplified_oracle(s)
    for name in NAMES:
        full = sp.together(sm.coefficients[name])
        num, den = sp.fraction(full)
        # The limit is the plain substitution only where the denominator stays non-zero.
        assert not zero(den.xreplace(massless)), name
        assert zero(full.xreplace(massless) - paper[name]), (name, full.xreplace(massless))

    # Whole equations, with Y = -c_o w_out - T_o / I_F (final drive I_F).
    b1, b2 = s["beta1"], s["beta2"]
    T1, T2 = sm.T_A, sm.T_B
    eq1 = (-s["c_m"] * w_in + T_m + (1 + b1) / (b1 - b2) * T1
           - b2 * (1 + b1) / (b1 - b2) * T2)
    eq2 = (-s["c_o"] * w_out - T_o / s["I_F"] + (1 + b2) / (b2 - b1) * T1
           - b1 * (1 + b2) / (b2 - b1) * T2)
    got1, got2 = (e.xreplace(massless) for e in rhs(sm))
    assert zero(got1 - eq1)
    assert zero(got2 - eq2)


def test_dbt_y_carries_the_final_drive():
    top = gearsym.load("dbt")
    s = top.symbols
    x, y = gearsym.shift_model(top, "1:2").xy()
    assert zero(x - (-s["c_m"] * w_in + T_m))
    assert zero(y - (-s["c_o"] * w_out - T_o / s["I_F"]))


def test_dbt_full_model_is_coupled():
    """Eq:DBTcom1-2: with ring and sun inertia the motor equation sees the output (C2 != 0)."""
    sm = gearsym.shift_model("dbt", "1:2")
    assert not zero(sm.coefficients["C2"])
    assert not zero(sm.coefficients["C5"])


# --------------------------------------------------------------------------------------------
# (c) dbt total ratios. By hand from the planetary law w_s + b w_r = (1 + b) w_c:
#   gear 1 (B1 holds the ring, w_r = 0): w_s = (1+b1) w_in = (1+b2) w_out
#       -> w_in / w_out = (1+b2)/(1+b1) = 5/3 ; times I_F = 7.2 -> 12
#   gear 2 (B2 holds the sun, w_s = 0): b1 w_r = (1+b1) w_in, b2 w_r = (1+b2) w_out
#       -> w_in / w_out = b1 (1+b2) / (b2 (1+b1)) = 5/6 ; times 7.2 -> 6
# --------------------------------------------------------------------------------------------


def test_dbt_defaults_are_the_papers():
    top = gearsym.load("dbt")
    assert top.parameters["beta1"] == 2
    assert top.parameters["beta2"] == 4
    assert top.parameters["I_F"] == sp.Rational(36, 5)
    assert top.final_drive == top.symbols["I_F"]


def test_dbt_total_ratios_12_and_6():
    top = gearsym.load("dbt")
    s = top.symbols
    point = {s["beta1"]: 2, s["beta2"]: 4, s["I_F"]: sp.Rational(72, 10)}
    gears = {g.name: g.ratio for g in analysis("dbt").gears}
    total = {name: sp.cancel((r * top.final_drive).xreplace(point)) for name, r in gears.items()}
    assert total == {"1": 12, "2": 6}
    b1, b2 = s["beta1"], s["beta2"]
    assert zero(gears["1"] - (1 + b2) / (1 + b1))
    assert zero(gears["2"] - b1 * (1 + b2) / (b2 * (1 + b1)))
    # The public helper and the evaluator agree.
    assert gearsym.evaluate(gears["1"] * top.final_drive, top) == pytest.approx(12, abs=1e-12)
    assert gearsym.evaluate(gears["2"] * top.final_drive, top) == pytest.approx(6, abs=1e-12)


# --------------------------------------------------------------------------------------------
# (d) Section 4.2.1: -(C3 - C4 C7/C8) / (C1 - C4 C5/C8) = -(beta1 + 1)/beta1 for dbt, for
# every inertia (not only I_r = I_s = 0).
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("arch", ["dbt", "dbt-owc"])
def test_theorem1_adaptation_identity(arch):
    top = gearsym.load(arch)
    b1 = top.symbols["beta1"]
    C = gearsym.shift_model(top, "1:2").coefficients
    lhs = -(C["C3"] - C["C4"] * C["C7"] / C["C8"]) / (C["C1"] - C["C4"] * C["C5"] / C["C8"])
    assert zero(lhs - (-(b1 + 1) / b1))
    # ... and it is negative, as the paper needs, at defaults and at zero ring/sun inertia.
    assert gearsym.evaluate(lhs, top) < 0
    assert gearsym.evaluate(lhs, top, {"I_r": 0, "I_s": 0}) < 0


def test_theorem1_identity_is_inertia_free_numerically():
    """The same identity at scattered inertia values (guards against cancel() artefacts)."""
    top = gearsym.load("dbt")
    C = gearsym.shift_model(top, "1:2").coefficients
    lhs = -(C["C3"] - C["C4"] * C["C7"] / C["C8"]) / (C["C1"] - C["C4"] * C["C5"] / C["C8"])
    for I_r, I_s, I_m, I_out, beta1 in [(0.001, 2.0, 0.3, 0.05, 2), (5.0, 0.0, 1.0, 0.2, 3),
                                        (0.5, 0.7, 0.01, 9.0, 1.5)]:
        value = gearsym.evaluate(lhs, top, {"I_r": I_r, "I_s": I_s, "I_m": I_m,
                                            "I_out": I_out, "beta1": beta1})
        assert value == pytest.approx(-(beta1 + 1) / beta1, rel=1e-12)


# --------------------------------------------------------------------------------------------
# (e) The reverse shift 2:1 is the 1:2 model with T_A and T_B swapped: same mass matrix, so
# C1, C2, C5, C6 equal; C3 <-> C4 and C7 <-> C8.
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("arch", ["dct", "dct-owc", "dbt", "dbt-owc"])
def test_reverse_shift_swaps_elements(arch):
    shifts = analysis(arch).shifts
    up, down = shifts["1:2"], shifts["2:1"]
    assert (down.element_a, down.element_b) == (up.element_b, up.element_a)
    assert down.T_A == up.T_B and down.T_B == up.T_A
    swap = {"C1": "C1", "C2": "C2", "C3": "C4", "C4": "C3",
            "C5": "C5", "C6": "C6", "C7": "C8", "C8": "C7"}
    for name, other in swap.items():
        assert zero(down.coefficients[name] - up.coefficients[other]), name
    # The equations themselves are then the same in the element torques.
    for a, b in zip(rhs(up), rhs(down), strict=True):
        assert zero(a - b)


@pytest.mark.parametrize("arch", ["docs/topologies/simpson.toml",
                                  "docs/topologies/ravigneaux.toml"])
def test_reverse_shift_swaps_elements_in_docs_topologies(arch):
    shifts = analysis(arch).shifts
    swap = {"C1": "C1", "C2": "C2", "C3": "C4", "C4": "C3",
            "C5": "C5", "C6": "C6", "C7": "C8", "C8": "C7"}
    for name, sm in shifts.items():
        a, b = name.split(":")
        back = shifts[f"{b}:{a}"]
        assert (back.element_a, back.element_b) == (sm.element_b, sm.element_a)
        for c, other in swap.items():
            assert zero(back.coefficients[c] - sm.coefficients[other]), (name, c)
