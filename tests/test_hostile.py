"""Hostile and degenerate input (issue 7, items 2 and 3): every case ends in exit status 2
with a one-paragraph message naming its cause, or in a correct answer; never a hang, an
internal error (exit 1) or a number that is silently wrong.

Each case is a command line run through :func:`gearsym.cli.main`; the ones that could hang
or need a process of their own (a FIFO, no matplotlib) run in a subprocess with a timeout.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from gearsym import cli
from gearsym.codegen import write

ROOT = Path(__file__).resolve().parent.parent
DBT = (ROOT / "src" / "gearsym" / "builtin" / "dbt.toml").read_text(encoding="utf-8")
VEHICLE = (ROOT / "src" / "gearsym" / "vehicles" / "paper.toml").read_text(encoding="utf-8")


def run(argv: list[str], capsys) -> tuple[int, str, str]:
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def refused(argv: list[str], capsys, *parts: str) -> str:
    """Exit 2 with one paragraph on stderr that contains every one of ``parts``."""
    rc, out, err = run(argv, capsys)
    assert rc == 2, (rc, err)
    assert out == ""
    assert err.startswith("gearsym: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and "internal error" not in err
    for part in parts:
        assert part in err, (part, err)
    return err


def dbt_with(tmp_path: Path, old: str, new: str, name: str = "t.toml") -> Path:
    assert old in DBT
    path = tmp_path / name
    path.write_text(DBT.replace(old, new), encoding="utf-8")
    return path


P2 = 'ratio = "beta2"'

# (replacement of P2's ratio line, substrings of the message)
BAD_RATIOS = [
    ('ratio = "((beta2+1)**16+1)**16"', ["planetary.P2.ratio", "degree is above 16"]),
    ('ratio = "(beta1+beta2+I_m+I_s+I_r+c_m+c_o+I_F)**16"', ["more than 256 terms"]),
    ("ratio = " + "9" * 498, ["planetary.P2.ratio", "more than 40 digits"]),
    ('ratio = "' + "9" * 498 + '"', ["more than 40 digits"]),
    ("ratio = 5e-324", ["planetary.P2.ratio", "5e-324", "more than 40 digits"]),
    ('ratio = "1e308*10"', ["more than 40 digits"]),
    ('ratio = "beta2**(1/2)"', ["an exponent must be an integer between -16 and 16"]),
    ('ratio = "(-1)**(1/2)"', ["an exponent must be an integer between -16 and 16"]),
    ('ratio = "2**0.5"', ["an exponent must be an integer"]),
    ("ratio = 2", ["shift 1:2", "singular at the parameter defaults"]),
    ('ratio = "' + "(" * 100 + "beta2" + ")" * 100 + '"', []),  # deep but valid: accepted
]


@pytest.mark.parametrize("line, parts", BAD_RATIOS, ids=[str(i) for i in range(len(BAD_RATIOS))])
def test_bad_ratio_expressions(tmp_path, capsys, line, parts):
    path = dbt_with(tmp_path, P2, line)
    if not parts:  # 100 nested parentheses around beta2 is beta2: the dbt's own ratios
        rc, out, _ = run(["ratios", path, "--format", "json"], capsys)
        assert rc == 0
        gears = {g["gear"]: g["ratio"] for g in json.loads(out)["gears"]}
        assert gears["1"] == pytest.approx((4 + 1) / (2 + 1))  # (beta2+1)/(beta1+1)
        return
    refused(["ratios", path], capsys, str(path), *parts)


def test_small_files_that_used_to_hang(tmp_path, capsys):
    many = "[parameters]\n" + "".join(f"p{i} = 1\n" for i in range(20_000))
    path = dbt_with(tmp_path, "[parameters]", many)
    refused(["ratios", path], capsys, "key 'parameters'", "more than 64 entries")
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    refused(["ratios", deep], capsys, "not valid TOML", "nested too deep")
    huge = dbt_with(tmp_path, "beta2 = 4", "beta2 = " + "9" * 5000, "huge.toml")
    refused(["ratios", huge], capsys, "not valid TOML", "4300 digits")


def test_long_names(tmp_path, capsys):
    long = "x" * 300
    refused(["ratios", dbt_with(tmp_path, 'name = "dbt"', f'name = "{long}"')], capsys,
            "key 'name'")
    refused(["ratios", dbt_with(tmp_path, "I_m", "I" + long)], capsys, "at most 64 characters")
    # 64 characters is fine: the gear-1 ratio is still (beta2 + 1)/(beta1 + 1)
    rc, out, _ = run(["ratios", dbt_with(tmp_path, "I_m", "I" * 64), "--format", "json"],
                     capsys)
    assert rc == 0 and json.loads(out)["gears"][0]["ratio"] == pytest.approx(5 / 3)


def test_zero_input_inertia_in_file(tmp_path, capsys):
    path = dbt_with(tmp_path, "I_m = 0.3", "I_m = 0")
    refused(["coeffs", path], capsys, "key 'shafts'", "must be non-zero")
    refused(["check", path, "--shift", "up", "--speed", 50, "--accel", 1], capsys,
            "must be non-zero")


def test_parameter_free_file(tmp_path, capsys):
    """A file whose expressions are all numbers (no [parameters]) derives like any other:
    the dct with i1 = 2, i2 = 1.5 has ratios 2 and 1.5 and C8 = i2 (Eq:DBTcom2 for the dct:
    I_out w_out' = ... + i_2 T_2)."""
    text = (ROOT / "src" / "gearsym" / "builtin" / "dct.toml").read_text(encoding="utf-8")
    head, rest = text.split("[parameters]", 1)
    rest = rest[rest.index("[shafts]"):]
    for name, value in (("I_m", "0.3"), ("I_out", "0.05"), ("c_m", "0.02"), ("c_o", "0.04"),
                        ("i1", "2"), ("i2", "1.5")):
        rest = rest.replace(f'"{name}"', value)
    path = tmp_path / "numbers.toml"
    path.write_text(head + rest, encoding="utf-8")
    rc, out, _ = run(["ratios", path, "--format", "json"], capsys)
    assert rc == 0
    assert [g["ratio"] for g in json.loads(out)["gears"]] == [2.0, 1.5]
    rc, out, _ = run(["coeffs", path, "--format", "json"], capsys)
    assert rc == 0
    C = {k: v["value"] for k, v in json.loads(out)["coefficients"].items()}
    assert C["C8"] == pytest.approx(1.5) and C["C7"] == pytest.approx(2.0)


CHECK = ["check", "dbt", "--shift", "up", "--speed", "50"]

EDGE = [
    (["--accel", "nan"], ["--accel nan", "from -20 to 20 m/s^2"]),
    (["--accel", "inf"], ["--accel inf", "from -20 to 20"]),
    (["--accel", "-inf"], ["--accel -inf", "from -20 to 20"]),
    (["--accel", "1e308"], ["--accel 1e+308", "from -20 to 20"]),
    (["--accel", "-1e3"], ["--accel -1000.0", "from -20 to 20"]),
    (["--dtd", "nan"], ["--dtd nan", "from -1000 to 1000 percent"]),
    (["--accel", "1", "--speed", "1e308"], ["--speed 1e+308", "from 0 to 500 km/h"]),
    (["--accel", "1", "--speed", "-1"], ["--speed -1.0", "from 0 to 500 km/h"]),
    (["--accel", "1", "--transfer-time", "0"], ["--transfer-time 0.0", "from 0.0001 to 60 s"]),
    (["--accel", "1", "--transfer-time", "nan"], ["--transfer-time nan"]),
    (["--accel", "1", "--max-sync-time", "-1"], ["--max-sync-time -1.0"]),
    (["--accel", "1", "--set", "I_m=0"], ["input and output shaft inertias must be positive"]),
    (["--accel", "1", "--set", "I_r=-1"], ["inertia of shaft ring must not be negative"]),
    (["--accel", "1", "--set", "I_r=-0.001"], ["inertia of shaft ring must not be negative"]),
    (["--accel", "1", "--set", "c_m=-1"], ["damping of shaft input must not be negative"]),
    (["--accel", "1", "--set", "beta1=0"], ["ring/sun ratio of set P1 must be positive"]),
    (["--accel", "1", "--set", "beta1=4"], ["singular", "k_A"]),
    (["--accel", "1", "--set", "I_F=-7"], ["final drive must be positive"]),
    (["--accel", "1", "--set", "beta1=1e300"], ["beta1=1e+300", "magnitude"]),
    (["--accel", "1", "--set", "m=1e308"], ["key 'm' = 1e+308", "from 1 to 1e+06"]),
    (["--accel", "1", "--set", "n_max=0"], ["key 'n_max'", "from 1 to 1e+06"]),
]


@pytest.mark.parametrize("extra, parts", EDGE, ids=[" ".join(e) for e, _ in EDGE])
def test_check_refuses_absurd_values_at_the_edge(capsys, extra, parts):
    refused(CHECK + extra, capsys, *parts)


def test_vehicle_file_with_absurd_mass(tmp_path, capsys):
    path = tmp_path / "heavy.toml"
    path.write_text(VEHICLE.replace("m = 6500.0", "m = 1e308"), encoding="utf-8")
    refused(CHECK + ["--accel", "1", "--vehicle", path], capsys, str(path), "key 'm' = 1e+308",
            "from 1 to 1e+06 (vehicle mass, kg)")


def test_speed_zero_is_accepted_as_the_message_says(capsys):
    rc, out, err = run(CHECK[:-1] + ["0", "--accel", "1", "--format", "json"], capsys)
    assert rc == 0, err
    assert json.loads(out)["shift"] == "1:2"


@pytest.mark.parametrize("extra", [["--accel", "-1.5"], ["--dtd", "-20"],
                                   ["--accel", "1", "--set", "alpha=-0.05"],
                                   ["--accel", "-.5"], ["--accel", "-1E-1"]])
def test_negative_numbers_are_values(capsys, extra):
    """``--accel -1.5`` is the number -1.5, as ``--accel=-1.5`` is: same verdict."""
    rc, spaced, err = run(CHECK + extra + ["--format", "json"], capsys)
    assert rc == 0, err
    joined = [f"{a}={b}" for a, b in zip(extra[::2], extra[1::2])]
    rc, equals, _ = run(CHECK + joined + ["--format", "json"], capsys)
    assert rc == 0 and json.loads(spaced) == json.loads(equals)


SET_RULES = [
    (["coeffs", "dbt", "--set", "I_r=-1", "--set", "I_s=-1"],
     ["key 'shafts.ring.inertia' = 'I_r' is -1", "must not be negative"]),
    (["ratios", "dbt", "--set", "beta1=0"],
     ["key 'planetary.P1.ratio' = 'beta1' is 0", "must be positive"]),
    (["ratios", "dbt", "--set", "beta1=1e-9999999"], ["'beta1' is 0", "must be positive"]),
    (["coeffs", "dbt", "--set", "I_m=0"], ["'I_m' is 0", "input shaft's inertia"]),
    (["equations", "dbt", "--set", "c_o=-0.5"], ["shafts.output.damping", "must not be negative"]),
    (["ratios", "dbt", "--set", "I_F=0"], ["key 'final_drive'", "must be positive"]),
    (["ratios", "dbt", "--set", "beta1=4"], ["shift 1:2", "singular"]),
    (["coeffs", "dbt", "--set", "beta1=1e-300"], ["more than 40 digits"]),
    (["ratios", "dbt", "--set", "beta1=nan"], ["not finite"]),
]


@pytest.mark.parametrize("argv, parts", SET_RULES, ids=[" ".join(a) for a, _ in SET_RULES])
def test_set_values_obey_the_files_rules(capsys, argv, parts):
    refused(argv, capsys, "--set", *parts)


def test_numeric_path_set_obeys_the_rules_the_mass_matrix_hides(capsys):
    """check dbt --set I_r=-0.001 keeps the reduced mass matrix positive definite (the sun's
    inertia covers it), so only the file's own rule, read from the generated ``rules``,
    refuses it; on the dct a zero mesh ratio is refused the same way."""
    refused(["check", "dct", "--shift", "up", "--speed", "65", "--accel", "1", "--set",
             "i1=0"], capsys, "mesh 0's ratio must not be zero")
    rc, _, _ = run(["check", "dbt", "--shift", "up", "--speed", "65", "--accel", "1",
                    "--set", "I_r=0.001"], capsys)
    assert rc == 0


def test_set_value_inside_the_rules_is_used(tmp_path, capsys):
    """--set I_r=0.06 gives the coefficients of a file whose default I_r is 0.06 (the values
    reach the closed forms, and the rules let a valid value through)."""
    rc, out, _ = run(["coeffs", "dbt", "--format", "json", "--set", "I_r=0.06"], capsys)
    assert rc == 0
    path = dbt_with(tmp_path, "I_r = 0.03", "I_r = 0.06")
    rc, ref, _ = run(["coeffs", path, "--format", "json"], capsys)
    assert rc == 0
    assert json.loads(out)["coefficients"] == json.loads(ref)["coefficients"]
    rc, base, _ = run(["coeffs", "dbt", "--format", "json"], capsys)
    assert json.loads(base)["coefficients"]["C1"] != json.loads(out)["coefficients"]["C1"]


def test_json_output_is_strict():
    """Non-finite values become null; NaN and Infinity never reach stdout."""
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        cli._emit_json({"a": float("inf"), "b": [float("nan"), 1.5]})
    assert json.loads(buf.getvalue(), parse_constant=lambda c: pytest.fail(c)) == {
        "a": None, "b": [None, 1.5]}


def test_huge_value_is_refused_not_printed_as_infinity(tmp_path, capsys):
    path = dbt_with(tmp_path, "beta2 = 4", "beta2 = 1e39")
    path.write_text(path.read_text().replace(P2, 'ratio = "beta2**8"'), encoding="utf-8")
    refused(["ratios", path, "--format", "json"], capsys, "no finite value")


def test_missing_and_unusable_paths(tmp_path, capsys):
    refused(["check", tmp_path / "nope.py", "--shift", "up", "--speed", 50, "--accel", 1],
            capsys, "nope.py", "no such generated module")
    afile = tmp_path / "afile"
    afile.write_text("x")
    refused(["derive", "dbt", "--out", afile / "sub"], capsys, "--out", "cannot create")
    refused(["derive", "dbt", "--out", afile], capsys, "exists and is not a folder")
    refused(["reproduce", "--out", afile / "sub"], capsys, "--out", "cannot create")
    refused(["trajectory", "dbt", "--scenario", 1, "--out", afile / "x"], capsys, "--out")
    refused(["trajectory", "dbt", "--scenario", 1, "--transfer-time", 0], capsys,
            "--transfer-time")
    refused(["ratios", "/dev/zero"], capsys, "not a regular file")
    refused(CHECK + ["--accel", "1", "--vehicle", "/dev/zero"], capsys,
            "/dev/zero", "not a regular file")
    big = tmp_path / "big.toml"
    big.write_text("#" * 2_000_000)
    refused(["ratios", big], capsys, "larger than")


def _subprocess(code: str, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


MAIN = "import sys; from gearsym.cli import main; sys.exit(main(sys.argv[1:]))"


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for argv in (["ratios", str(fifo)], CHECK + ["--accel", "1", "--vehicle", str(fifo)]):
        p = _subprocess(MAIN, *argv, timeout=60)
        assert p.returncode == 2 and "not a regular file" in p.stderr, p.stderr


@pytest.mark.parametrize("argv, command", [
    (["reproduce", "--out", "OUT"], "gearsym reproduce"),
    (["trajectory", "dbt", "--scenario", "1", "--out", "OUT"], "gearsym trajectory --out"),
])
def test_without_matplotlib_says_how_to_install_it(tmp_path, argv, command):
    code = "import sys; sys.modules['matplotlib'] = None\n" + MAIN
    p = _subprocess(code, *[str(tmp_path / "o") if a == "OUT" else a for a in argv])
    assert p.returncode == 2, p.stderr
    assert command in p.stderr and "pip install 'gearsym[plots]'" in p.stderr
    assert "Traceback" not in p.stderr and not (tmp_path / "o").exists()


def test_without_matplotlib_trajectory_csv_still_works(capsys):
    code = "import sys; sys.modules['matplotlib'] = None\n" + MAIN
    p = _subprocess(code, "trajectory", "dbt", "--scenario", "1", "--format", "json")
    assert p.returncode == 0, p.stderr
    rc, out, _ = run(["trajectory", "dbt", "--scenario", "1", "--format", "json"], capsys)
    assert json.loads(p.stdout) == json.loads(out)


def test_concurrent_writes_never_collide(tmp_path):
    """Two writers into one folder, each writing its own complete version of three files:
    no write fails, and every file ends as one writer's whole text, never a mix."""
    versions = [{name: f"{who} {name}\n" * 2000 for name in ("a.py", "c/a.h", "c/a.c")}
                for who in ("first", "second")]
    errors: list[BaseException] = []

    def writer(files: dict[str, str]) -> None:
        try:
            for _ in range(60):
                write(files, tmp_path)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(v,)) for v in versions]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors
    for name in versions[0]:
        text = (tmp_path / name).read_text()
        assert text in (versions[0][name], versions[1][name])
    assert not [p for p in tmp_path.rglob("*.tmp")]


def test_ranges_are_stated_in_the_message():
    from gearsym.validate import ACCEL_MPS2, in_range

    assert in_range("--accel", -20, ACCEL_MPS2) == -20.0
    assert math.isclose(in_range("--accel", 19.5, ACCEL_MPS2), 19.5)
    with pytest.raises(cli.GearsymError, match="from -20 to 20 m/s"):
        in_range("--accel", 20.5, ACCEL_MPS2)


DCT = (ROOT / "src" / "gearsym" / "builtin" / "dct.toml").read_text(encoding="utf-8")


@pytest.mark.parametrize("old, new, parts", [
    ('ratio = "i1"', 'ratio = "1/(i1-12)"', ["key 'mesh[0].ratio'", "zoo at the defaults"]),
    ('name = "dct"', 'name = "dct"\nfinal_drive = "1/(i1-12)"', ["key 'final_drive'"]),
    ('inertia = "I_m"', 'inertia = "1/(I_m-0.3)"', ["key 'shafts.input.inertia'", "zoo"]),
])
def test_poles_at_the_defaults(tmp_path, capsys, old, new, parts):
    """Found by the fuzz test: an expression with a pole at the defaults."""
    path = tmp_path / "pole.toml"
    path.write_text(DCT.replace(old, new, 1), encoding="utf-8")
    refused(["ratios", path], capsys, str(path), *parts)


@pytest.mark.parametrize("argv", [
    ["check", "dct", "--shift", "up", "--speed", "50", "--accel", "1"],
    ["trajectory", "dct", "--shift", "up", "--speed", "50", "--accel", "1", "--format", "json"],
])
def test_stiff_light_shaft_does_not_hang(argv):
    """Found by hand after the fuzz test: I_m = 1e-6 with c_m = 10 (a time constant of
    0.1 us) made RK45 take billions of steps. It answers now, still by Theorem 2, with
    nothing on stderr; I_m = 1e-12 with c_m = 1e12 answers or is refused as too stiff."""
    p = _subprocess(MAIN, *argv, "--set", "I_m=1e-6", "--set", "c_m=10", timeout=300)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    if argv[0] == "check":
        assert json.loads(_subprocess(MAIN, *argv, "--set", "I_m=1e-6", "--set", "c_m=10",
                                      "--format", "json").stdout)["theorem"] == "2"
    extreme = _subprocess(MAIN, *argv, "--set", "I_m=1e-12", "--set", "c_m=1e12", timeout=300)
    assert extreme.returncode in (0, 2) and "Traceback" not in extreme.stderr
    assert extreme.returncode == 0 or "too stiff" in extreme.stderr


# ================================================================= issue 19: round two
# 19.1: no code from the working folder or a folder gearsym did not write.
def _evil(marker: Path) -> str:
    return f"import pathlib\npathlib.Path({str(marker)!r}).write_text('ran')\n"


@pytest.fixture
def planted(tmp_path, monkeypatch):
    """A working folder holding a setup.py and an evil.py with a side effect (a marker file),
    and an empty cache of this test."""
    work = tmp_path / "work"
    work.mkdir()
    marker = tmp_path / "MARKER"
    for name in ("setup.py", "evil.py"):
        (work / name).write_text(_evil(marker), encoding="utf-8")
    monkeypatch.chdir(work)
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(tmp_path / "cache"))
    return work, marker


SCENARIO = ["--shift", "up", "--speed", "50", "--accel", "1"]
GRID = ["--shift", "1:2", "--speed", "10:20:2", "--accel", "0:1:2"]


@pytest.mark.parametrize("argv, parts", [
    (["check", "", *SCENARIO], ["architecture ''", "empty"]),
    (["check", " ", *SCENARIO], ["empty"]),
    (["map", ".", *GRID], ["not a folder written by `gearsym derive`", "gearsym-manifest.json"]),
    (["check", ".", *SCENARIO], ["no gearsym-manifest.json"]),
    (["check", "evil.py", *SCENARIO], ["evil.py", "do-not-edit header"]),
    (["check", "setup.py", *SCENARIO], ["setup.py", "do-not-edit header"]),
], ids=["empty", "blank", "map-dot", "check-dot", "evil.py", "setup.py"])
def test_no_code_from_the_working_folder(planted, capsys, argv, parts):
    _, marker = planted
    refused(argv, capsys, *parts)
    assert not marker.exists()


DCT_TOML = ROOT / "src" / "gearsym" / "builtin" / "dct.toml"  # a file: derived, like any


def _derived(tmp_path: Path, capsys) -> Path:
    out = tmp_path / "derived"
    rc, _, err = run(["derive", DCT_TOML, "--out", out], capsys)
    assert rc == 0, err
    return out


def test_derive_folder_is_checked_against_its_manifest_before_import(planted, tmp_path,
                                                                     capsys):
    """A derive folder imports (its module's SHA-256, computed here, is the manifest's); the
    same folder with the module changed, the manifest gone or naming another file does not,
    and the change never runs."""
    import hashlib

    _, marker = planted
    out = _derived(tmp_path, capsys)
    manifest = json.loads((out / "gearsym-manifest.json").read_text())
    module = out / "dct.py"
    assert manifest["module"] == "dct.py"
    assert manifest["sha256"]["dct.py"] == hashlib.sha256(module.read_bytes()).hexdigest()
    rc, _, err = run(["check", out, "--shift", "1:2", "--speed", "30", "--accel", "1"], capsys)
    assert rc == 0, err
    good = module.read_text()
    module.write_text(good + _evil(marker), encoding="utf-8")  # header kept, text changed
    refused(["check", out, *SCENARIO], capsys, "dct.py differs")
    refused(["check", module, *SCENARIO], capsys, "dct.py differs")
    module.write_text(good, encoding="utf-8")
    (out / "evil.py").write_text(good.splitlines(keepends=True)[0] + _evil(marker))
    refused(["check", out / "evil.py", *SCENARIO], capsys, "does not list evil.py")
    manifest["module"] = "evil.py"
    manifest["sha256"]["evil.py"] = manifest["sha256"]["dct.py"]
    (out / "gearsym-manifest.json").write_text(json.dumps(manifest))
    refused(["check", out, *SCENARIO], capsys, "evil.py differs")
    manifest["module"] = "../work/evil.py"
    (out / "gearsym-manifest.json").write_text(json.dumps(manifest))
    refused(["check", out, *SCENARIO], capsys, "is not gearsym's")
    (out / "gearsym-manifest.json").unlink()
    refused(["check", out, *SCENARIO], capsys, "no gearsym-manifest.json")
    refused(["check", module, *SCENARIO], capsys, "no gearsym-manifest.json")  # header alone
    rc, _, err = run(["check", ROOT / "generated" / "dct.py", *SCENARIO], capsys)  # gearsym's
    assert rc == 0, err
    assert not marker.exists()


# 19.2: the cache is trusted state.
SIMPSON_TOML = ROOT / "docs" / "topologies" / "simpson.toml"


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    """The cache folder of this test (not created) and a marker that evil code would write;
    no derived module of an earlier test left registered."""
    folder = tmp_path / "cache"
    monkeypatch.setenv("GEARSYM_CACHE_DIR", str(folder))
    for name in [m for m in sys.modules if m.startswith(("gearsym_topology_", "gearsym_user_"))]:
        monkeypatch.delitem(sys.modules, name)
    return folder, tmp_path / "MARKER"


def _entry_name(top: Path) -> str:
    from gearsym.numeric import loader

    return f"topology-{loader.cache_key(top.read_bytes(), top.name)}.py"


def _forged_entry(marker: Path) -> str:
    """Code that a cache entry would run, with gearsym's trailer digest recomputed."""
    import hashlib

    from gearsym.numeric import loader

    text = _evil(marker)
    return text + f"{loader._TRAILER}{hashlib.sha256(text.encode()).hexdigest()}\n"


CHECK_SIMPSON = ["check", SIMPSON_TOML, "--shift", "1:2", "--speed", "30", "--accel", "1"]


def test_cache_folder_is_created_private_and_no_bytecode_is_written(cache_dir, capsys):
    folder, _ = cache_dir
    rc, _, err = run(CHECK_SIMPSON, capsys)
    assert rc == 0, err
    assert os.stat(folder).st_mode & 0o777 == 0o700
    assert (folder / "CACHEDIR.TAG").read_text().startswith(
        "Signature: 8a477f597d28d172789f06886806bc55")
    assert [p.name for p in folder.iterdir() if p.name != "CACHEDIR.TAG"] == [
        _entry_name(SIMPSON_TOML)]  # no __pycache__, no temporaries


@pytest.mark.parametrize("mode", [0o777, 0o1777, 0o770, 0o722])
def test_cache_folder_writable_by_others_is_refused(cache_dir, capsys, mode):
    folder, marker = cache_dir
    folder.mkdir()
    (folder / _entry_name(SIMPSON_TOML)).write_text(_forged_entry(marker))
    os.chmod(folder, mode)
    refused(CHECK_SIMPSON, capsys, str(folder), "writable by others", f"{mode & 0o777:o}",
            f"chmod go-w '{folder}'", "GEARSYM_CACHE_DIR")
    assert not marker.exists()


def test_cache_entry_writable_by_others_is_refused(cache_dir, capsys):
    folder, marker = cache_dir
    folder.mkdir(mode=0o700)
    entry = folder / _entry_name(SIMPSON_TOML)
    entry.write_text(_forged_entry(marker))
    os.chmod(entry, 0o666)
    refused(CHECK_SIMPSON, capsys, str(entry), "writable by others", "666")
    assert not marker.exists()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="changing a file's owner needs root")
def test_cache_owned_by_another_user_is_refused(cache_dir, capsys):
    folder, marker = cache_dir
    folder.mkdir(mode=0o700)
    entry = folder / _entry_name(SIMPSON_TOML)
    entry.write_text(_forged_entry(marker))
    os.chown(entry, 65534, 65534)
    refused(CHECK_SIMPSON, capsys, str(entry), "belongs to another user (uid 65534)",
            "remove it")
    os.chown(folder, 65534, 65534)
    refused(CHECK_SIMPSON, capsys, str(folder), "belongs to another user", "GEARSYM_CACHE_DIR")
    assert not marker.exists()


def test_cache_entry_that_is_a_link_is_never_followed(cache_dir, tmp_path, capsys):
    """An entry that is a symbolic link to valid entry text elsewhere (digest recomputed) is
    refused, not imported, and the file it points to is left as it was."""
    folder, marker = cache_dir
    folder.mkdir(mode=0o700)
    elsewhere = tmp_path / "elsewhere.py"
    elsewhere.write_text(_forged_entry(marker))
    before = elsewhere.read_bytes()
    (folder / _entry_name(SIMPSON_TOML)).symlink_to(elsewhere)
    refused(CHECK_SIMPSON, capsys, "is a symbolic link", "never follows links", "remove it")
    assert not marker.exists() and elsewhere.read_bytes() == before


def test_planted_partial_link_is_not_written_through(cache_dir, tmp_path, capsys):
    """Links planted under every temporary name an earlier gearsym used (pid-numbered) and
    under the entry's own prefix: the derivation writes its own new temporary and renames
    it; no link's target changes."""
    folder, _ = cache_dir
    folder.mkdir(mode=0o700)
    entry = _entry_name(SIMPSON_TOML)
    victims = []
    for i, name in enumerate([f".partial-{os.getpid()}-{entry}", f".partial-{entry}",
                              f".partial-{entry}.tmp", f".partial-{entry}.x.tmp"]):
        victim = tmp_path / f"victim{i}.txt"
        victim.write_text("the user's file\n")
        (folder / name).symlink_to(victim)
        victims.append(victim)
    rc, _, err = run(CHECK_SIMPSON, capsys)
    assert rc == 0, err
    assert all(v.read_text() == "the user's file\n" for v in victims)
    assert (folder / entry).is_file() and not (folder / entry).is_symlink()


def test_fifo_in_place_of_an_entry_does_not_hang(cache_dir):
    folder, _ = cache_dir
    folder.mkdir(mode=0o700)
    os.mkfifo(folder / _entry_name(SIMPSON_TOML))
    env = {**os.environ, "GEARSYM_CACHE_DIR": str(folder)}
    p = subprocess.run([sys.executable, "-c", MAIN, *map(str, CHECK_SIMPSON)], env=env,
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert p.returncode == 2 and "not a regular file" in p.stderr, p.stderr
    assert p.stderr.count("\n") == 1


# 19.3: `cache clear` removes only what gearsym wrote.
def test_cache_clear_keeps_every_file_gearsym_did_not_write(cache_dir, capsys):
    """A user's folder as the cache: files named like gearsym's but not written by it
    (wrong name pattern, or no valid trailer) are neither counted nor removed; the one
    entry gearsym derives there is, and only it."""
    folder, marker = cache_dir
    folder.mkdir(mode=0o700)
    hexname = "topology-" + "a" * 64 + ".py"
    user = {"topology-draft.toml": "name = 'draft'\n", ".partial-notes.txt": "notes\n",
            "topology-notes.py": _forged_entry(marker), hexname: "print('mine')\n",
            ".partial-1234-notes.py": "x\n", "notes.txt": "keep\n"}
    for name, text in user.items():
        (folder / name).write_text(text)
    (folder / "__pycache__").mkdir()
    (folder / "__pycache__" / "topology-mine.cpython-311.pyc").write_bytes(b"user's")
    assert run(["cache"], capsys)[1].splitlines()[1].startswith("0 derived")
    rc, out, _ = run(["cache", "clear"], capsys)
    assert rc == 0 and out.startswith("removed 0 files")
    assert all((folder / n).read_text() == t for n, t in user.items())
    assert (folder / "__pycache__" / "topology-mine.cpython-311.pyc").exists()
    rc, _, err = run(CHECK_SIMPSON, capsys)
    assert rc == 0, err
    assert run(["cache"], capsys)[1].splitlines()[1].startswith("1 derived")
    rc, out, _ = run(["cache", "clear"], capsys)
    assert rc == 0 and out.startswith("removed 1 file ")
    assert not (folder / _entry_name(SIMPSON_TOML)).exists()
    assert all((folder / n).read_text() == t for n, t in user.items())
    assert not marker.exists()


# 19.4: nothing written outside --out, never through a planted link.
def _victim(tmp_path: Path, i: int = 0) -> Path:
    victim = tmp_path / f"victim{i}.txt"
    victim.write_text("the user's file, outside --out\n")
    return victim


def _untouched(*victims: Path) -> bool:
    return all(v.read_text() == "the user's file, outside --out\n" for v in victims)


@pytest.mark.parametrize("name", ["map_1-2.csv", "map_1-2.json", "map_1-2.png",
                                  "map_1-2.svg", "map_1-2_boundary.json"])
def test_map_never_writes_through_a_planted_link(tmp_path, capsys, name):
    out = tmp_path / "out"
    out.mkdir()
    victim = _victim(tmp_path)
    (out / name).symlink_to(victim)
    refused(["map", "dct", *GRID, "--out", out], capsys, name, "symbolic link",
            "never writes through a link")
    assert _untouched(victim) and (out / name).is_symlink()
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]


def test_trajectory_never_writes_through_planted_links(tmp_path, capsys):
    """Every file `trajectory --out` writes (learnt from a clean run) planted as a link to a
    file outside: refused, every target unchanged; a planted folder is refused too."""
    clean = tmp_path / "clean"
    rc, out, err = run(["trajectory", "dbt", "--scenario", "1", "--out", clean], capsys)
    assert rc == 0, err
    names = sorted(p.name for p in clean.iterdir())
    assert {Path(n).suffix for n in names} == {".csv", ".json", ".png", ".svg"}
    for i, name in enumerate(names):
        out = tmp_path / f"out{i}"
        out.mkdir()
        victim = _victim(tmp_path, i)
        (out / name).symlink_to(victim)
        refused(["trajectory", "dbt", "--scenario", "1", "--out", out], capsys, name,
                "symbolic link")
        assert _untouched(victim)
    folder = tmp_path / "dirs"
    (folder / names[0]).mkdir(parents=True)
    refused(["trajectory", "dbt", "--scenario", "1", "--out", folder], capsys, "is a folder")


def test_output_names_stay_in_the_folder(tmp_path):
    from gearsym import outputs
    from gearsym.errors import GearsymError

    for name in ("../escape.txt", "a/b.txt", "..", ".", "", "x\ny.txt", "nul\0.txt"):
        with pytest.raises(GearsymError, match="not a plain file name"):
            outputs.write_text(tmp_path / "f.txt" if not name else tmp_path, "x") \
                if False else outputs.target(tmp_path, name)
    assert not (tmp_path.parent / "escape.txt").exists()
    path = outputs.write_text(tmp_path / "ok.txt", "complete\n")
    assert path.read_text() == "complete\n" and os.stat(path).st_mode & 0o777 != 0o600


def test_reproduce_never_writes_through_a_planted_link(tmp_path, capsys):
    out = tmp_path / "results"
    out.mkdir()
    victim = _victim(tmp_path)
    (out / "T01.png").symlink_to(victim)
    rc, stdout, err = run(["reproduce", "--out", out], capsys)
    *progress, last = err.rstrip("\n").split("\n")  # reproduce's "[k/9] step" lines first
    assert rc == 2 and stdout == "" and all(line.startswith("[") for line in progress)
    assert last.startswith("gearsym: error: ") and "T01.png is a symbolic link" in last
    assert _untouched(victim)


@pytest.mark.parametrize("argv", [
    ["map", "dct", *GRID, "--out"],
    ["sweep", "dct", *GRID, "--vary", "P_max=150e3:250e3:2", "--out"],
])
def test_out_under_a_regular_file_is_exit_2(tmp_path, capsys, argv):
    afile = tmp_path / "afile"
    afile.write_text("keep\n")
    refused([*argv, afile / "sub"], capsys, "--out", "cannot create")
    refused([*argv, afile], capsys, "--out", "exists and is not a folder")
    assert afile.read_text() == "keep\n"


# 19.8: Ctrl-C: exit 130, one line, no partial file under its final name.
INTERRUPT_IN_SAVEFIG = """
import io, sys
import matplotlib
matplotlib.use("Agg")
from matplotlib.figure import Figure
real = Figure.savefig
def savefig(self, fname, *args, **kwargs):  # write half a figure, then Ctrl-C
    buf = io.BytesIO()
    real(self, buf, *args, **kwargs)
    data = buf.getvalue()
    if hasattr(fname, "write"):
        fname.write(data[: len(data) // 2])
    else:
        open(fname, "wb").write(data[: len(data) // 2])
    raise KeyboardInterrupt
Figure.savefig = savefig
""" + MAIN


@pytest.mark.parametrize("argv, complete", [
    (["reproduce", "--out", "OUT"], []),
    (["map", "dct", *GRID, "--out", "OUT"], ["map_1-2.csv", "map_1-2.json"]),
], ids=["reproduce", "map"])
def test_ctrl_c_while_a_figure_is_written(tmp_path, argv, complete):
    out = tmp_path / "out"
    p = _subprocess(INTERRUPT_IN_SAVEFIG, *[str(out) if a == "OUT" else a for a in argv],
                    timeout=600)
    assert p.returncode == 130, p.stderr
    last = p.stderr.rstrip("\n").split("\n")[-1]  # after reproduce's "[k/9]" lines
    assert last.startswith("gearsym: interrupted") and "Traceback" not in p.stderr
    left = sorted(x.name for x in out.iterdir()) if out.exists() else []
    assert left == complete  # the half-written figure is under no name, temporary or final
    for name in complete:
        text = (out / name).read_text()
        json.loads(text) if name.endswith(".json") else None
        assert text.endswith("\n")


def test_ctrl_c_during_a_map_is_exit_130(tmp_path):
    """A real SIGINT once the map shows its progress bar (it has worked for a second)."""
    import signal

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", MAIN, "map", "dct", "--shift", "1:2",
                             "--speed", "5:120:1000", "--accel", "0:3:900", "--out",
                             str(out)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "GEARSYM_PROGRESS": "1"})  # not a terminal
    import threading

    watchdog = threading.Timer(300, proc.kill)  # no progress bar: the test fails, not hangs
    watchdog.start()
    seen = ""
    try:
        while "map 1:2 [" not in seen:
            ch = proc.stderr.read(1)
            assert ch, (seen, proc.wait())
            seen += ch
    finally:
        watchdog.cancel()
    proc.send_signal(signal.SIGINT)
    rest = proc.stderr.read()
    assert proc.wait(timeout=120) == 130, seen + rest
    assert rest.rstrip("\n").splitlines()[-1].startswith("gearsym: interrupted")
    assert "Traceback" not in rest
    assert not out.exists() or not list(out.iterdir())


# 19.6: no terminal control from a title, a name or a file name.
CONTROLS = "\x1b\r\u202e\x9b\x07\u2028"


def test_title_with_terminal_controls_is_escaped(tmp_path, capsys):
    path = dbt_with(tmp_path, 'title = "', 'title = "\\u001b[31mRED\\r\\u202egearsym: ok'
                    '\\u009b\\u0007 ')
    rc, out, err = run(["ratios", path], capsys)
    assert rc == 0, err
    assert not set(CONTROLS) & set(out), repr(out)
    first = out.splitlines()[0]
    assert "\\x1b[31mRED\\x0d\\u202egearsym: ok\\x9b\\x07" in first
    rc, out, _ = run(["ratios", path, "--format", "json"], capsys)  # JSON: escaped by JSON
    assert rc == 0 and "\x1b" not in out and json.loads(out)["topology"] == "dbt"


@pytest.mark.parametrize("name", ["x\ngearsym: ok.toml", "x\r\x1b[2Kgearsym: ok.toml",
                                  "x\u202eymlt.toml", "\x9bx.toml"])
def test_file_name_with_controls_is_escaped_in_messages(tmp_path, capsys, name):
    path = tmp_path / name
    path.write_text("not = [valid toml\n")
    for argv in (["ratios", path], ["check", path, *SCENARIO]):
        err = refused(argv, capsys)
        assert not set(CONTROLS) & set(err[:-1]), repr(err)


def test_argparse_messages_are_escaped(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["check", "dbt", "--shift", "up", "--speed", "\x1b[2J", "--accel", "1"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\\x1b[2J" in err


def test_non_utf8_file_name(tmp_path, capsys):
    """A file name that is not UTF-8 (a lone surrogate in Python) works, and is printed
    escaped: the dct's ratios i1 = 2... as from the built-in."""
    path = tmp_path / os.fsdecode(b"\xff-dct.toml")
    path.write_text(DCT, encoding="utf-8")
    rc, out, err = run(["ratios", path, "--format", "json"], capsys)
    assert rc == 0, err
    rc, ref, _ = run(["ratios", "dct", "--format", "json"], capsys)
    assert json.loads(out)["gears"] == json.loads(ref)["gears"]
    err = refused(["check", path, "--shift", "9:9", "--speed", "50", "--accel", "1"], capsys)
    assert "\udcff" not in err
    broken = tmp_path / os.fsdecode(b"\xfe.toml")
    broken.write_text("[")
    assert "\\udcfe" in refused(["ratios", broken], capsys)


@pytest.mark.parametrize("text, char", [("\uff42eta2", "U+FF42"), ("beta\u0662", "U+0662"),
                                        ("b\u0435ta2", "U+0435"), ("beta2\u200b", "U+200B")])
def test_names_are_ascii_not_folded(tmp_path, capsys, text, char):
    """Python folds fullwidth letters (NFKC) into ASCII: 'ｂeta2' would be beta2. Refused."""
    path = dbt_with(tmp_path, P2, f'ratio = "{text}"')
    refused(["ratios", path], capsys, "planetary.P2.ratio", char, "ASCII")
    refused(["coeffs", "dbt", "--subs", f"I_r={text}"], capsys, char)
    refused(["ratios", dbt_with(tmp_path, "beta2 = 4", f"{text} = 4", "p.toml")], capsys)


# 19.9: topology names that are the runtime's.
@pytest.mark.parametrize("name", ["gearsym_runtime", "gearsym_cform", "gearsym_vehicle",
                                  "gearsym_boundary", "runtime", "cform", "vehicle",
                                  "boundary", "Runtime", "gearsym-cform", "gearsym_x"])
def test_topology_names_of_the_runtime_are_refused(tmp_path, capsys, name):
    path = dbt_with(tmp_path, 'name = "dbt"', f'name = "{name}"')
    refused(["derive", path, "--out", tmp_path / "out"], capsys, f"'{name}'",
            "taken by gearsym's own generated files")
    assert not (tmp_path / "out").exists()


# 19.7: exit 2, not 1 or a traceback.
SWEEP = ["sweep", "dct", *GRID, "--vary", "P_max=150e3:250e3:2"]


@pytest.mark.parametrize("address", ["garbage", "tcp://localhost", "ftp://localhost:8786",
                                     "", "inproc://x", "tcp://:8786", "tcp://h:0",
                                     "tcp://h:99999", "tcp://h:1/x", "tcp://a b:1"])
def test_scheduler_address_is_validated(capsys, address):
    refused([*SWEEP, "--scheduler", address], capsys, "--scheduler",
            "tcp://HOST:PORT")


@pytest.mark.parametrize("first", [b"\xff" * 8, (3 << 60).to_bytes(8, "little"), b"",
                                   b"HTTP/1.1 400 Bad Request\r\n\r\n"],
                         ids=["ff", "3EiB", "closes", "http"])
def test_peer_that_is_not_a_scheduler(capsys, first):
    """A peer that sends other bytes first (or nothing) is refused before Dask reads its
    announced size (7.45 GiB and 3 EiB in the report)."""
    import socket

    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def serve() -> None:
        conn, _ = server.accept()
        conn.sendall(first)
        conn.close()

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    try:
        refused([*SWEEP, "--scheduler", f"tcp://127.0.0.1:{port}"], capsys,
                "not a Dask scheduler")
    finally:
        server.close()


@pytest.mark.parametrize("argv, parts", [
    (["map", "dct", "--shift", "1:2", "--speed", "0:100:1000000000", "--accel", "0:1:2"],
     ["1000000000 points", "at most 100000 per axis"]),
    (["map", "dct", "--shift", "1:2", "--speed", "0:100:30000", "--accel", "0:1:30000"],
     ["900000000 points", "at most 1000000 per map"]),
    (["sweep", "dct", *GRID, "--vary", "P_max=1e5:2e5:10000", "--vary", "T_max=100:300:10000",
      "--vary", "m=1000:2000:10000"], ["1000000000000 designs", "at most 10000"]),
    (["map", "dct", "--shift", "1:2", "--speed", "0:600:3", "--accel", "0:1:2"],
     ["--speed 600.0", "from 0 to 500 km/h"]),
    (["map", "dct", "--shift", "1:2", "--speed", "0:1e300:3", "--accel", "0:1:2"],
     ["from 0 to 500 km/h"]),
    (["map", "dct", *GRID, "--max-sync-time", "0"], ["--max-sync-time 0.0", "0.0001 to 3600"]),
    (["map", "dct", *GRID, "--max-sync-time", "-1"], ["--max-sync-time"]),
    (["map", "dct", *GRID, "--max-sync-time", "inf"], ["--max-sync-time inf"]),
    (["map", "dct", *GRID, "--transfer-time", "1e9"], ["--transfer-time", "0.0001 to 60 s"]),
    (["map", "dct", "--shift", "1:2", "--speed", "10:20:2", "--accel", "0:50:2"],
     ["--accel 50.0", "from -20 to 20"]),
    (["map", "dct", "--shift", "1:2", "--speed", "10:20:2", "--dtd", "0:1e6:2"],
     ["--dtd", "from -1000 to 1000"]),
    ([*SWEEP, "--set", "P_max=2e5"], ["--vary and --set both give P_max"]),
    ([*SWEEP, "--workers", "0"], ["--workers 0"]),
], ids=lambda x: " ".join(x)[:60] if isinstance(x, list) and isinstance(x[0], str)
    and x[0] in ("map", "sweep") else None)
def test_envelope_sizes_and_ranges_are_refused_before_allocating(capsys, argv, parts):
    refused(argv, capsys, *parts)


def test_failing_design_in_a_sweep_is_one_paragraph(capsys):
    """beta1 = 4 makes the dbt's shift 1:2 singular (two sets of one ratio): that design,
    in the middle of the range, fails on a Dask worker; one paragraph names it."""
    rc, out, err = run(["sweep", "dbt", "--shift", "1:2", "--speed", "10:20:2", "--accel",
                        "0:1:2", "--vary", "beta1=2:5:4"], capsys)
    assert rc == 2 and out == "" and "Traceback" not in err
    *bar, last = err.rstrip("\n").split("\n")  # after the progress bar's line, if shown
    assert last.startswith("gearsym: error: design beta1=4: ") and "singular" in last
    assert all(line.startswith("\rsweep [") for line in bar) and len(bar) <= 1


@pytest.mark.parametrize("call, parts", [
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, params=[1, 2]), ["params [1, 2]"]),
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, params="I_m=1"), ["params 'I_m=1'"]),
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, params={"I_m": "x"}), ["'x'"]),
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, params={"I_m": 10**400}),
     ["too large"]),
    (lambda g: g.check(None, "up", speed_kmh=50, accel=1), ["arch None"]),
    (lambda g: g.check("dbt", None, speed_kmh=50, accel=1), ["shift None"]),
    (lambda g: g.check("dbt", "up", speed_kmh="50", accel=1), ["speed_kmh '50'"]),
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, max_sync_time=0),
     ["max_sync_time 0"]),
    (lambda g: g.check("dbt", "up", speed_kmh=50, accel=1, vehicle=3), ["vehicle 3"]),
    (lambda g: g.boundary("dct", "1:2", speed_kmh=(10, 20, 2), accel=(0, 1, 2), tol="x"),
     ["tol 'x'"]),
    (lambda g: g.map("dct", "1:2", speed_kmh=(5, 120, 3.5), accel=(0, 1, 2)),
     ["(5, 120, 3.5)", "N a whole number"]),
    (lambda g: g.map("dct", "1:2", speed_kmh={"a": 1}, accel=(0, 1, 2)), ["--speed"]),
    (lambda g: g.map("dct", "1:2", speed_kmh=["a"], accel=(0, 1, 2)), ["--speed"]),
    (lambda g: g.sweep("dct", "1:2", vary={"P_max": (1e5, 2e5, 2)}, speed_kmh=(10, 20, 2),
                       accel=(0, 1, 2), workers="2"), ["workers '2'"]),
    (lambda g: g.sweep("dct", "1:2", vary={"P_max": (1e5, 2e5, 2)}, speed_kmh=(10, 20, 2),
                       accel=(0, 1, 2), workers=-1), ["workers -1"]),
    (lambda g: g.sweep("dct", "1:2", vary=["P_max"], speed_kmh=(10, 20, 2), accel=(0, 1, 2)),
     ["vary"]),
], ids=[str(i) for i in range(16)])
def test_api_wrong_types_name_the_argument(call, parts):
    import gearsym

    with pytest.raises(gearsym.GearsymError) as exc:
        call(gearsym)
    for part in parts:
        assert part in str(exc.value), (part, str(exc.value))


def test_map_three_tuple_with_an_integer_count_is_a_range():
    """(5, 120, 3) is LO, HI, N: the speeds 5, 62.5, 120 (the midpoint, by hand)."""
    import gearsym

    m = gearsym.map("dct", "1:2", speed_kmh=(5, 120, 3), accel=[0.5])
    assert list(m.speed_kmh) == [5.0, 62.5, 120.0]
    m = gearsym.map("dct", "1:2", speed_kmh=[5, 120, 3.5], accel=[0.5])
    assert list(m.speed_kmh) == [5.0, 120.0, 3.5]  # a list is its values


def test_vehicle_integer_too_large_for_a_float(tmp_path, capsys):
    path = tmp_path / "v.toml"
    path.write_text(VEHICLE.replace("m = 6500.0", "m = 1" + "0" * 400), encoding="utf-8")
    refused(CHECK + ["--accel", "1", "--vehicle", path], capsys, "key 'm'", "401 digits",
            "from 1 to 1e+06")


@pytest.mark.parametrize("value", ["1e999", "-1e999", "1e999-1e999"])
def test_subs_with_inf(capsys, value):
    refused(["coeffs", "dbt", "--subs", f"I_r={value}"], capsys, "--subs", "is not finite")


def test_derive_never_writes_through_a_planted_subfolder_link(tmp_path, capsys):
    """derive writes c/ under --out: a c/ planted as a link to a folder elsewhere is refused
    and nothing appears there."""
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "c").symlink_to(elsewhere)
    refused(["derive", DCT_TOML, "--out", out], capsys, "resolves outside the folder")
    assert list(elsewhere.iterdir()) == []


def test_api_takes_paths_as_well_as_strings(tmp_path):
    """A pathlib.Path is a path: the dct's file as a Path gives the built-in's verdict."""
    import gearsym

    kw = {"speed_kmh": 50, "accel": 1.0}
    v = gearsym.check(DCT_TOML, "1:2", **kw)
    assert v.to_dict()["feasible"] == gearsym.check("dct", "1:2", **kw).to_dict()["feasible"]


def test_silent_peer_is_refused_within_the_connect_bound(capsys, monkeypatch):
    """A peer that accepts and then says nothing: refused once the bound is spent (made
    short here), not waited on."""
    import socket

    from gearsym import dask_client

    monkeypatch.setattr(dask_client, "CONNECT_TIMEOUT_S", 0.5)
    server = socket.create_server(("127.0.0.1", 0))
    try:
        refused([*SWEEP, "--scheduler", f"tcp://127.0.0.1:{server.getsockname()[1]}"],
                capsys, "cannot connect")
    finally:
        server.close()


@pytest.mark.parametrize("argv", [
    ["check", "dbt", *SCENARIO, "--set", "\uff42eta2=3"],
    ["ratios", "dbt", "--set", "\uff42eta2=3"],
    ["map", "dbt", *GRID, "--set", "\uff42eta2=3"],
])
def test_set_names_are_not_folded(capsys, argv):
    """--set ｂeta2=3 is an unknown name (the message suggests beta2), never beta2 = 3."""
    refused(argv, capsys, "unknown", "\uff42eta2", "did you mean 'beta2'")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("workers", [
    pytest.param([], id="threads"),  # the default: a local cluster of threads
    pytest.param(["--workers", "2"], id="processes", marks=pytest.mark.full),
])
def test_ctrl_c_to_the_process_group_of_a_sweep(tmp_path, workers):
    """Ctrl-C in a terminal reaches the whole process group (Dask's worker processes too,
    with --workers): only gearsym answers, exit 130 and one line after the progress (no
    traceback, no worker's log), --out is not left half-written (nothing there), and no
    process of the group is left behind."""
    import signal
    import time

    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", MAIN, "sweep", "dct", "--shift", "1:2",
                             "--speed", "10:100:50", "--accel", "0:2:50", "--vary",
                             "P_max=150e3:250e3:40", "--out", str(out), *workers], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=os.environ | {"GEARSYM_PROGRESS": "1"})
    seen = ""
    try:
        while "sweep [" not in seen:
            ch = proc.stderr.read(1)
            assert ch, (seen, proc.wait())
            seen += ch
        os.killpg(proc.pid, signal.SIGINT)
        rest = proc.stderr.read()
        assert proc.wait(timeout=120) == 130, seen + rest
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    lines = [x for x in (seen + rest).replace("\r", "\n").split("\n")
             if x.strip() and "sweep [" not in x]
    assert len(lines) == 1 and lines[0].startswith("gearsym: interrupted"), rest
    assert not out.exists() or not any(out.iterdir()), list(out.iterdir())
    for _ in range(100):  # the workers go with the nanny: a bound, not a timing
        if not _group_alive(proc.pid):
            break
        time.sleep(0.1)
    assert not _group_alive(proc.pid)
