"""Gear ratios (omega_in / omega_out) against hand derivations and published values.

Planetary laws (format page, Kinematics), beta = ring teeth / sun teeth:
    simple set:        w_s + beta w_r = (1 + beta) w_c
    double-pinion set: w_s - beta w_r = (1 - beta) w_c
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
import sympy as sp
from _analysis_cache import analysis

import gearsym

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DOCS = Path(__file__).resolve().parent.parent / "docs" / "topologies"
SIMPSON, RAVIGNEAUX, ZF8HP = (DOCS / f"{n}.toml" for n in ("simpson", "ravigneaux", "zf8hp"))


def ratios(path: str) -> dict[str, sp.Expr]:
    return {g.name: g.ratio for g in analysis(path).gears}


def raw(path: Path) -> dict:
    return tomllib.loads(path.read_text(encoding="utf-8"))


def planetary(data: dict, name: str) -> dict:
    (p,) = [p for p in data["planetary"] if p["name"] == name]
    return p


def beta_of(data: dict, name: str) -> sp.Rational:
    teeth = planetary(data, name)["teeth"]
    return sp.Rational(teeth["ring"], teeth["sun"])


def zero(e) -> bool:
    return sp.cancel(sp.together(e)) == 0


# --------------------------------------------------------------------------------------------
# Simpson: front set (sun, ring = front_ring, carrier = output), rear set (sun, ring = output,
# carrier = rear_carrier); common sun. bf, br = ring/sun of the front and rear sets.
#
#   1st, CF (input = front ring) + BLR (rear carrier = 0):
#       rear:  w_s + br w_out = 0                  -> w_s = -br w_out
#       front: w_s + bf w_in = (1 + bf) w_out      -> bf w_in = (1 + bf + br) w_out
#       ratio = (1 + bf + br) / bf
#   2nd, CF + B2 (sun = 0):
#       front: bf w_in = (1 + bf) w_out            -> ratio = (1 + bf) / bf
#   3rd, CF + CR (input = front ring = sun): the front set turns as a block -> ratio = 1
#   R,   CR (input = sun) + BLR (rear carrier = 0):
#       rear:  w_in + br w_out = 0                 -> ratio = -br
# --------------------------------------------------------------------------------------------


def simpson_by_hand(bf, br):
    return {"1": (1 + bf + br) / bf, "2": (1 + bf) / bf, "3": sp.Integer(1), "R": -br}


def test_simpson_connections_are_the_ones_derived():
    data = raw(SIMPSON)
    front, rear = planetary(data, "front"), planetary(data, "rear")
    assert (front.get("type", "simple"), front["sun"], front["ring"], front["carrier"]) == (
        "simple", "sun", "front_ring", "output")
    assert (rear.get("type", "simple"), rear["sun"], rear["ring"], rear["carrier"]) == (
        "simple", "sun", "output", "rear_carrier")
    el = data["elements"]
    assert (el["CF"]["a"], el["CF"]["b"]) == ("input", "front_ring")
    assert (el["CR"]["a"], el["CR"]["b"]) == ("input", "sun")
    assert el["B2"]["shaft"] == "sun" and el["BLR"]["shaft"] == "rear_carrier"
    assert data["shafts"]["input"]["role"] == "input"
    assert data["shafts"]["output"]["role"] == "output"
    assert data["gears"] == {"1": ["CF", "BLR"], "2": ["CF", "B2"], "3": ["CF", "CR"],
                             "R": ["CR", "BLR"]}


def test_simpson_ratios():
    data = raw(SIMPSON)
    hand = simpson_by_hand(beta_of(data, "front"), beta_of(data, "rear"))
    got = ratios(str(SIMPSON))
    assert list(got) == list(hand)
    for gear, r in hand.items():
        assert got[gear] == r, (gear, got[gear], r)
    # With 30/72 teeth: 29/12, 17/12, 1, -12/5 (2.417, 1.417, 1, -2.4).
    assert [round(float(got[g]), 3) for g in "123R"] == [2.417, 1.417, 1.0, -2.4]


# --------------------------------------------------------------------------------------------
# Ravigneaux: short-pinion (double-pinion) set: sun = small_sun, ring = output, carrier;
# long-pinion (simple) set: sun = large_sun, ring = output, carrier. bs, bl = ring/sun.
#
#   1st, C_fwd (input = small sun) + B_LR (carrier = 0):
#       double: w_in - bs w_out = 0                       -> ratio = bs
#   2nd, C_fwd + B_24 (large sun = 0):
#       simple: bl w_out = (1 + bl) w_c                   -> w_c = bl / (1 + bl) w_out
#       double: w_in = bs w_out + (1 - bs) w_c
#             = w_out (bs (1 + bl) + (1 - bs) bl) / (1 + bl)
#       ratio = (bs + bl) / (1 + bl)
#   3rd, C_fwd + C_dir (input = small sun = carrier):
#       double: w_in - bs w_out = (1 - bs) w_in -> bs w_in = bs w_out -> ratio = 1
#   4th, C_dir (input = carrier) + B_24 (large sun = 0):
#       simple: bl w_out = (1 + bl) w_in                  -> ratio = bl / (1 + bl)
#   R,   C_rev (input = large sun) + B_LR (carrier = 0):
#       simple: w_in + bl w_out = 0                       -> ratio = -bl
# --------------------------------------------------------------------------------------------


def ravigneaux_by_hand(bs, bl):
    return {"1": bs, "2": (bs + bl) / (1 + bl), "3": sp.Integer(1), "4": bl / (1 + bl),
            "R": -bl}


def test_ravigneaux_connections_are_the_ones_derived():
    data = raw(RAVIGNEAUX)
    short, long_ = planetary(data, "short_pinion"), planetary(data, "long_pinion")
    assert (short["type"], short["sun"], short["ring"], short["carrier"]) == (
        "double-pinion", "small_sun", "output", "carrier")
    assert (long_.get("type", "simple"), long_["sun"], long_["ring"], long_["carrier"]) == (
        "simple", "large_sun", "output", "carrier")
    el = data["elements"]
    assert (el["C_fwd"]["a"], el["C_fwd"]["b"]) == ("input", "small_sun")
    assert (el["C_dir"]["a"], el["C_dir"]["b"]) == ("input", "carrier")
    assert (el["C_rev"]["a"], el["C_rev"]["b"]) == ("input", "large_sun")
    assert el["B_24"]["shaft"] == "large_sun" and el["B_LR"]["shaft"] == "carrier"
    assert data["gears"] == {"1": ["C_fwd", "B_LR"], "2": ["C_fwd", "B_24"],
                             "3": ["C_fwd", "C_dir"], "4": ["C_dir", "B_24"],
                             "R": ["C_rev", "B_LR"]}


def test_ravigneaux_ratios():
    data = raw(RAVIGNEAUX)
    hand = ravigneaux_by_hand(beta_of(data, "short_pinion"), beta_of(data, "long_pinion"))
    got = ratios(str(RAVIGNEAUX))
    assert list(got) == list(hand)
    for gear, r in hand.items():
        assert got[gear] == r, (gear, got[gear], r)


# --------------------------------------------------------------------------------------------
# ZF 8HP: the published ratios.
# --------------------------------------------------------------------------------------------

ZF8HP_PUBLISHED = {"1": 4.696, "2": 3.130, "3": 2.104, "4": 1.667, "5": 1.285, "6": 1.000,
                   "7": 0.839, "8": 0.667, "R": -3.297}


def test_zf8hp_published_ratios():
    got = ratios(str(ZF8HP))
    assert list(got) == list(ZF8HP_PUBLISHED)
    for gear, published in ZF8HP_PUBLISHED.items():
        assert round(float(got[gear]), 3) == pytest.approx(published, abs=1e-9), gear


def test_zf8hp_ratios_by_hand_for_a_few_gears():
    """Three gears derived by hand from the file's connections (P1..P4 simple sets).

    P1: sun s12, ring r1, carrier c1r4;  P2: sun s12, ring r2s3, carrier input;
    P3: sun r2s3, ring r3s4, carrier c3; P4: sun r3s4, ring c1r4, carrier output.
    6th, C + D + E: C joins input and r3s4, D c3 and output, E c3 and r2s3. Then P3 has
        carrier c3 = output and sun r2s3 = c3 = output, so P3 turns as a block: r3s4 = output;
        and r3s4 = input (C), so input = output -> ratio 1.
    8th, A + D + E: s12 = 0; P3 and c3 = output = r2s3 as above, so r2s3 = output. P2:
        b2 w_r2s3 = (1 + b2) w_in -> ratio = b2 / (1 + b2).
    1st, A + B + C: s12 = 0 and r1 = 0, so P1 holds c1r4 = 0; C: r3s4 = input. P4 with its
        ring held: w_in = (1 + b4) w_out -> ratio = 1 + b4.
    """
    data = raw(ZF8HP)
    b2, b4 = beta_of(data, "P2"), beta_of(data, "P4")
    got = ratios(str(ZF8HP))
    assert got["6"] == 1
    assert got["8"] == b2 / (1 + b2)
    assert got["1"] == 1 + b4


# --------------------------------------------------------------------------------------------
# The same ratios when the files give `ratio = "beta_<set>"` parameters instead of `teeth`.
# --------------------------------------------------------------------------------------------

TEETH = re.compile(r"teeth\s*=\s*\{\s*sun\s*=\s*(\d+)\s*,\s*ring\s*=\s*(\d+)\s*\}")


def with_beta_parameters(path: Path, keep_gears: list[str] | None = None):
    """The file's text with every `teeth = {...}` turned into `ratio = "beta_<set>"`.

    Returns (topology, {beta symbol: exact ring/sun}). ``keep_gears`` keeps only those gears.
    """
    text = path.read_text(encoding="utf-8")
    pieces = text.split("[[planetary]]")
    exact, params = {}, []
    for i, piece in enumerate(pieces[1:], start=1):
        name = re.search(r'^name\s*=\s*"(\w+)"', piece, re.M).group(1)
        m = TEETH.search(piece)
        sun, ring = int(m.group(1)), int(m.group(2))
        exact[f"beta_{name}"] = sp.Rational(ring, sun)
        params.append(f"beta_{name} = {ring / sun!r}")
        pieces[i] = piece.replace(m.group(0), f'ratio = "beta_{name}"')
    text = "[[planetary]]".join(pieces)
    assert "teeth" not in text.split("[gears]")[0].split("[parameters]")[1]
    text = text.replace("[parameters]\n", "[parameters]\n" + "\n".join(params) + "\n", 1)
    if keep_gears is not None:
        head, gears = text.split("[gears]\n")
        kept = [line for line in gears.splitlines()
                if line.split("=")[0].strip() in keep_gears]
        text = head + "[gears]\n" + "\n".join(kept) + "\n"
    top = gearsym.parse(text, f"{path.name} (beta parameters)")
    return top, {top.symbols[k]: v for k, v in exact.items()}


def test_simpson_with_beta_parameters():
    top, exact = with_beta_parameters(SIMPSON)
    bf, br = top.symbols["beta_front"], top.symbols["beta_rear"]
    got = gearsym.ratios(top)
    hand = simpson_by_hand(bf, br)
    teeth = ratios(str(SIMPSON))
    for gear in teeth:
        assert zero(got[gear] - hand[gear]), gear        # the formula, symbolically
        assert got[gear].xreplace(exact) == teeth[gear]  # and the same numbers


def test_ravigneaux_with_beta_parameters():
    top, exact = with_beta_parameters(RAVIGNEAUX)
    bs, bl = top.symbols["beta_short_pinion"], top.symbols["beta_long_pinion"]
    got = gearsym.ratios(top)
    hand = ravigneaux_by_hand(bs, bl)
    teeth = ratios(str(RAVIGNEAUX))
    for gear in teeth:
        assert zero(got[gear] - hand[gear]), gear
        assert got[gear].xreplace(exact) == teeth[gear]


def test_zf8hp_with_beta_parameters():
    # One gear per file: the ratios need no shift models, and symbolic shift models of all
    # 48 shifts in four betas would take far too long for a unit test.
    teeth = ratios(str(ZF8HP))
    for gear, published in ZF8HP_PUBLISHED.items():
        top, exact = with_beta_parameters(ZF8HP, keep_gears=[gear])
        got = gearsym.ratios(top)
        assert list(got) == [gear]
        assert got[gear].free_symbols <= set(exact)
        assert got[gear].xreplace(exact) == teeth[gear], gear
        assert round(float(got[gear].xreplace(exact)), 3) == pytest.approx(published, abs=1e-9)
