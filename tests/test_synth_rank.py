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


def cform_from_file(text: str, values: dict, off: str, on: str, common: list[str]) -> dict:
    """C1..C8 and the damping matrix of a shift, numerically from the file alone (the
    paper's C-form, Eq:DBTcom1-2, by Jourdain's projection): the shaft speeds w = N q over
    the free speeds q = (w_in, w_out) with the common elements locked, M = N^T J N and D
    likewise, an element's torque acting -T on its side a and +T on b, so its generalised
    force is N^T (e_b - e_a) T."""
    d = tomllib.loads(text)
    shafts = list(d["shafts"])
    col = {s: i for i, s in enumerate(shafts)}
    val = lambda name: values[name]  # noqa: E731 (every field of a synth file is a name)
    rows = []
    for p in d["planetary"]:
        b = val(p["ratio"])
        row = np.zeros(len(shafts))
        for m, v in {"sun": 1.0, "ring": b, "carrier": -(1 + b)}.items():
            if p[m] != "housing":
                row[col[p[m]]] += v
        rows.append(row)

    def side(spec, key):  # a brake's side a is the housing, b its shaft (format page)
        shaft = spec[key] if spec["kind"] == "clutch" else \
            ("housing" if key == "a" else spec["shaft"])
        e = np.zeros(len(shafts))
        if shaft != "housing":
            e[col[shaft]] = 1.0
        return e

    el = d["elements"]
    rows += [side(el[e], "a") - side(el[e], "b") for e in common]
    inp = next(s for s, v in d["shafts"].items() if v.get("role") == "input")
    out = next(s for s, v in d["shafts"].items() if v.get("role") == "output")
    ns = null_space(np.array(rows))                       # 2 columns
    N = ns @ np.linalg.inv(ns[[col[inp], col[out]]])      # w = N (w_in, w_out)
    J = np.diag([val(v["inertia"]) for v in d["shafts"].values()])
    M = N.T @ J @ N
    B = np.column_stack([N.T @ (side(el[e], "b") - side(el[e], "a")) for e in (off, on)])
    D = N.T @ np.diag([val(v["damping"]) if "damping" in v else 0.0
                       for v in d["shafts"].values()]) @ N
    Minv = np.linalg.inv(M)
    own = np.diag([val(d["shafts"][inp]["inertia"]), val(d["shafts"][out]["inertia"])])
    C = np.hstack([own @ Minv, own @ Minv @ B])           # rows: input, output equation
    return {**{f"C{i + 1}": C[i // 4, i % 4] for i in range(8)},
            **{f"d{i + 1}{j + 1}": D[i, j] for i in range(2) for j in range(2)}}


def test_survivor_cform_equals_an_independent_projection(tmp_path, monkeypatch):
    """The derivation of a sample of two-set survivors (SymPy, gearsym.model's common
    denominators) against the projection written above, at random parameter values."""
    from gearsym.numeric.loader import load_module

    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(tmp_path / "cache"))
    res = run(Space((SIMPLE, SIMPLE), 3, 3))
    rng = np.random.default_rng(11)
    for k in rng.choice(len(res.survivors), 3, replace=False):
        c = res.survivors[int(k)]
        text = to_toml(c, f"s{k}")
        path = tmp_path / f"s{k}.toml"
        path.write_text(text)
        mod = load_module(str(path))
        for _ in range(2):
            values = {n: float(rng.uniform(1.6, 4.4) if n.startswith("beta") else
                               rng.uniform(0.01, 0.5)) for n in mod.PARAMETERS}
            for shift, info in mod.SHIFTS.items():
                a, b = shift.split(":")
                common = sorted(set(mod.GEARS[a]) & set(mod.GEARS[b]))
                fn = getattr(mod, info["constants"])
                mine = fn(*(values[n] for n in fn.__code__.co_varnames[:fn.__code__
                                                                       .co_argcount]))
                theirs = cform_from_file(text, values, info["off"], info["on"], common)
                for key, v in theirs.items():
                    assert float(mine[key]) == pytest.approx(v, rel=1e-9, abs=1e-12), \
                        (k, shift, key)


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
