"""Random valid topologies (tests/topogen.py, issue 8.2) against an independent numeric solve,
and every shift of every one through ``gearsym check``.

The oracle reads the TOML itself (tomllib), writes one row per planetary set, mesh and locked
element at the default parameter values (the format page's Kinematics and sign convention),
and takes each gear's null space with numpy's SVD: ratio = w_in / w_out. It shares no code
with gearsym or with the generator.
"""

from __future__ import annotations

import io
import json
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym import cli

sys.path.insert(0, str(Path(__file__).resolve().parent))
import topogen  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

RATIO_SEEDS = range(50)
CHECK_SEEDS = range(30)
SCENARIOS = (("--accel", "1.0", "40"), ("--accel", "-1.0", "60"), ("--dtd", "60", "25"))


def _number(params: dict, text: object) -> float:
    """A file value the generator writes: a number, a parameter name, or minus one."""
    if isinstance(text, (int, float)):
        return float(text)
    text = text.strip()
    sign = -1.0 if text.startswith("-") else 1.0
    name = text.lstrip("-").strip()
    return sign * (float(params[name]) if name in params else float(name))


def oracle_ratios(text: str) -> dict[str, float]:
    """Gear ratios from the speed constraints alone, numerically."""
    data = tomllib.loads(text)
    params = data.get("parameters", {})
    shafts = list(data["shafts"])
    col = {s: i for i, s in enumerate(shafts)}

    def row(*terms: tuple[str, float]) -> np.ndarray:
        r = np.zeros(len(shafts))
        for shaft, c in terms:
            if shaft != "housing":  # the case does not turn
                r[col[shaft]] += c
        return r

    rows = []
    for p in data.get("planetary", []):
        if "teeth" in p:
            beta = p["teeth"]["ring"] / p["teeth"]["sun"]
        else:
            beta = _number(params, p["ratio"])
        if p.get("type", "simple") == "simple":  # w_s + b w_r = (1 + b) w_c
            rows.append(row((p["sun"], 1), (p["ring"], beta), (p["carrier"], -1 - beta)))
        else:  # w_s - b w_r = (1 - b) w_c
            rows.append(row((p["sun"], 1), (p["ring"], -beta), (p["carrier"], beta - 1)))
    for m in data.get("mesh", []):  # w_a = ratio w_b
        rows.append(row((m["a"], 1), (m["b"], -_number(params, m["ratio"]))))
    locks = {}
    for name, e in data["elements"].items():
        a, b = ("housing", e["shaft"]) if "shaft" in e else (e["a"], e["b"])
        locks[name] = row((a, 1), (b, -1))  # slip w_a - w_b = 0
    out = {}
    i_in = next(col[s] for s, v in data["shafts"].items() if v.get("role") == "input")
    i_out = next(col[s] for s, v in data["shafts"].items() if v.get("role") == "output")
    for gear, engaged in data["gears"].items():
        A = np.array(rows + [locks[e] for e in engaged])
        _, sv, vt = np.linalg.svd(A)
        rank = int(np.sum(sv > 1e-10 * sv[0]))
        null = vt[rank:]
        assert null.shape[0] == 1, (gear, null.shape)
        out[gear] = float(null[0, i_in] / null[0, i_out])
    return out


def test_generated_files_are_valid_and_varied() -> None:
    """The generator covers what the issue lists, over the seeds the tests use."""
    seen = {"sets": set(), "elements": set(), "double": 0, "housing_member": 0,
            "housing_clutch": 0, "one_way": 0, "undamped": 0, "damped": 0, "massless": 0,
            "mesh": 0, "reverse": 0}
    for seed in RATIO_SEEDS:
        g = topogen.generate(seed)
        assert g.data == tomllib.loads(g.text)  # dump writes what the data says
        d = g.data
        seen["sets"].add(len(d["planetary"]))
        seen["elements"].add(len(d["elements"]))
        seen["double"] += any(p.get("type") == "double-pinion" for p in d["planetary"])
        seen["housing_member"] += any("housing" in (p["sun"], p["ring"], p["carrier"])
                                      for p in d["planetary"])
        seen["housing_clutch"] += any("housing" in (e.get("a"), e.get("b"))
                                      for e in d["elements"].values())
        seen["one_way"] += any(e["kind"].startswith("one-way") for e in d["elements"].values())
        damped = any("damping" in s for s in d["shafts"].values())
        seen["damped" if damped else "undamped"] += 1
        seen["massless"] += any(not s for s in d["shafts"].values())
        seen["mesh"] += "mesh" in d
        seen["reverse"] += any(g.startswith("R") for g in d["gears"])
    assert seen.pop("sets") == {1, 2, 3, 4}
    assert seen.pop("elements") == {3, 4, 5, 6, 7}
    assert all(v > 0 for v in seen.values()), seen


def test_ratios_equal_an_independent_numeric_solve() -> None:
    for seed in RATIO_SEEDS:
        g = topogen.generate(seed)
        top = gearsym.parse(g.text, f"<random {seed}>")
        expected = oracle_ratios(g.text)
        got = {name: float(gearsym.evaluate(r, top)) for name, r in gearsym.ratios(top).items()}
        assert set(got) == set(expected)
        for gear in expected:
            assert got[gear] == pytest.approx(expected[gear], rel=1e-9), (seed, gear, g.text)


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


def _undamped(data: dict) -> bool:
    return not any("damping" in s for s in data["shafts"].values())


@pytest.fixture(scope="module")
def check_results(tmp_path_factory: pytest.TempPathFactory) -> list[tuple]:
    """(seed, shift, option, value, exit status, JSON or stderr, undamped) of every shift of
    every generated file in every scenario, through gearsym.cli.main."""
    tmp = tmp_path_factory.mktemp("random")
    results = []
    for seed in CHECK_SEEDS:
        g = topogen.generate(seed)
        path = tmp / f"random{seed}.toml"
        path.write_text(g.text, encoding="utf-8")
        derived = tmp / f"derived{seed}"
        rc, _, err = _run(["derive", str(path), "--out", str(derived)])
        assert rc == 0, (seed, err)
        rc, out, err = _run(["ratios", str(path), "--format", "json"])
        assert rc == 0, (seed, err)
        sign = {g_["gear"]: g_["ratio"] > 0 for g_ in json.loads(out)["gears"]}
        for shift in gearsym.analyze(gearsym.parse(g.text)).shifts:
            a, b = shift.split(":")
            for how, value, speed in SCENARIOS:
                rc, out, err = _run(["check", str(derived), "--shift", shift, "--speed", speed,
                                     how, value, "--format", "json"])
                results.append((seed, shift, how, value, rc, json.loads(out) if rc == 0
                                else err.strip(), _undamped(g.data), sign[a] != sign[b]))
    return results


def test_every_shift_gets_a_verdict_or_a_named_premise(check_results: list[tuple]) -> None:
    """Every shift of every generated file: exit 0 with feasible true, false or null and a
    reason (issue 8.2; cli-contract v2). Failures are collected, then reported together."""
    assert len(check_results) > 50
    failures = []
    for r in check_results:
        rc, answer = r[4], r[5]
        if r[-1]:  # reverse <-> forward: not a shift in motion, refused (exit 2, one line)
            if rc != 2 or "in motion" not in answer or "\n" in answer:
                failures.append(r)
        elif rc != 0:
            failures.append(r)
        elif answer["feasible"] not in (True, False, None) or not answer.get("reason"):
            failures.append(r)
    assert not failures, "\n".join(map(str, failures))


def test_undamped_files_get_an_answer_too(check_results: list[tuple]) -> None:
    """Issue 8.2: without damping (k = 0) Theorem 3 once divided by zero; the sample holds
    undamped files, and each of their shifts answers (exit 0, a verdict or a named premise)."""
    undamped = [r for r in check_results if r[-2] and not r[-1]]
    assert undamped
    assert all(r[4] == 0 and r[5]["feasible"] in (True, False, None) for r in undamped), [
        r for r in undamped if r[4] != 0]
