"""Planet inertia (issue 20.10): a simple set's ``planet_inertia`` and ``planets`` add the
planets' spin energy to the reduced model. With zero inertia the equations are today's
exactly; with a value, the mass matrix and the C-form are those of an independent Lagrangian
written here: the kinetic energy of every body in the two free speeds, the planet's spin from
its two meshes (Willis), and M = the Hessian of the energy."""

from __future__ import annotations

import pytest
import sympy as sp

from gearsym.errors import GearsymError
from gearsym.symbolic.model import analyze
from gearsym.symbolic.topology import parse

BASE = """
name = "planets"
final_drive = "i_fd"
[parameters]
I_m = 0.3
I_out = 0.05
I_r = 0.03
I_p = 0.002
c_m = 0.02
c_o = 0.04
beta = 2.2
i_fd = 6.0
[shafts]
input  = { inertia = "I_m",   damping = "c_m", role = "input" }
output = { inertia = "I_out", damping = "c_o", role = "output" }
ring   = { inertia = "I_r" }
[[planetary]]
name = "P1"
sun = "input"
ring = "ring"
carrier = "output"
ratio = "beta"
%s
[elements]
B1 = { kind = "brake", shaft = "ring" }
C2 = { kind = "clutch", a = "input", b = "output" }
[gears]
1 = ["B1"]
2 = ["C2"]
"""


def _model(extra: str):
    top = parse(BASE % extra, "planets.toml")
    return top, analyze(top).shift("1:2")


def test_zero_planet_inertia_gives_todays_equations_exactly():
    _, today = _model("")
    _, zero = _model('planet_inertia = "0"\nplanets = 3')
    assert zero.mass_matrix == today.mass_matrix
    assert zero.damping_matrix == today.damping_matrix
    assert zero.element_matrix == today.element_matrix
    assert zero.coefficients == today.coefficients


def test_planet_inertia_against_an_independent_lagrangian():
    top, sm = _model('planet_inertia = "I_p"\nplanets = 3')
    S = top.symbols
    I_m, I_out, I_r, I_p, beta = (S[k] for k in ("I_m", "I_out", "I_r", "I_p", "beta"))
    w_in, w_out = sp.symbols("w_in w_out", real=True)
    # Free speeds: sun = input, carrier = output. The ring from the set's Willis equation
    # w_s - w_c = -beta (w_r - w_c); each planet (z_p teeth, z_r = z_s + 2 z_p) meshes the
    # sun outside, w_p - w_c = -(z_s / z_p)(w_s - w_c) = -(2 / (beta - 1))(w_s - w_c).
    w_r = w_out - (w_in - w_out) / beta
    w_p = w_out - 2 / (beta - 1) * (w_in - w_out)
    # The same planet speed from its ring mesh (inside): w_p - w_c = (z_r / z_p)(w_r - w_c).
    assert sp.simplify(w_p - (w_out + 2 * beta / (beta - 1) * (w_r - w_out))) == 0
    energy = (I_m * w_in**2 + I_out * w_out**2 + I_r * w_r**2 + 3 * I_p * w_p**2) / 2
    q = (w_in, w_out)
    M = sp.Matrix(2, 2, lambda i, j: sp.diff(energy, q[i], q[j]))
    assert sp.simplify(sm.mass_matrix - M) == sp.zeros(2, 2)
    # C-form: [[C1, C2], [C5, C6]] = diag(I_in, I_out) M^-1; [C3 C4; C7 C8] = diag M^-1 B.
    Minv = M.inv()
    scale = sp.diag(I_m, I_out)
    C = sm.coefficients
    got = sp.Matrix([[C["C1"], C["C2"]], [C["C5"], C["C6"]]])
    assert sp.simplify(got - scale * Minv) == sp.zeros(2, 2)
    got_b = sp.Matrix([[C["C3"], C["C4"]], [C["C7"], C["C8"]]])
    assert sp.simplify(got_b - scale * Minv * sm.element_matrix) == sp.zeros(2, 2)
    # and the planets do change the model
    _, today = _model("")
    assert sp.simplify(sm.mass_matrix - today.mass_matrix) != sp.zeros(2, 2)


@pytest.mark.parametrize("extra, words", [
    ('planet_inertia = "-1"', "must not be negative"),
    ('planet_inertia = "I_p"\nplanets = 0', "whole number from 1 to 64"),
    ('planet_inertia = "I_p"\nplanets = 2.5', "whole number from 1 to 64"),
])
def test_bad_planets_are_refused(extra, words):
    with pytest.raises(GearsymError, match=words):
        _model(extra)


DOUBLE = """
name = "double"
[parameters]
I_m = 0.3
I_out = 0.05
I_c = 0.04
I_i = 0.001
I_o = 0.0015
c_m = 0.02
c_o = 0.04
[shafts]
input   = { inertia = "I_m",   damping = "c_m", role = "input" }
output  = { inertia = "I_out", damping = "c_o", role = "output" }
carrier = { inertia = "I_c" }
[[planetary]]
name = "P1"
type = "double-pinion"
sun = "input"
ring = "output"
carrier = "carrier"
teeth = { sun = 30, ring = 66 }
%s
[elements]
B1 = { kind = "brake", shaft = "carrier" }
C2 = { kind = "clutch", a = "input", b = "output" }
[gears]
1 = ["B1"]
2 = ["C2"]
"""


def test_double_pinion_planets_against_an_independent_lagrangian():
    """Sun -> inner pinion (18 teeth) -> outer pinion (20) -> ring, 4 pairs; free speeds sun
    (input) and ring (output); the carrier from the double-pinion Willis equation."""
    extra = ('planet_inertia = { inner = "I_i", outer = "I_o" }\nplanets = 4\n'
             "planet_teeth = { inner = 18, outer = 20 }")
    top = parse(DOUBLE % extra, "double.toml")
    sm = analyze(top).shift("1:2")
    S = top.symbols
    I_m, I_out, I_c, I_i, I_o = (S[k] for k in ("I_m", "I_out", "I_c", "I_i", "I_o"))
    w_s, w_r = sp.symbols("w_s w_r", real=True)
    z_s, z_r, z_i, z_o = 30, 66, 18, 20
    # Willis (double pinion): w_s - w_c = (z_r / z_s)(w_r - w_c)
    beta = sp.Rational(z_r, z_s)
    w_c = (beta * w_r - w_s) / (beta - 1)
    w_i = w_c - sp.Rational(z_s, z_i) * (w_s - w_c)     # sun outside the inner pinion
    w_o = w_c - sp.Rational(z_i, z_o) * (w_i - w_c)     # inner outside the outer pinion
    assert sp.simplify((w_o - w_c) - sp.Rational(z_r, z_o) * (w_r - w_c)) == 0  # ring mesh
    energy = (I_m * w_s**2 + I_out * w_r**2 + I_c * w_c**2
              + 4 * (I_i * w_i**2 + I_o * w_o**2)) / 2
    q = (w_s, w_r)
    M = sp.Matrix(2, 2, lambda i, j: sp.diff(energy, q[i], q[j]))
    assert sp.simplify(sm.mass_matrix - M) == sp.zeros(2, 2)
    C = sm.coefficients
    scale = sp.diag(I_m, I_out)
    got = sp.Matrix([[C["C1"], C["C2"], C["C3"], C["C4"]], [C["C5"], C["C6"], C["C7"], C["C8"]]])
    want = scale * M.inv() * sp.Matrix.hstack(sp.eye(2), sm.element_matrix)
    assert sp.simplify(got - want) == sp.zeros(2, 4)
    plain = analyze(parse(DOUBLE % "", "double.toml")).shift("1:2")
    zero = analyze(parse(DOUBLE % extra.replace('"I_i"', '"0"').replace('"I_o"', '"0"'),
                         "double.toml")).shift("1:2")
    assert zero.coefficients == plain.coefficients and zero.mass_matrix == plain.mass_matrix


@pytest.mark.parametrize("extra, words", [
    ('planet_inertia = "I_i"', "is a table { inner = EXPR, outer = EXPR }"),
    ('planet_inertia = { inner = "I_i", outer = "I_o" }', "needs its tooth counts"),
    ('planet_inertia = { inner = "I_i", outer = "I_o" }\n'
     'planet_teeth = { inner = 18, outer = -2 }', "needs its tooth counts"),
])
def test_double_pinion_planets_need_their_teeth(extra, words):
    with pytest.raises(GearsymError, match=words):
        parse(DOUBLE % extra, "double.toml")


def test_a_simple_sets_planets_follow_from_its_ratio():
    with pytest.raises(GearsymError, match="planet_teeth is for double-pinion sets"):
        _model('planet_inertia = "I_p"\nplanet_teeth = { inner = 18, outer = 20 }')
