"""Untrusted text and names from a topology file stay inert in the generated Python and C.

Every string that reaches generated code goes through ``codegen.render.py_literal`` (Python)
or ``c_text`` (C); every name is mangled (``_kw_<keyword>`` in Python, ``p_<name>`` in C).
Hostile titles and file names are rendered, the module imported and the C compiled; nothing
may run, and the module and the object files hold exactly the names they should. Parameter
names that are C macros, keywords of either language or NumPy/math/builtin names give the
same constants as a plain-named copy of the topology.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import math
import shutil
import subprocess
import tokenize
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from gearsym import codegen
from gearsym.codegen.render import c_text, py_literal, py_text
from gearsym.numeric import adapters
from gearsym.symbolic.topology import parse

CC = shutil.which("cc") or shutil.which("gcc")
NM = shutil.which("nm")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]

DCT = """
name = "hostile"
title = {title}
[parameters]
I_m = 0.3
I_out = 0.05
c_m = 0.02
c_o = 0.04
i1 = 12
i2 = 6
[shafts]
input  = {{ inertia = "I_m",   damping = "c_m", role = "input" }}
output = {{ inertia = "I_out", damping = "c_o", role = "output" }}
g1 = {{}}
g2 = {{}}
[[mesh]]
a = "g1"
b = "output"
ratio = {ratio}
[[mesh]]
a = "g2"
b = "output"
ratio = "i2"
[elements]
C1 = {{ kind = "clutch", a = "input", b = "g1" }}
C2 = {{ kind = "clutch", a = "input", b = "g2" }}
[gears]
1 = ["C1"]
2 = ["C2"]
"""

HOSTILE = [
    'x"; import os; os.system("touch PWNED") ; _z = "',
    "x'''; import os; os.system('touch PWNED') ; _z = '''",
    'x"""\nimport os\nos.system("touch PWNED")\n"""',
    "*/ #error boom /*\n#error boom\n",
    "a ??/\n#error trigraph\n// \\\n#error continued",
    "\r\x0c\x0b\x00\u2028\u2029 \\x41 \\N{BULLET} \U0001F600 é",
]


def toml_string(text: str) -> str:
    """A TOML basic string holding ``text`` exactly (JSON escapes are TOML's)."""
    import json

    return json.dumps(text, ensure_ascii=False)


def topology(title: str = "plain", ratio: str = "i1"):
    return parse(DCT.format(title=toml_string(title), ratio=toml_string(ratio)), "<test>")


def import_module(path: Path):
    spec = importlib.util.spec_from_file_location(f"gearsym_safety_{abs(hash(path))}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PUBLIC = {"NAME", "TITLE", "PARAMETERS", "ELEMENTS", "GEARS", "SHIFTS", "ratios",
          "final_drive", "rules", "constants_1_2", "constants_2_1"}


def write(top, command: str, out: Path) -> dict[str, Path]:
    files = codegen.architecture_files(top, command)
    for rel, text in files.items():
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text(text, encoding="utf-8", newline="\n")
    return {rel: out / rel for rel in files}


def compile_c(paths: list[Path], tmp: Path) -> list[str]:
    """Compile each C source alone; the external symbols the objects define."""
    symbols = []
    for src in paths:
        obj = tmp / (src.stem + ".o")
        r = subprocess.run([CC, *CFLAGS, "-c", str(src), "-o", str(obj)], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert r.stderr == ""
        if NM:
            out = subprocess.run([NM, "-g", "--defined-only", str(obj)], capture_output=True,
                                 text=True, check=True).stdout
            symbols += [line.split()[-1] for line in out.splitlines() if line.strip()]
    return symbols


# ------------------------------------------------------------------ the escaping functions
@settings(max_examples=300, deadline=None)
@given(st.text())
def test_py_literal_is_the_text_and_inert(text):
    lit = py_literal(text)
    assert ast.literal_eval(lit) == text
    assert all(" " <= ch <= "~" for ch in lit)
    inner = py_text(text)
    assert '"' not in inner and "\n" not in inner
    # inert in a comment, in a docstring and as a value
    tree = ast.parse(f'"""{inner}"""\n# {inner}\nX = {lit}\n')
    assert [type(n) for n in tree.body] == [ast.Expr, ast.Assign]


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_c_text_cannot_close_or_continue_a_comment(text):
    out = c_text(text)
    assert all(" " <= ch <= "~" for ch in out)
    for bad in ("*/", "/*", "??", "\\", '"'):
        assert bad not in out


# ------------------------------------------------------------------ hostile strings
@pytest.mark.parametrize("title", HOSTILE, ids=range(len(HOSTILE)))
def test_hostile_title_and_file_name_stay_text(title, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    top = topology(title)
    command = f"`gearsym derive {title} --out DIR`"  # a file name is as hostile as a title
    files = write(top, command, tmp_path / "out")
    mod = import_module(files["hostile.py"])
    assert not (tmp_path / "PWNED").exists()
    assert mod.TITLE == title and mod.NAME == "hostile"
    assert {n for n in vars(mod) if not n.startswith("_")} == PUBLIC
    assert set(mod.SHIFTS) == {"1:2", "2:1"}
    # In Python the hostile text is only ever inside comments and string literals.
    with open(files["hostile.py"], "rb") as fh:
        code = " ".join(t.string for t in tokenize.tokenize(fh.readline)
                        if t.type not in (tokenize.COMMENT, tokenize.STRING))
    for word in ("PWNED", "system", "boom", "trigraph"):
        assert word not in code
    if CC is None:
        pytest.skip("no C compiler")
    for rel, path in files.items():  # and in C only inside comments
        if rel.endswith((".c", ".h")):
            code = subprocess.run([CC, "-fpreprocessed", "-dD", "-E", "-P", str(path)],
                                  capture_output=True, text=True, check=True).stdout
            for word in ("PWNED", "system", "boom", "trigraph"):
                assert word not in code, rel
    symbols = compile_c([p for r, p in files.items() if r.endswith(".c")], tmp_path)
    if NM:
        assert "gearsym_hostile_default_params" in symbols
        assert all(s.startswith("gearsym_") for s in symbols), symbols
    assert not (tmp_path / "PWNED").exists()


# ------------------------------------------------------------------ hostile names
NAMES = ["NAN", "INFINITY", "HUGE_VAL", "int", "long", "class", "lambda", "np", "exp",
         "float", "None", "True", "p", "c", "s", "errno", "EOF", "M_PI", "main", "sizeof"]


def renamed(top, mapping: dict[str, str]):
    """``top`` with parameters renamed (past the parser, which refuses keywords today)."""
    subs = {top.symbols[a]: sp.Symbol(b, **top.symbols[a].assumptions0)
            for a, b in mapping.items()}

    def fix(value):
        if isinstance(value, sp.Basic):
            return value.xreplace(subs)
        if isinstance(value, tuple):
            return tuple(fix(v) for v in value)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return dataclasses.replace(value, **{f.name: fix(getattr(value, f.name))
                                                 for f in dataclasses.fields(value)})
        return value

    new = fix(top)
    return dataclasses.replace(
        new, parameters={mapping.get(k, k): v for k, v in top.parameters.items()},
        symbols={mapping.get(k, k): subs.get(v, v) for k, v in top.symbols.items()})


@pytest.mark.parametrize("names", [NAMES[:6], NAMES[6:12], NAMES[12:18], NAMES[14:]],
                         ids=lambda n: "-".join(n))
def test_any_identifier_is_a_safe_parameter_name(names, tmp_path):
    plain = topology()
    mapping = dict(zip(plain.parameters, names))
    top = renamed(plain, mapping)
    files = write(top, "`gearsym derive x.toml --out DIR`", tmp_path)
    mod = import_module(files["hostile.py"])
    assert list(mod.PARAMETERS) == [mapping[k] for k in plain.parameters]
    ref = import_module(write(plain, "`x`", tmp_path / "plain")["hostile.py"])
    rng = np.random.default_rng(3)
    values = {k: float(v) * rng.uniform(0.5, 2) for k, v in plain.parameters.items()}
    for shift in ("1:2", "2:1"):
        fn = getattr(mod, mod.SHIFTS[shift]["constants"])
        got = adapters.call(fn, {mapping[k]: v for k, v in values.items()})
        want = adapters.call(getattr(ref, ref.SHIFTS[shift]["constants"]), values)
        assert got == want
    if CC is None:
        pytest.skip("no C compiler")
    fields = "\n".join(f"    p.p_{n} = {values[k]!r};" for k, n in mapping.items())
    main = tmp_path / "c" / "main.c"
    main.write_text(f"""#include <stdio.h>
#include "hostile.h"
int main(void)
{{
    gearsym_hostile_params p;
    gearsym_hostile_constants c;
{fields}
    if (gearsym_hostile_constants_of(GEARSYM_HOSTILE_SHIFT_2_1, &p, &c) != 0) return 1;
    printf("%.17g %.17g %.17g %.17g\\n", c.C7, c.I_in, c.d22, c.r_A);
    return 0;
}}
""")
    exe = tmp_path / "main"
    r = subprocess.run([CC, *CFLAGS, "-I", str(tmp_path / "c"), str(main),
                        *(str(p) for r_, p in files.items() if r_.endswith(".c")), "-o",
                        str(exe), "-lm"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    out = [float(x) for x in subprocess.run([str(exe)], capture_output=True, text=True,
                                            check=True).stdout.split()]
    want = adapters.call(getattr(ref, ref.SHIFTS["2:1"]["constants"]), values)
    assert out == pytest.approx([want[k] for k in ("C7", "I_in", "d22", "r_A")], rel=1e-15)


# ------------------------------------------------------------------ integers beyond 2^63
def test_integer_constants_beyond_int64_are_doubles_in_c(tmp_path):
    """``ratio = "i1*10**16*10**4"``: C once wrapped 10^20 to 7766279631452241920. The C
    fills the constants, then refuses them (GEARSYM_BAD_INPUT: a ratio of 1.2e21 is beyond
    GEARSYM_MAX_CONSTANT, the bound a TCU's arithmetic keeps); what it filled is the double."""
    top = topology(ratio="i1*10**16*10**4")
    files = write(top, "`x`", tmp_path)
    mod = import_module(files["hostile.py"])
    want = 12 * 10**20
    assert adapters.call(mod.ratios, dict(mod.PARAMETERS))["1"] == pytest.approx(want,
                                                                               rel=1e-15)
    if CC is None:
        pytest.skip("no C compiler")
    main = tmp_path / "c" / "main.c"
    main.write_text("""#include <stdio.h>
#include "hostile.h"
int main(void)
{
    gearsym_hostile_params p;
    gearsym_hostile_constants c;
    gearsym_hostile_default_params(&p);
    if (gearsym_hostile_constants_of(GEARSYM_HOSTILE_SHIFT_1_2, &p, &c) != GEARSYM_BAD_INPUT)
        return 1;
    printf("%.17g\\n", c.r_A);
    return 0;
}
""")
    exe = tmp_path / "main"
    r = subprocess.run([CC, *CFLAGS, "-I", str(tmp_path / "c"), str(main),
                        *(str(p) for r_, p in files.items() if r_.endswith(".c")), "-o",
                        str(exe), "-lm"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    got = float(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert math.isfinite(got) and got == pytest.approx(want, rel=1e-15)
