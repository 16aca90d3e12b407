"""Fuzz the command line with hostile topology text and values (issue 7).

Whatever the input, ``gearsym`` ends with exit status 0 or 2: 0 with strict JSON on stdout
under ``--format json``, 2 with one paragraph on stderr and no traceback; never an internal
error (exit 1) and never a hang. Inputs: mutations of the built-in and docs/topologies
files (expressions from a grammar, extreme numbers, deleted, repeated and inserted lines,
renamed keys), and random command-line values for ``check`` and ``--set``.

Bounded: a fixed number of derandomised examples, each under a time guard (SIGALRM, a
BaseException that ``cli.main`` does not catch), so the file runs in about a minute.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearsym import cli

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
BASES = sorted((ROOT / "src" / "gearsym" / "builtin").glob("*.toml")) + sorted(
    (ROOT / "docs" / "topologies").glob("*.toml"))
TEXTS = [p.read_text(encoding="utf-8") for p in BASES]
GUARD_S = 60  # far above any honest run (the slowest, zf8hp, takes a few seconds)

pytestmark = pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs SIGALRM")


class Hang(BaseException):
    """Raised by the time guard; a BaseException, so ``cli.main`` lets it through."""


def _alarm(signum, frame):
    raise Hang


def run_guarded(argv: list[str], capsys) -> tuple[int, str, str]:
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, GUARD_S)
    try:
        rc = cli.main(argv)
    except Hang:
        pytest.fail(f"no answer within {GUARD_S} s: gearsym {' '.join(argv)}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    out, err = capsys.readouterr()
    return rc, out, err


def assert_contract(argv: list[str], rc: int, out: str, err: str) -> None:
    shown = " ".join(argv)[:2000]
    assert rc in (0, 2), f"exit {rc} for gearsym {shown}: {err}"
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 2:
        assert err.startswith("gearsym: error: ") and err.count("\n") == 1, err
    elif "json" in argv:
        def strict(constant: str):
            raise AssertionError(f"{constant} in JSON output of gearsym {shown}")

        json.loads(out, parse_constant=strict)


# ----------------------------------------------------------------- topology text
NAMES = ["beta1", "beta2", "I_m", "I_out", "i1", "i2", "I_F", "x", "housing", "eval", "_z",
         "T_m", "NAN", "inf", "e"]
NUMBERS = st.one_of(
    st.integers(-10**6, 10**6).map(str),
    st.sampled_from(["0", "0.0", "-0", "1e-324", "5e-324", "1e308", "1e309", "1e-9999999",
                     "9" * 45, "9" * 500, "0.1", "2.5", "1e40", "1e-40", "nan", "inf", "1_0",
                     "0x10", "1j", "True", "None", "..."]),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
)


# Zero or a pole at a built-in's defaults (beta1 = 2, i1 = 12, I_F = 7.2, I_m = 0.3).
POLES = ["(beta1-2)", "1/(beta1-2)", "1/(i1-12)", "(I_F-7.2)", "1/(I_F-7.2)", "(I_m-0.3)",
         "1/(beta2-beta1-2)"]


def expressions(depth: int = 3):
    leaf = st.one_of(NUMBERS, st.sampled_from(NAMES), st.sampled_from(POLES))
    if depth == 0:
        return leaf
    sub = expressions(depth - 1)
    return st.one_of(
        leaf,
        st.tuples(sub, st.sampled_from(["+", "-", "*", "/", "**", "//", "%", "^", "<", "@"]),
                  sub).map(lambda t: f"({t[0]}{t[1]}{t[2]})"),
        sub.map(lambda s: f"-{s}"),
        st.tuples(st.sampled_from(["sqrt", "abs", "__import__", "lambda:"]), sub).map(
            lambda t: f"{t[0]}({t[1]})"),
    )


VALUES = st.one_of(
    expressions().map(lambda e: json.dumps(e)),  # a TOML string holding an expression
    NUMBERS,
    st.sampled_from(['"input"', '"output"', '"ring"', '"sun"', '"brake"', '"clutch"',
                     '"one-way-brake"', '"double-pinion"', "[]", '["B1"]', '["C1", "C2"]',
                     "{}", "true", '"x\\ny"', '"' + "a" * 300 + '"', "[[[[[[1]]]]]]",
                     "{ sun = 30, ring = 30 }", "{ sun = 0, ring = 60 }"]),
)
KEYS = st.sampled_from(["ratio", "inertia", "damping", "role", "kind", "a", "b", "shaft",
                        "sun", "ring", "carrier", "type", "teeth", "final_drive", "name",
                        "title", "1", "2", "R", "beta1", "x" * 70, "housing", "C1", "B1"])


@st.composite
def mutated_topology(draw) -> str:
    text = draw(st.sampled_from(TEXTS))
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["value", "value", "value", "delete", "repeat",
                                     "insert", "rename", "char"]))
        line = lines[i]
        if kind == "value" and "=" in line:
            key, _, _ = line.partition("=")
            lines[i] = f"{key}= {draw(VALUES)}"
        elif kind == "value" and re.search(r'"[^"]*"', line):  # e.g. inline tables
            lines[i] = re.sub(r'"[^"]*"', lambda m: draw(VALUES), line, count=1)
        elif kind == "delete":
            del lines[i]
        elif kind == "repeat":
            lines.insert(i, line)
        elif kind == "insert":
            lines.insert(i, f"{draw(KEYS)} = {draw(VALUES)}")
        elif kind == "rename":
            lines[i] = re.sub(r"\b[A-Za-z_][A-Za-z0-9_]*\b", draw(st.sampled_from(NAMES)),
                              line, count=1)
        else:
            j = draw(st.integers(0, len(line)))
            lines[i] = line[:j] + draw(st.sampled_from(list("[]{}=\"'#\\,.\n\t x0"))) + line[j:]
        if not lines:
            lines = [""]
    return "\n".join(lines)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if math.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(data: dict) -> str:
    """A small TOML writer for the shape of topology files."""
    head, tail = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tail.append(f"[{json.dumps(key)}]")
            tail += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()]
        elif isinstance(value, list) and value and all(isinstance(x, dict) for x in value):
            for item in value:
                tail.append(f"[[{json.dumps(key)}]]")
                tail += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in item.items()]
        else:
            head.append(f"{json.dumps(key)} = {toml_value(value)}")
    return "\n".join(head + tail) + "\n"


PLAUSIBLE = st.one_of(st.integers(-3, 12), st.floats(-1, 20).map(lambda x: round(x, 3)),
                      st.sampled_from([0, 0.0, 1e-9, 1e9, 1e39, 1e41, 2, 4]))


@st.composite
def structured_topology(draw) -> str:
    """A built-in or docs file, parsed, with leaf values replaced and entries dropped or
    copied: deeper than text mutations, since most of it stays valid TOML and the format."""
    data = tomllib.loads(draw(st.sampled_from(TEXTS)))
    tables = [data] + [v for v in data.values() if isinstance(v, dict)]
    tables += [x for v in data.values() if isinstance(v, list) for x in v if isinstance(x, dict)]
    tables += [x for t in list(tables) for x in t.values() if isinstance(x, dict)]
    names = sorted(data.get("parameters", {})) + sorted(data.get("shafts", {})) + sorted(
        data.get("elements", {})) + ["housing", "nope"]
    for _ in range(draw(st.integers(1, 4))):
        table = draw(st.sampled_from(tables))
        if not table:
            continue
        key = draw(st.sampled_from(sorted(table)))
        old = table[key]
        kind = draw(st.sampled_from(["same", "same", "same", "drop", "copy", "any"]))
        if kind == "drop":
            del table[key]
        elif kind == "copy":
            table[draw(st.sampled_from(NAMES + ["3", "R"]))] = old
        elif kind == "same" and isinstance(old, dict):
            continue
        elif kind == "same" and isinstance(old, list):
            table[key] = draw(st.lists(st.sampled_from(names), max_size=3))
        elif kind == "same" and isinstance(old, str):
            table[key] = draw(st.one_of(expressions(2), st.sampled_from(names)))
        elif kind == "same":
            table[key] = draw(PLAUSIBLE)
        else:
            table[key] = draw(st.one_of(PLAUSIBLE, expressions(2), st.sampled_from(names)))
    return to_toml(data)


# GEARSYM_FUZZ_EXAMPLES=N explores further with fresh random examples (not in `make test`).
EXPLORE = int(os.environ.get("GEARSYM_FUZZ_EXAMPLES", "0"))
FUZZ = settings(max_examples=EXPLORE or 60, deadline=None, derandomize=not EXPLORE,
                database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow, HealthCheck.data_too_large])


@FUZZ
@given(text=st.one_of(mutated_topology(), structured_topology()),
       command=st.sampled_from(["ratios", "coeffs", "equations"]))
def test_fuzz_topology_text(tmp_path, capsys, text, command):
    path = tmp_path / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    argv = [command, str(path), "--format", "json"]
    assert_contract(argv, *run_guarded(argv, capsys))


# ----------------------------------------------------------------- command-line values
FLOATS = st.one_of(
    st.floats(-30, 30), st.floats(-1e6, 1e6),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e308, -1e308, math.inf, -math.inf,
                     math.nan, 5e-324, 1e-14, 20.0, -20.0, 500.0]),
)


def number_text(x: float) -> str:
    return repr(x) if math.isfinite(x) else {"inf": "inf", "-inf": "-inf"}.get(repr(x), "nan")


SET_NAMES = st.sampled_from(["I_m", "I_out", "I_r", "I_s", "c_m", "c_o", "beta1", "beta2",
                             "I_F", "i1", "i2", "m", "r_w", "A_f", "C_d", "C_r", "rho", "g",
                             "alpha", "k", "d", "P_max", "T_max", "n_max", "dTdt_max", "nope",
                             ""])
SETS = st.lists(st.tuples(SET_NAMES, FLOATS).map(lambda t: f"{t[0]}={number_text(t[1])}"),
                max_size=3)


@FUZZ
@given(arch=st.sampled_from(["dct", "dct-owc", "dbt", "dbt-owc"]),
       shift=st.sampled_from(["up", "down", "1:2", "2:1", "1:1", "3:4", "x"]),
       speed=FLOATS, how=st.sampled_from(["--accel", "--dtd"]), value=FLOATS,
       transfer=st.one_of(st.none(), FLOATS), sets=SETS,
       command=st.sampled_from(["check", "check", "trajectory"]))
def test_fuzz_check_values(capsys, arch, shift, speed, how, value, transfer, sets, command):
    how = "--accel" if command == "trajectory" else how
    argv = [command, arch, "--shift", shift, "--speed", number_text(speed), how,
            number_text(value), "--format", "json"]
    if transfer is not None:
        argv += ["--transfer-time", number_text(transfer)]
    for item in sets:
        argv += ["--set", item]
    assert_contract(argv, *run_guarded(argv, capsys))


@FUZZ
@given(arch=st.sampled_from(["dct", "dbt", "dbt-owc"]),
       command=st.sampled_from(["ratios", "coeffs", "equations"]), sets=SETS)
def test_fuzz_symbolic_sets(capsys, arch, command, sets):
    argv = [command, arch, "--format", "json"]
    for item in sets:
        argv += ["--set", item]
    assert_contract(argv, *run_guarded(argv, capsys))
