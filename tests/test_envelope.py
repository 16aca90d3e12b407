"""gearsym map, the batched Theorem 2, the feasibility boundary and the Python API, each
against the scalar ``check`` (one solve_ivp per point, an independent code path)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.cli import main
from gearsym.numeric import theorem2_batch
from gearsym.numeric.adapters import scenario
from gearsym.numeric.setup import setup
from gearsym.numeric.theorem2 import theorem2_model, theorem2_search
from gearsym.units import KMH

#: Documented agreement of the batched Theorem 2 with the scalar solver (docs/envelope.md).
DM_TOL = 1e-3  # rad/s on Delta_M max and Delta_S
REQ_TOL = 1e-2  # rad/s on the smallest sufficient Delta_M (both refined to ~1e-4)


def _same_figure(a, b, tol):
    if a is None or b is None or (isinstance(a, float) and math.isnan(a)):
        return (a is None or a != a) and (b is None or b != b)
    return abs(a - b) <= tol * (1 + abs(b))


def _cells(m, n, seed):
    rng = np.random.default_rng(seed)
    S, V = m.feasible.shape
    return [(int(i), int(j)) for i, j in zip(rng.integers(0, S, n), rng.integers(0, V, n))]


@pytest.fixture(scope="module")
def maps():
    return {
        ("dct", "1:2"): gearsym.map("dct", "1:2", speed_kmh="3:110:12", accel="-2:2.8:13"),
        ("dct", "2:1"): gearsym.map("dct", "2:1", speed_kmh="3:110:8", dtd="-50:110:9"),
        ("dct-owc", "1:2"): gearsym.map("dct-owc", "1:2", speed_kmh="3:110:10",
                                        accel="-2:3:11"),
        ("dbt", "1:2"): gearsym.map("dbt", "1:2", speed_kmh="3:110:8", accel="-1:2.6:9"),
    }


@pytest.mark.parametrize("key", [("dct", "1:2"), ("dct", "2:1"), ("dct-owc", "1:2"),
                                 ("dbt", "1:2")])
def test_map_cells_are_check(maps, key):
    """Each sampled cell: the theorem and verdict of gearsym.check at that point, and its
    figures within the documented tolerance (cells within the tolerance of a limit may
    differ only there)."""
    m = maps[key]
    arch, shift = key
    axis = "accel" if m.axis == "accel_mps2" else "dtd"
    seen = set()
    for i, j in _cells(m, 14, seed=len(arch) + 7 * len(shift)) + [(0, 0), (-1, -1)]:
        v = gearsym.check(arch, shift, speed_kmh=float(m.speed_kmh[i]),
                          **{axis: float(m.values[j])})
        d = v.to_dict()
        seen.add((d["theorem"], d["feasible"]))
        assert m["theorem"][i, j] == d["theorem"]
        fe = m.feasible[i, j]
        cell = None if fe != fe else bool(fe == 1.0)
        already = "already exceed its speed limit" in d["reason"]  # figures not computed
        if d["theorem"] == "2" and d.get("delta_m_max_rad_s") is not None and not already:
            assert _same_figure(m["delta_m_max_rad_s"][i, j], d["delta_m_max_rad_s"], DM_TOL)
            assert _same_figure(m["delta_s_rad_s"][i, j], d["delta_s_rad_s"], DM_TOL)
            req = d["delta_m_required_rad_s"]
            near = abs(m["margin"][i, j]) < 1e-3
            if not near:
                assert _same_figure(m["delta_m_required_rad_s"][i, j], req, REQ_TOL)
        if d["theorem"] == "1" and d.get("required_power_W") is not None:
            assert _same_figure(m["required_power_W"][i, j], d["required_power_W"], 1e-9)
            assert _same_figure(m["power_limit_W"][i, j], d["power_limit_W"], 1e-9)
        if d["theorem"] == "3" and "sync_time_s" in d:
            assert _same_figure(m["sync_time_s"][i, j], d["sync_time_s"], 1e-9)
        assert cell == d["feasible"], (i, j, d["reason"], m["binding"][i, j])
    assert len(seen) >= 2  # the sample covers more than one kind of cell


def test_map_covers_regen_and_theorem3(maps):
    """Regen cells (braking: the off-going element carries no driving torque) and Theorem 3
    cells come out as check says; none has no verdict (issue 15.4: past the corner speed
    the inertia phase is integrated at T_avail(w), and light demand is a braking shift)."""
    up, down = maps[("dct", "1:2")], maps[("dct", "2:1")]
    regen = np.argwhere(up["theorem"] == "regen")
    three = np.argwhere(down["theorem"] == "3")
    assert len(regen) and len(three)
    assert not np.isnan(down.feasible).any() and not np.isnan(up.feasible).any()
    for m, (i, j) in ((up, regen[0]), (up, regen[-1]), (down, three[0]), (down, three[-1])):
        axis = "accel" if m.axis == "accel_mps2" else "dtd"
        d = gearsym.check("dct", m.shift, speed_kmh=float(m.speed_kmh[i]),
                          **{axis: float(m.values[j])}).to_dict()
        fe = m.feasible[i, j]
        assert d["theorem"] == m["theorem"][i, j]
        assert d["feasible"] == (None if fe != fe else bool(fe == 1.0))


def test_binding_matches_the_reason(maps):
    """The deciding limit agrees with check's reason sentence."""
    m = maps[("dct", "1:2")]
    words = {"motor speed": "speed limit", "demand over 100 %": "% of the motor torque",
             "delta_s < 0 after the transfer": "reverses the off-going torque",
             "off-going element would have to drive": "slip against its torque"}
    for name, word in words.items():
        hits = np.argwhere(m["binding"] == name)
        if not len(hits):
            continue
        i, j = hits[len(hits) // 2]
        v = gearsym.check("dct", "1:2", speed_kmh=float(m.speed_kmh[i]),
                          accel=float(m.values[j]))
        assert word in v.reason, (name, v.reason)


SIMPSON = str(Path(__file__).resolve().parent.parent / "docs" / "topologies" / "simpson.toml")


@pytest.mark.parametrize(("arch", "profile", "n"), [
    ("dct", "rate-limited", 24), ("dct", "linear", 24),
    # the planetary sets: T_B depends on w_in and T_m, so the rate-limited transfer's rate
    # depends on the state
    ("dbt", "rate-limited", 8), (SIMPSON, "rate-limited", 8)], ids=["dct", "dct-linear",
                                                                   "dbt", "simpson"])
def test_theorem2_batch_agrees_with_scalar(arch, profile, n):
    """The batched search against the scalar theorem2_search on random scenarios, for the
    best admissible transfer and the paper's linear ramp."""
    s = setup(arch, "1:2", 50, accel=1.0)
    rng = np.random.default_rng(3)
    sp, ac = rng.uniform(3, 110, n), rng.uniform(0.05, 2.5, n)
    sc = scenario(s.shift, s.vehicle, s.motor, sp * KMH, accel=ac)
    b = theorem2_batch.Batch(s.shift, s.motor, s.vehicle.dTdt_max, sc.w_out0, sc.a_out,
                             sc.T_o, sc.T_m0)
    r = theorem2_batch.search(b, np.arange(n), 0.2, profile=profile)
    for i in range(n):
        si = setup(arch, "1:2", float(sp[i]), accel=float(ac[i]))
        m = theorem2_model(si.shift, si.scenario, si.motor, si.vehicle.dTdt_max)
        dm, req, ds, t_max, stop = theorem2_search(m, 0.2, profile=profile)
        assert abs(r["delta_m_max"][i] - dm) <= DM_TOL
        assert abs(r["delta_s"][i] - ds) <= DM_TOL
        assert r["speed_phase_end"][i] == {"speed limit": 0, "stall": 1, "time": 2,
                                          "released": 4}[stop]
        assert (req is None) == bool(np.isnan(r["delta_m_required"][i]))
        if req is not None:
            assert abs(r["delta_m_required"][i] - req) <= REQ_TOL


def test_boundary_against_bisection_on_check():
    """Just below the boundary check says feasible, just above it does not (Theorems 1, 2
    and 3)."""
    for arch, shift, rng in (("dct", "1:2", "0:3:13"), ("dct-owc", "1:2", "0:3:13"),
                             ("dct", "2:1", "0:3:13")):
        b = gearsym.boundary(arch, shift, speed_kmh=[20.0, 50.0], accel=rng)
        for i, v in enumerate(b["speed_kmh"]):
            a = b["accel_max_mps2"][i]
            if np.isnan(a) or b["max_at_range_end"][i]:
                continue
            below = gearsym.check(arch, shift, speed_kmh=float(v), accel=float(a) - 3e-3)
            above = gearsym.check(arch, shift, speed_kmh=float(v), accel=float(a) + 3e-3)
            assert below.feasible is True and above.feasible is not True, (arch, v, a)
            # the demand at the boundary is the demand check reports there
            dtd = gearsym.check(arch, shift, speed_kmh=float(v), accel=float(a))
            assert abs(dtd.values["scenario"]["dtd_percent"] - b["dtd_max_percent"][i]) < 1e-6


def test_check_to_dict_is_the_cli_json(capsys):
    assert main(["check", "dct", "--shift", "up", "--speed", "65", "--accel", "1.0",
                 "--format", "json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    api = gearsym.check("dct", "up", speed_kmh=65, accel=1.0).to_dict()
    assert json.loads(json.dumps(api)) == cli


def test_map_json_and_out(tmp_path, capsys):
    """--format json is the contract's shape; --out writes CSV (a row per point), JSON and
    the figure; the CSV rows are the JSON's cells."""
    assert main(["map", "dct", "--shift", "1:2", "--speed", "10:70:4", "--accel", "-1:2:4",
                 "--format", "json", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speed_kmh"] == [10.0, 30.0, 50.0, 70.0] and len(data["accel_mps2"]) == 4
    assert len(data["feasible"]) == 4 and len(data["feasible"][0]) == 4
    for key in ("theorem", "binding", "margin", "boundary"):
        assert key in data
    rows = (tmp_path / "map_1-2.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 16
    header = rows[0].split(",")
    first = dict(zip(header, rows[1].split(",")))
    assert first["binding"] == data["binding"][0][0]
    assert (tmp_path / "map_1-2.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "map_1-2.json").read_text())["feasible"] == data["feasible"]


def test_map_all_shifts(capsys):
    assert main(["map", "dct", "--shift", "all", "--speed", "20:40:2", "--dtd", "10:50:2",
                 "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [m["shift"] for m in data["maps"]] == ["1:2", "2:1"]
    assert "dtd_percent" in data["maps"][0]


@pytest.mark.parametrize("argv, word", [
    (["--speed", "10:80:0", "--accel", "0:1:3"], "at least 1"),
    (["--speed", "80:10:3", "--accel", "0:1:3"], "below LO"),
    (["--speed", "10:80:3", "--accel", "0:one:3"], "numbers"),
    (["--speed", "10:80", "--accel", "0:1:3"], "LO:HI:N"),
    (["--speed", "10:80:2.5", "--accel", "0:1:3"], "whole number"),
    (["--speed", "-10:80:3", "--accel", "0:1:3"], "from 0 to 500 km/h"),
    (["--speed", "10:80:3", "--accel", "0:1:3", "--set", "bogus=1"], "bogus"),
    (["--speed", "10:80:3", "--accel", "0:1:3", "--transfer-time", "0"], "transfer"),
])
def test_map_bad_input_is_exit_2(argv, word, capsys):
    assert main(["map", "dct", "--shift", "1:2", *argv]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err


def test_sweep_unknown_vary_name_is_exit_2(capsys):
    assert main(["sweep", "dct", "--shift", "1:2", "--vary", "nonsense=1:2:2", "--speed",
                 "10:20:2", "--accel", "0:1:2"]) == 2
    assert "nonsense" in capsys.readouterr().err
    assert main(["sweep", "dct", "--shift", "1:2", "--vary", "m=2000:1000:2", "--speed",
                 "10:20:2", "--accel", "0:1:2"]) == 2
    assert "below LO" in capsys.readouterr().err
    assert main(["sweep", "dct", "--shift", "1:2", "--vary", "m=-10:8000:2", "--speed",
                 "10:20:2", "--accel", "0:1:2"]) == 2
    assert "'m'" in capsys.readouterr().err


def test_map_result_table_and_arrays():
    m = gearsym.map("dct", "1:2", speed_kmh=(20, 40, 3), accel=[0.5, 1.0])
    rows = m.to_rows()
    assert len(rows) == 6 and rows[1]["speed_kmh"] == 20 and rows[1]["accel_mps2"] == 1.0
    assert m["binding"].shape == (3, 2) and m.feasible.dtype == float
    # the coverage is the fraction of feasible cells
    assert m.coverage == pytest.approx(np.mean(m.feasible == 1.0))


def test_map_dtd_refines_its_boundary_in_batches(monkeypatch):
    """`map --dtd` is batched as `--accel` is (issue 20 item 6: the demand axis once refined
    its boundary one point at a time, 33,802 integrations on a 40 x 41 map): Theorem 3's
    held-torque phase is integrated in a handful of calls (the grid, then one per round of
    the boundary's refinement), each for many points at once."""
    from gearsym.numeric import theorem3

    calls = []
    real = theorem3.held_torque_batch

    def spy(sh, motor, w_out0, *rest, **kw):
        calls.append((bool(kw.get("early")), np.size(w_out0)))
        return real(sh, motor, w_out0, *rest, **kw)

    monkeypatch.setattr(theorem3, "held_torque_batch", spy)
    m = gearsym.map("dbt", "2:1", speed_kmh="5:120:4", dtd="0:100:5")
    assert np.isfinite(m.to_dict()["boundary"]["dtd_max_percent"]).any()  # refined
    # the held law, and the vertex law on the points where the held law stops at T_A = 0
    # (docs/theorem3.md), each at most once per round
    for early in (False, True):
        n = [k for e, k in calls if e is early]
        assert len(n) <= 12 and sum(n) >= 5 * len(n), calls
    assert sum(k for e, k in calls if not e) > 20 * sum(1 for e, _ in calls if not e), calls
