"""What a new user trips on (issue 20): outputs without matplotlib or Dask, names that do not
collide in the C-form, every JSON output saying which parameters it used, starter files and
the small things (duplicate values, did-you-mean, progress frames in log files)."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gearsym
from gearsym.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
ZF8 = ROOT / "docs" / "topologies" / "zf8hp.toml"

#: Run the command line with matplotlib and Dask hidden, as in a wheel with only the core
#: dependencies (an import of either raises ImportError).
BARE = ("import sys; sys.modules['matplotlib'] = None; sys.modules['distributed'] = None; "
        "from gearsym.cli import main; sys.exit(main(sys.argv[1:]))")


def bare(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BARE, *args], capture_output=True,
                          text=True, timeout=600)


# ---------------------------------------------------------------- item 1: without extras
def test_map_out_without_matplotlib_writes_the_tables_and_says_what_it_skipped(tmp_path):
    out = tmp_path / "map"
    r = bare("map", "dct", "--shift", "1:2", "--speed", "20:80:4", "--accel", "0:2:5",
             "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "internal error" not in r.stderr
    assert "map_1-2.png" in r.stderr and "pip install 'gearsym[plots]'" in r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "map_1-2.csv", "map_1-2.json", "map_1-2_boundary.json"]
    assert "wrote CSV, JSON to" in r.stdout
    # The CSV holds check's verdict (the scalar path) at each of its points.
    rows = list(csv.DictReader((out / "map_1-2.csv").open(encoding="utf-8")))
    assert len(rows) == 20
    for row in rows[::3]:
        v = gearsym.check("dct", "1:2", speed_kmh=float(row["speed_kmh"]),
                          accel=float(row["accel_mps2"]))
        assert row["feasible"] == str(v.feasible), row


def test_sweep_without_matplotlib_or_dask_runs_here_and_keeps_the_ranking(tmp_path):
    out = tmp_path / "sweep"
    args = ("sweep", "dct", "--shift", "1:2", "--vary", "P_max=150e3:250e3:2",
            "--speed", "20:100:3", "--accel", "0:2:3", "--set", "m=1800")
    for extra in ((), ("--workers", "1")):
        r = bare(*args, *extra, "--out", str(out), "--format", "json")
        assert r.returncode == 0, r.stderr
        assert "sweep.png" in r.stderr and "gearsym[plots]" in r.stderr
        data = json.loads(r.stdout)
        assert sorted(p.name for p in out.iterdir()) == ["sweep.csv", "sweep.json"]
        assert json.loads((out / "sweep.json").read_text()) == data
        # Each design's coverage is the feasible fraction of its own map.
        for d in data["designs"]:
            m = gearsym.map("dct", "1:2", speed_kmh="20:100:3", accel="0:2:3",
                            params={"m": 1800.0, **d["params"]}, boundary=False)
            assert d["coverage"] == pytest.approx(float(np.mean(m.feasible == 1.0)))
        cov = [d["coverage"] for d in data["designs"]]
        assert cov == sorted(cov, reverse=True)
        assert data["parameters"]["set"] == {"m": 1800.0}
        assert data["parameters"]["vehicle"]["m"] == 1800.0


def test_sweep_with_more_workers_than_one_and_no_dask_refuses_before_any_work():
    r = bare("sweep", "dct", "--shift", "1:2", "--vary", "P_max=150e3:250e3:2",
             "--speed", "20:100:3", "--accel", "0:2:3", "--workers", "2")
    assert r.returncode == 2
    assert "gearsym[sweep]" in r.stderr and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_progress_frames_only_on_a_terminal(tmp_path):
    """A log file (stderr not a terminal) gets no carriage-return frames."""
    r = subprocess.run([sys.executable, "-m", "gearsym", "map", "dct", "--shift", "1:2",
                        "--speed", "5:120:60", "--accel", "0:3:61"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0 and "\r" not in r.stderr


# ---------------------------------------------------------------- item 4: names
def test_c_form_slots_cannot_collide_with_elements_named_A_to_E(capsys):
    """zf8hp names its elements A-E (ZF's names): the C-form's slots are T_off and T_on,
    each with its element's torque beside it, read here from the file's gears table; the
    paper's T_1/T_2 are only a role between gears 3 and 4."""
    gears = tomllib.loads(ZF8.read_text(encoding="utf-8"))["gears"]
    off = (set(gears["3"]) - set(gears["4"])).pop()
    on = (set(gears["4"]) - set(gears["3"])).pop()
    assert main(["coeffs", str(ZF8), "--shift", "3:4"]) == 0
    text = capsys.readouterr().out
    elements = tomllib.loads(ZF8.read_text(encoding="utf-8"))["elements"]
    for e in elements:
        assert f"C3*T_{e}" not in text and f"T_A = T_{e}" not in text
    assert "C3*T_off + C4*T_on" in text and "C7*T_off + C8*T_on" in text
    assert f"T_off = T_{off} ({off}, in the role of the paper's T_1)" in text
    assert f"T_on = T_{on} ({on}, in the role of the paper's T_2)" in text
    assert "the paper's T_3" not in text and "the paper's T_4" not in text
    assert main(["coeffs", str(ZF8), "--shift", "3:4", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["T_A"] == {"symbol": f"T_{off}", "element": off, "paper": "(T_1)",
                           "slot": "T_off"}
    assert data["T_B"]["slot"] == "T_on" and data["T_B"]["element"] == on


def test_paper_names_follow_gears_1_and_2_in_either_direction(capsys):
    assert main(["coeffs", "dbt", "--shift", "2:1"]) == 0
    text = capsys.readouterr().out
    # 2:1: the off-going element is gear 2's brake B2, the paper's T_2.
    assert "T_off = T_B2 (B2, the paper's T_2), T_on = T_B1 (B1, the paper's T_1)" in text


# ---------------------------------------------------------------- item 5: parameters
def test_every_json_output_carries_the_parameters_it_used(capsys, tmp_path):
    dbt = tomllib.loads((ROOT / "src/gearsym/builtin/dbt.toml").read_text(encoding="utf-8"))
    defaults = {k: float(v) for k, v in dbt["parameters"].items()}
    assert main(["coeffs", "dbt", "--set", "I_r=0.01", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["set"] == {"I_r": 0.01}
    assert data["parameters"]["topology"] == {**defaults, "I_r": 0.01}
    # The values are those the numbers were computed with: C1 moves with the setting.
    assert main(["coeffs", "dbt", "--format", "json"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert plain["set"] == {} and plain["parameters"]["topology"] == defaults
    assert plain["coefficients"]["C1"]["value"] != data["coefficients"]["C1"]["value"]
    for cmd in (["ratios", "dbt", "--set", "beta1=2.5"],
                ["equations", "dbt", "--set", "beta1=2.5"]):
        assert main([*cmd, "--format", "json"]) == 0
        d = json.loads(capsys.readouterr().out)
        assert d["set"] == {"beta1": 2.5}
        assert d["parameters"]["topology"]["beta1"] == 2.5
    veh = tomllib.loads((ROOT / "src/gearsym/vehicles/paper.toml").read_text("utf-8"))
    assert main(["check", "dbt", "--shift", "up", "--speed", "40", "--accel", "1",
                 "--set", "beta1=2.5", "--set", "P_max=150e3", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    p = d["parameters"]
    assert p["set"] == {"beta1": 2.5, "P_max": 150e3}
    assert p["topology"] == {**defaults, "beta1": 2.5}
    assert p["vehicle"] == {"name": "paper", **{k: float(v) for k, v in veh.items()
                                                if k not in ("name", "title")},
                            "P_max": 150e3}
    m = gearsym.map("dbt", "1:2", speed_kmh=(20, 60, 2), accel=(0, 1, 2),
                    params={"beta1": 2.5}, boundary=False).to_dict()
    assert m["parameters"]["topology"]["beta1"] == 2.5 and m["parameters"]["set"] == {
        "beta1": 2.5}
    assert main(["trajectory", "dct", "--scenario", "1", "--set", "m=1800", "--format",
                 "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["parameters"]["vehicle"]["m"] == 1800.0


# ---------------------------------------------------------------- item 11: small things
def test_no_value_repeats_its_closed_form(capsys):
    assert main(["coeffs", "dct", "--shift", "1:2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for i, line in enumerate(lines[:-1]):
        head, _, expr = line.partition(" = ")
        if head.startswith("C") and _number(expr):
            assert not lines[i + 1].strip().startswith("= "), (line, lines[i + 1])
    assert main(["ratios", "dct"]) == 0
    out = capsys.readouterr().out
    assert "final drive 1 = 1" not in out


def _number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_equations_write_the_final_drive_as_the_file_names_it(capsys):
    assert main(["equations", "dbt"]) == 0
    out = capsys.readouterr().out
    assert "-T_o/I_F" in out and "-T_o/F" not in out
    assert "Y = -c_o*w_out - T_o/I_F" in out


def test_csv_axes_hold_the_decimal_values(tmp_path):
    main(["map", "dct", "--shift", "1:2", "--speed", "0.1:0.3:3", "--accel", "0:0.3:4",
          "--out", str(tmp_path)])
    text = (tmp_path / "map_1-2.csv").read_text(encoding="utf-8")
    assert "0.30000000000000004" not in text and "0.30000000000000004" not in (
        tmp_path / "map_1-2.json").read_text(encoding="utf-8")
    speeds = {float(r["speed_kmh"]) for r in csv.DictReader(text.splitlines())}
    assert speeds == {0.1, 0.2, 0.3}
    assert not any(math.isnan(x) for x in speeds)


# ---------------------------------------------------------------- item 8: make demo
def test_make_demo_installs_the_plots_extra_and_not_the_test_tools(tmp_path):
    """``make -n demo`` in a fresh copy (no .venv): the install it would run is
    ``-e '.[plots]'``; ``make -n test`` keeps ``.[test,plots,ocp,synth]``."""
    import shutil

    make = shutil.which("make")
    if make is None:
        pytest.skip("no make")
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / name, tmp_path / name)
    demo = subprocess.run([make, "-n", "demo"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=60).stdout
    installs = [ln for ln in demo.splitlines() if "pip install" in ln and "-e" in ln]
    assert installs and all("'.[plots]'" in ln for ln in installs), demo
    assert "test" not in " ".join(installs)
    assert "gearsym reproduce" in demo
    test = subprocess.run([make, "-n", "test"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=60).stdout
    assert "'.[test,plots,ocp,synth]'" in test


def test_unknown_names_get_a_did_you_mean(capsys):
    with pytest.raises(SystemExit) as e:
        main(["boundary", "dct"])
    assert e.value.code == 2
    assert "did you mean `gearsym map --boundary`?" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["chek", "dct"])
    assert "did you mean 'check'?" in capsys.readouterr().err
    assert main(["sweep", "dct", "--shift", "1:2", "--vary", "P_mx=1e5:2e5:2", "--speed",
                 "10:20:2", "--accel", "0:1:2"]) == 2
    err = capsys.readouterr().err
    assert "--vary 'P_mx': unknown name (did you mean 'P_max'?)" in err
    assert "P_mx=0.0" not in err  # no value the user never wrote


def test_cache_takes_format_json(capsys, tmp_path, monkeypatch):
    """`gearsym cache --format json` counts the entries gearsym writes: an empty folder is 0
    entries of 0 bytes; after `gearsym check FILE` (its own process, the cache folder in the
    environment) it is the one derived module, named topology-<sha256>.py, and its size in
    bytes (the folder's CACHEDIR.TAG is not an entry); `cache clear` removes it."""
    import re

    folder = tmp_path / "cache"
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(folder))
    assert main(["cache", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d == {"folder": str(folder), "entries": 0, "size_bytes": 0}
    simpson = ROOT / "docs" / "topologies" / "simpson.toml"
    subprocess.run([sys.executable, "-m", "gearsym", "check", str(simpson), "--shift", "1:2",
                    "--speed", "30", "--accel", "1"], check=True, capture_output=True)
    entries = [p for p in folder.iterdir()
               if p.is_file() and re.fullmatch(r"topology-[0-9a-f]{64}\.py", p.name)]
    assert len(entries) == 1
    assert main(["cache", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d == {"folder": str(folder), "entries": 1,
                 "size_bytes": entries[0].stat().st_size}
    assert main(["cache", "clear", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["removed"] == 1
    assert not entries[0].exists()


def test_trajectory_says_when_the_shift_starts(capsys):
    """t_s starts in gear A before the shift; t_shift_s is 0 where the shift starts, at the
    scenario's output speed v0 / r_w * F (by hand: the paper's vehicle, r_w = 0.3 m, dct's
    final drive 1)."""
    assert main(["trajectory", "dct", "--shift", "up", "--speed", "65", "--accel", "1",
                 "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    start = d["summary"]["shift_start_s"]
    t, ts = np.array(d["columns"]["t_s"]), np.array(d["columns"]["t_shift_s"])
    assert start > 0 and np.allclose(ts, t - start)
    phase = np.array(d["columns"]["phase"])
    assert set(phase[ts < -1e-9]) == {"gear A"}
    i = int(np.argmin(np.abs(ts)))
    assert ts[i] == pytest.approx(0.0, abs=1e-9)
    assert d["columns"]["w_out_rad_s"][i] == pytest.approx(65 / 3.6 / 0.3, rel=1e-9)


def test_map_boundary_json_carries_the_parameters(capsys):
    assert main(["map", "dct", "--shift", "1:2", "--speed", "10:80:3", "--accel", "0:3:4",
                 "--boundary", "--set", "m=2000", "--format", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["parameters"]["set"] == {"m": 2000.0}
    assert d["parameters"]["vehicle"]["m"] == 2000.0
