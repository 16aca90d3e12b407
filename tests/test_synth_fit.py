"""Fitting the set ratios to targets (issue 17 item 3): the survivors meet the targets, their
ratios equal an independent solve of the file written, and the discarded ones are those a
hand count (one set: Willis) or a dense scan says cannot meet them.

The independent solve reads the topology file with tomllib and writes the speed law of the
format page here (``w_s + b w_r = (1 + b) w_c``, double-pinion ``w_s - b w_r = (1 - b) w_c``,
a clutch ``w_a = w_b``, a brake ``w = 0``), then takes the null space with scipy.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import tomllib
from scipy.linalg import null_space

from gearsym.synth.fit import Targets
from gearsym.synth.run import apply_targets, run
from gearsym.synth.space import SIMPLE, Space
from gearsym.synth.toml_out import to_toml


def solve_file(text: str) -> dict[str, float]:
    """Each gear's w_in / w_out from the file alone."""
    d = tomllib.loads(text)
    shafts = list(d["shafts"])
    col = {s: i for i, s in enumerate(shafts)}
    par = d["parameters"]
    rows = []
    for p in d["planetary"]:
        b = float(par[p["ratio"]])
        c = {"sun": 1.0, "ring": b, "carrier": -(1 + b)} if p.get("type", "simple") == \
            "simple" else {"sun": 1.0, "ring": -b, "carrier": -(1 - b)}
        row = np.zeros(len(shafts))
        for m, v in c.items():
            if p[m] != "housing":
                row[col[p[m]]] += v
        rows.append(row)
    inp = next(s for s, v in d["shafts"].items() if v.get("role") == "input")
    out = next(s for s, v in d["shafts"].items() if v.get("role") == "output")
    ratios = {}
    for g, engaged in d["gears"].items():
        extra = []
        for e in engaged:
            spec = d["elements"][e]
            row = np.zeros(len(shafts))
            if spec["kind"] == "clutch":
                row[col[spec["a"]]], row[col[spec["b"]]] = 1.0, -1.0
            else:
                row[col[spec["shaft"]]] = 1.0
            extra.append(row)
        ns = null_space(np.array(rows + extra))
        assert ns.shape[1] == 1, g
        ratios[g] = ns[col[inp], 0] / ns[col[out], 0]
    return ratios


def one_set(first=None, spread=None) -> tuple:
    space = Space((SIMPLE,), 2, 2)
    res = run(space)
    rejected = apply_targets(res, Targets(first=first, spread=spread))
    return res, rejected


def test_one_set_first_gear_target_by_hand():
    # One set, two gears {1, r}: r = 1 + b, 1/(1 + b), (1 + b)/b or b/(1 + b) (Willis). With
    # b in 1.5..4.5 only 1 + b (2.5..5.5, first gear, second direct) reaches 2.5..3.5.
    res, rejected = one_set(first=(2.5, 3.5))
    assert res.counts["kinematically_unique"] == 4 and res.counts["meeting_targets"] == 1
    assert res.discarded_by_targets["first"] == 3 and len(rejected) == 3
    (c,) = res.survivors
    b = c.betas[0]
    assert 1.5 <= b <= 4.5 and 2.5 <= 1 + b <= 3.5
    assert c.ratios == pytest.approx((1 + b, 1.0), rel=1e-12)
    assert solve_file(to_toml(c, "fit")) == pytest.approx({"1": 1 + b, "2": 1.0}, rel=1e-9)


def test_one_set_spread_target_by_hand():
    # Spread 4..5: {1 + b, 1} and {1, 1/(1 + b)} (spread 1 + b, b in 3..4); (1 + b)/b and
    # b/(1 + b) have a spread of at most 1.67.
    res, rejected = one_set(spread=(4.0, 5.0))
    assert res.counts["meeting_targets"] == 2
    assert {r["reason"] for r in rejected} == {"spread"}
    for c in res.survivors:
        b = c.betas[0]
        assert 3.0 - 1e-9 <= b <= 4.0 + 1e-9
        assert sorted(c.ratios) == pytest.approx(sorted([1.0, 1 + b]) if c.ratios[0] > 1.5
                                                 else sorted([1.0, 1 / (1 + b)]), rel=1e-12)


def test_two_sets_survivors_meet_targets_and_match_an_independent_solve():
    space = Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False)
    res = run(space)
    sample = res.survivors[::9]                 # a fixed sample: make test stays short
    res.survivors = list(sample)
    t = Targets(first=(2.5, 4.5), spread=(2.0, 4.0))
    rejected = apply_targets(res, t)
    assert res.survivors and rejected
    assert len(res.survivors) + len(rejected) == len(sample)
    for c in res.survivors:
        r = solve_file(to_toml(c, "fit"))
        assert [r[n] for n in c.names] == pytest.approx(list(c.ratios), rel=1e-9)
        r1, r2 = (r[n] for n in c.names)
        tol = 1e-9
        assert all(1.5 - tol <= b <= 4.5 + tol for b in c.betas)
        assert 2.5 * (1 - tol) <= r1 <= 4.5 * (1 + tol)
        assert 2.0 * (1 - tol) <= r1 / r2 <= 4.0 * (1 + tol) and r2 > 0
    # The first rejected cannot meet them anywhere on a dense scan of the ring/sun box,
    # judged by the independent solve of its file.
    c0 = next(c for c in sample if all(c is not k for k in res.survivors))
    grid = np.linspace(1.5, 4.5, 21)
    met = False
    for b1 in grid:
        for b2 in grid:
            c0.betas = (float(b1), float(b2))
            try:
                r = solve_file(to_toml(c0, "scan"))
            except AssertionError:          # a gear lost its single degree of freedom
                continue
            r1, r2 = (r[n] for n in c0.names)
            if r1 > r2 > 0 and 2.5 <= r1 <= 4.5 and 2 <= r1 / r2 <= 4:
                met = True
    assert not met, rejected[0]["reason"]


def test_cli_targets_and_bad_range(tmp_path):
    exe = [sys.executable, "-m", "gearsym", "synth", "--sets", "1", "--elements", "2",
           "--forward", "2", "--quiet"]
    out = subprocess.run([*exe, "--first", "2.5:3.5", "--out", str(tmp_path / "a"),
                          "--format", "json"], capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    assert d["counts"]["meeting_targets"] == 1 and len(d["survivors"]) == 1
    assert [x["reason"] for x in d["rejected_by_targets"]] == ["first"] * 3
    text = (tmp_path / "a" / "synth-0001.toml").read_text()
    b = tomllib.loads(text)["parameters"]["beta1"]
    assert solve_file(text)["1"] == pytest.approx(1 + b, rel=1e-9)
    for bad in (["--first", "3:2"], ["--ring-sun", "0.5:4"], ["--reverse-ratio", "1:3"]):
        r = subprocess.run([*exe, *bad, "--out", str(tmp_path / "b")], capture_output=True,
                           text=True)
        assert r.returncode == 2 and "Traceback" not in r.stderr, bad
