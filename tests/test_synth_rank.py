"""Ranking the survivors by no-jerk coverage (issue 17 item 5).

The slip speeds are checked against an independent null-space solve of each written file
(tomllib and scipy, the speed law written here), the Pareto front against its definition
evaluated by brute force on random tables, and the ranking against the scalar path: each
survivor's coverage is the share of grid points where ``gearsym check`` (one point at a time)
says feasible. The map stage gives the same ranking on the default cluster, 1 and 2 worker
processes and a scheduler started on the loopback (these runs derive every survivor with
SymPy and start Dask clusters: ``full``).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import tomllib
from scipy.linalg import null_space

from gearsym.synth.rank import CRITERIA, pareto, ranked, slip_speeds
from gearsym.synth.run import run
from gearsym.synth.space import SIMPLE, Space
from gearsym.synth.toml_out import to_toml


def slips_from_file(text: str) -> dict[str, dict[str, float]]:
    """Per gear, every element's slip (w_a - w_b, a brake's w) per unit input speed."""
    d = tomllib.loads(text)
    shafts = list(d["shafts"])
    col = {s: i for i, s in enumerate(shafts)}
    par = d["parameters"]
    rows = []
    for p in d["planetary"]:
        b = float(par[p["ratio"]])
        coef = {"sun": 1.0, "ring": b, "carrier": -(1 + b)}
        row = np.zeros(len(shafts))
        for m, v in coef.items():
            if p[m] != "housing":
                row[col[p[m]]] += v
        rows.append(row)

    def slip_row(spec) -> np.ndarray:
        row = np.zeros(len(shafts))
        if spec["kind"] == "clutch":
            row[col[spec["a"]]], row[col[spec["b"]]] = 1.0, -1.0
        else:
            row[col[spec["shaft"]]] = 1.0
        return row

    inp = next(s for s, v in d["shafts"].items() if v.get("role") == "input")
    out = {}
    for g, engaged in d["gears"].items():
        ns = null_space(np.array(rows + [slip_row(d["elements"][e]) for e in engaged]))
        w = ns[:, 0] / ns[col[inp], 0]
        out[g] = {e: float(slip_row(spec) @ w) for e, spec in d["elements"].items()}
    return out


def test_slip_speeds_equal_an_independent_solve():
    res = run(Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False))
    for c in res.survivors[::7]:
        mine = slip_speeds(c)
        theirs = slips_from_file(to_toml(c, "x"))
        for j, g in enumerate(c.names):
            assert list(theirs[g].values()) == pytest.approx(list(mine[j]), abs=1e-9), g


def test_one_set_slip_by_hand():
    # The class {1 + b, 1}: ring on the housing, carrier the output, a free input shaft
    # clutched to the sun (gear 1) or to the carrier (gear 2). Gear 1 (w_in = w_s = 1,
    # w_c = 1/(1 + b)): the open carrier clutch slips |w_c - w_in| = b/(1 + b). Gear 2
    # (w_c = w_in = 1, w_r = 0, so w_s = 1 + b): the open sun clutch slips b.
    (c,) = [c for c in run(Space((SIMPLE,), 2, 2)).survivors
            if c.ratios[0] == pytest.approx(1 + c.betas[0])]
    assert c.layout.housing == frozenset({(0, 1)}) and not c.layout.shafts[c.layout.input]
    b = c.betas[0]
    s = np.abs(slip_speeds(c))
    assert list(s.max(axis=1)) == pytest.approx([b / (1 + b), b], rel=1e-12)


def test_pareto_front_by_brute_force():
    rng = np.random.default_rng(5)
    for _ in range(20):
        rows = [{"name": f"s{i}", "coverage": float(rng.integers(0, 4)) / 4,
                 "spread": float(rng.integers(1, 4)), "step_unevenness": float(rng.random()),
                 "elements": int(rng.integers(2, 4)),
                 "max_slip_per_input": float(rng.integers(1, 3))} for i in range(12)]
        sign = np.array([1.0 if up else -1.0 for _, up in CRITERIA])
        X = np.array([[r[k] for k, _ in CRITERIA] for r in rows]) * sign   # more is better
        dominated = [any(np.all(X[j] >= X[i]) and np.any(X[j] > X[i])
                         for j in range(len(rows)) if j != i) for i in range(len(rows))]
        assert pareto(rows) == [not d for d in dominated]
        out = ranked([dict(r) for r in rows])
        cov = [r["coverage"] for r in out]
        assert cov == sorted(cov, reverse=True) and [r["rank"] for r in out] == \
            list(range(1, 13))
        best = out[0]
        assert best["pareto"]       # the highest coverage (and highest spread among them)


ONE_SET = ["--sets", "1", "--elements", "2", "--forward", "2", "--rank", "--speed",
           "20:100:3", "--accel", "0.5:2.5:3", "--quiet", "--format", "json"]


def _ranking(tmp_path, name, extra=()):
    out = subprocess.run([sys.executable, "-m", "gearsym", "synth", *ONE_SET, *extra,
                          "--out", str(tmp_path / name)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    return [(r["name"], r["coverage"], r["pareto"]) for r in d["ranking"]["table"]], d


@pytest.mark.full
def test_ranking_same_on_every_cluster_and_equal_to_check(tmp_path):
    from distributed import LocalCluster

    base, d = _ranking(tmp_path, "default")
    assert d["counts"]["ranked"] == d["counts"]["kinematically_unique"] == 4
    assert _ranking(tmp_path, "w1", ["--workers", "1"])[0] == base
    assert _ranking(tmp_path, "w2", ["--workers", "2"])[0] == base
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        assert _ranking(tmp_path, "sched", ["--scheduler", cluster.scheduler_address])[0] \
            == base
    assert len({c for _, c, _ in base}) > 1       # the ranking is not a tie
    # The coverage of each survivor is the share of grid points where the scalar check,
    # one point at a time, finds each shift feasible.
    import gearsym.api as api

    for row in d["ranking"]["table"]:
        per = {}
        for shift in row["coverage_by_shift"]:
            hits = [api.check(row["file"], shift, speed_kmh=v, accel=a,
                              params={"i_fd": 4.0}).feasible is True
                    for v in (20.0, 60.0, 100.0) for a in (0.5, 1.5, 2.5)]
            per[shift] = sum(hits) / len(hits)
        assert per == pytest.approx(row["coverage_by_shift"], abs=1e-12)
        assert row["coverage"] == pytest.approx(np.mean(list(per.values())), abs=1e-12)
    csv_text = (tmp_path / "default" / "ranked.csv").read_text()
    assert csv_text.splitlines()[0].startswith("rank,name,pareto,coverage,spread")
    assert (tmp_path / "default" / "ranking.png").stat().st_size > 0


def test_rank_options_bad_input(tmp_path):
    exe = [sys.executable, "-m", "gearsym", "synth", "--sets", "1", "--elements", "2",
           "--forward", "2", "--quiet"]
    for bad in (["--workers", "2"], ["--rank", "--scheduler", "nowhere:1"],
                ["--rank", "--speed", "1:2"]):
        r = subprocess.run([*exe, *bad, "--out", str(tmp_path / "b")], capture_output=True,
                           text=True)
        assert r.returncode == 2 and "Traceback" not in r.stderr, (bad, r.stderr)
