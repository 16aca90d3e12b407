"""``gearsym init``: the starter files are valid, check cleanly, and are never overwritten."""

from __future__ import annotations

import io
import json
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from gearsym import cli


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = cli.main(argv)
    return rc, out.getvalue(), err.getvalue()


# Hand formulas of the starters' comments: planetary gear 1 holds the ring, so
# omega_sun = (1 + beta) omega_carrier; gear 2 locks the set, ratio 1. Parallel: i1, i2.
EXPECTED = {"planetary": ({"1": 1 + 2.2, "2": 1.0}, 6.0),
            "parallel": ({"1": 12.0, "2": 6.0}, 1.0)}


@pytest.mark.parametrize("kind", ["planetary", "parallel"])
def test_init_writes_a_file_that_ratios_and_check_accept(tmp_path: Path, kind: str) -> None:
    path = tmp_path / f"{kind}.toml"
    rc, out, err = _run(["init", "--kind", kind, str(path)])
    assert rc == 0 and str(path) in out, err
    assert path.read_text(encoding="utf-8").startswith("#")  # commented
    rc, out, err = _run(["ratios", str(path), "--format", "json"])
    assert rc == 0, err
    ratios, final = EXPECTED[kind]
    got = json.loads(out)
    assert {g["gear"]: g["ratio"] for g in got["gears"]} == pytest.approx(ratios, rel=1e-12)
    assert got["final_drive"] == pytest.approx(final)
    for shift, accel in (("1:2", "1.0"), ("2:1", "-1.0")):
        rc, out, err = _run(["check", str(path), "--shift", shift, "--speed", "40", "--accel",
                             accel, "--format", "json"])
        assert rc == 0, err
        verdict = json.loads(out)
        assert verdict["feasible"] in (True, False, None) and verdict["reason"]


def test_init_default_kind_is_planetary(tmp_path: Path) -> None:
    rc, _, err = _run(["init", str(tmp_path / "a.toml")])
    assert rc == 0, err
    rc, _, _ = _run(["init", "--kind", "planetary", str(tmp_path / "b.toml")])
    assert (tmp_path / "a.toml").read_text() == (tmp_path / "b.toml").read_text()


def test_init_refuses_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text("# my own work\n", encoding="utf-8")
    rc, out, err = _run(["init", "--kind", "parallel", str(path)])
    assert rc == 2 and out == ""
    assert str(path) in err and "already exists" in err and "Traceback" not in err
    assert path.read_text(encoding="utf-8") == "# my own work\n"


def test_init_into_a_missing_folder_is_a_clean_error(tmp_path: Path) -> None:
    path = tmp_path / "no" / "such" / "dir.toml"
    rc, _, err = _run(["init", str(path)])
    assert rc == 2 and str(path) in err and not path.exists()


def test_init_vehicle_writes_the_papers_vehicle_commented_and_check_reads_it(
        tmp_path: Path) -> None:
    """The vehicle starter holds every key of the format (docs/vehicle-format.md's table) at
    the paper's values (Table 1 at half payload, the 200 kW, 450 N m, 8000 rpm motor), each
    commented, and gives check the paper vehicle's verdict and figures."""
    import re

    from gearsym.numeric.vehicle import KEYS

    path = tmp_path / "vehicle.toml"
    rc, out, err = _run(["init", "--kind", "vehicle", str(path)])
    assert rc == 0 and "--vehicle" in out, err
    text = path.read_text(encoding="utf-8")
    table = (Path(__file__).resolve().parents[1] / "docs" / "vehicle-format.md").read_text(
        encoding="utf-8")
    documented = set(re.findall(r"^\| `(\w+)` \|", table, flags=re.M)) - {"name", "title"}
    assert documented == set(KEYS)
    for key in KEYS:
        (line,) = [ln for ln in text.splitlines() if ln.startswith(f"{key} ")]
        assert "#" in line, line  # each key says what it is
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    packaged = Path(__file__).resolve().parents[1] / "src/gearsym/vehicles/paper.toml"
    want = {k: v for k, v in tomllib.loads(packaged.read_text("utf-8")).items()
            if k in KEYS}
    got = tomllib.loads(text)
    assert {k: v for k, v in got.items() if k in KEYS} == want
    assert set(got) == set(KEYS) | {"name", "title"}
    args = ["check", "dct", "--shift", "up", "--speed", "65", "--accel", "1.0", "--format",
            "json"]
    rc, mine, err = _run([*args, "--vehicle", str(path)])
    assert rc == 0, err
    rc, default, _ = _run(args)
    mine, default = json.loads(mine), json.loads(default)
    assert mine["parameters"]["vehicle"].pop("name") == "my-vehicle"
    assert default["parameters"]["vehicle"].pop("name") == "paper"
    assert mine == default
    rc, _, err = _run(["init", "--kind", "vehicle", str(path)])
    assert rc == 2 and "never overwrites" in err
