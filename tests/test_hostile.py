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
