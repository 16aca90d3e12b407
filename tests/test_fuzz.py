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


@pytest.fixture(autouse=True, scope="module")
def _symbolic_budget_below_the_guard():
    """The symbolic commands' time budget (gearsym.budget) below the guard: a derivation of
    very high degree must end with its exit 2, not run into the guard (issue 19 item 5)."""
    old = os.environ.get("GEARSYM_SYMBOLIC_BUDGET_S")
    os.environ["GEARSYM_SYMBOLIC_BUDGET_S"] = str(GUARD_S / 3)
    yield
    if old is None:
        os.environ.pop("GEARSYM_SYMBOLIC_BUDGET_S", None)
    else:
        os.environ["GEARSYM_SYMBOLIC_BUDGET_S"] = old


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


# ----------------------------------------------------------------- the model cache (issue 19)
DCT_TOML = ROOT / "src" / "gearsym" / "builtin" / "dct.toml"
FEW = settings(FUZZ, max_examples=EXPLORE or 20)


@pytest.fixture(scope="module")
def derived_entry(tmp_path_factory):
    """The dct's topology file under a name of its own, and its valid cache entry (derived
    once here, copied into each example's cache)."""
    from gearsym.numeric import loader

    base = tmp_path_factory.mktemp("entry")
    top = base / "fuzzdct.toml"
    top.write_text(DCT_TOML.read_text(encoding="utf-8"), encoding="utf-8")
    old = os.environ.get(loader.CACHE_ENV)
    os.environ[loader.CACHE_ENV] = str(base / "cache")
    try:
        module = loader.load_module(str(top))
    finally:
        if old is None:
            del os.environ[loader.CACHE_ENV]
        else:
            os.environ[loader.CACHE_ENV] = old
    sys.modules.pop(module.__name__, None)
    (entry,) = (base / "cache").glob("topology-*.py")
    return top, entry.name, entry.read_bytes()


KINDS = ["valid", "forged", "forged-digest", "garbage", "link", "fifo", "folder"]


@FEW
@given(folder_mode=st.sampled_from([0o700, 0o755, 0o750, 0o775, 0o777, 0o1777]),
       plants=st.lists(st.tuples(
           st.sampled_from(["ENTRY", "topology-draft.toml", ".partial-notes.txt",
                            ".partial-ENTRY.x.tmp", "topology-" + "0" * 64 + ".py",
                            "__pycache__", "CACHEDIR.TAG", "notes"]),
           st.sampled_from(KINDS), st.sampled_from([0o600, 0o644, 0o664, 0o666])),
           max_size=5, unique_by=lambda t: t[0]),
       command=st.sampled_from(["check", "cache", "clear"]))
def test_fuzz_cache_folder(tmp_path_factory, capsys, derived_entry, folder_mode, plants,
                           command):
    """Whatever the cache folder holds: exit 0 or 2, no planted code runs, no file outside
    changes, and nothing gearsym did not write is removed."""
    import hashlib

    from gearsym.numeric import loader

    top, entry_name, entry_bytes = derived_entry
    tmp = tmp_path_factory.mktemp("fuzzcache")
    folder, marker, victim = tmp / "cache", tmp / "MARKER", tmp / "victim.txt"
    victim.write_text("outside\n")
    folder.mkdir()
    code = f"open({str(marker)!r}, 'w').write('ran')\n"
    forged = code + f"{loader._TRAILER}{hashlib.sha256(code.encode()).hexdigest()}\n"
    theirs = {}
    for name, kind, mode in plants:
        path = folder / name.replace("ENTRY", entry_name)
        if kind == "forged-digest" and path.name == entry_name and mode & 0o022 == 0 \
                and folder_mode & 0o022 == 0:
            kind = "forged"  # a private entry of the user's own is the user's code
        content = {"valid": entry_bytes, "forged": code.encode(), "garbage": b"\x00\xff(",
                   "forged-digest": forged.encode()}.get(kind)
        if kind == "link":
            path.symlink_to(victim)
        elif kind == "fifo":
            os.mkfifo(path)
        elif kind == "folder":
            path.mkdir()
        else:
            path.write_bytes(content)
            os.chmod(path, mode)
            if not (kind == "valid" and path.name == entry_name):
                theirs[path] = content
    os.chmod(folder, folder_mode)
    for name in [m for m in sys.modules if m.startswith("gearsym_topology_")]:
        del sys.modules[name]
    old = os.environ.get(loader.CACHE_ENV)
    os.environ[loader.CACHE_ENV] = str(folder)
    try:
        argv = {"check": ["check", str(top), "--shift", "1:2", "--speed", "50", "--accel",
                          "1", "--format", "json"],
                "cache": ["cache"], "clear": ["cache", "clear"]}[command]
        assert_contract(argv, *run_guarded(argv, capsys))
    finally:
        if old is None:
            del os.environ[loader.CACHE_ENV]
        else:
            os.environ[loader.CACHE_ENV] = old
        for name in [m for m in sys.modules if m.startswith("gearsym_topology_")]:
            del sys.modules[name]
    assert not marker.exists(), plants
    assert victim.read_text() == "outside\n"
    for path, content in theirs.items():
        if path.name == entry_name and command == "check" and content != forged.encode():
            continue  # a damaged entry of gearsym's own is derived again
        assert path.read_bytes() == content, (path.name, plants)


# ----------------------------------------------------------------- output folders (issue 19)
MAP_OUT = ["map", "dct", "--shift", "1:2", "--speed", "10:20:2", "--accel", "0:1:2", "--out"]
MAP_FILES = ["map_1-2.csv", "map_1-2.json", "map_1-2.png", "map_1-2.svg",
             "map_1-2_boundary.json"]


@FEW
@given(plants=st.lists(st.tuples(st.sampled_from([*MAP_FILES, "other.txt", ".map_1-2.csv.x.tmp"]),
                                 st.sampled_from(["link", "dangling", "folder", "file",
                                                  "fifo"])),
                       max_size=3, unique_by=lambda t: t[0]))
def test_fuzz_output_folder(tmp_path_factory, capsys, plants):
    """Whatever --out holds: exit 0 or 2, nothing outside it changes or appears, no
    temporary is left, and on success every output is a regular file."""
    tmp = tmp_path_factory.mktemp("fuzzout")
    out, victim = tmp / "out", tmp / "victim.txt"
    out.mkdir()
    victim.write_text("outside\n")
    for name, kind in plants:
        path = out / name
        if kind == "link":
            path.symlink_to(victim)
        elif kind == "dangling":
            path.symlink_to(tmp / "created-outside")
        elif kind == "folder":
            path.mkdir()
        elif kind == "fifo":
            os.mkfifo(path)
        else:
            path.write_text("the user's\n")
    argv = [*MAP_OUT, str(out)]
    rc, stdout, err = run_guarded(argv, capsys)
    assert_contract(argv, rc, stdout, err)
    assert victim.read_text() == "outside\n" and not (tmp / "created-outside").exists()
    assert sorted(p.name for p in tmp.iterdir()) == ["out", "victim.txt"]
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")
                and p.name != ".map_1-2.csv.x.tmp"]
    if rc == 0:
        for name in MAP_FILES:
            assert (out / name).is_file() and not (out / name).is_symlink()


# ----------------------------------------------------------------- Ctrl-C (issue 19)
@pytest.fixture(scope="module")
def map_reference(tmp_path_factory):
    """The files of an uninterrupted `map --out` (the CSV and JSON are deterministic)."""
    out = tmp_path_factory.mktemp("reference") / "out"
    assert cli.main([*MAP_OUT, str(out)]) == 0
    return {p.name: p.read_bytes() for p in out.iterdir()}


@FEW
@given(at=st.integers(0, 12))
def test_fuzz_interrupt_while_writing(tmp_path_factory, capsys, monkeypatch, map_reference,
                                      at):
    """Ctrl-C at the ``at``-th step of writing (a file's start or its rename): exit 130 and
    one line; every file under its final name is whole (the reference's bytes, or a
    complete figure); no temporary is left."""
    from gearsym import outputs

    out = tmp_path_factory.mktemp("interrupt") / "out"
    calls = []
    real = outputs.target

    def target(folder, name):
        calls.append(name)
        if len(calls) == at + 1:
            raise KeyboardInterrupt
        return real(folder, name)

    monkeypatch.setattr(outputs, "target", target)
    argv = [*MAP_OUT, str(out)]
    rc, stdout, err = run_guarded(argv, capsys)
    monkeypatch.setattr(outputs, "target", real)
    finished = len(calls) <= at
    assert rc == (0 if finished else 130), err
    if not finished:
        assert err.rstrip("\n").split("\n")[-1].startswith("gearsym: interrupted")
        assert "Traceback" not in err
    for p in out.iterdir():
        assert not p.name.endswith(".tmp"), p.name
        data = p.read_bytes()
        if p.suffix in (".csv", ".json"):
            assert data == map_reference[p.name], p.name
        elif p.suffix == ".png":
            assert data.endswith(b"IEND\xaeB`\x82"), p.name
        else:
            assert data.rstrip().endswith(b"</svg>"), p.name
