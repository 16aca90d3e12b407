"""Compiling and driving the generated C of generated/c, shared by the C tests.

A test writes a harness (C source reading requests from stdin, one a line, and printing one
line of results each); :func:`compile_harness` builds it with every generated/c/*.c under
-std=c99 -Wall -Wextra -Werror -pedantic -O2, and :func:`run_harness` sends the requests and
parses the answers.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CDIR = ROOT / "generated" / "c"
SOURCES = sorted(CDIR.glob("*.c"))
#: Shipped once, next to every architecture: generated C-form and vehicle, hand-written runtime.
SHARED = ("gearsym_boundary", "gearsym_cform", "gearsym_runtime", "gearsym_vehicle")
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
CC = shutil.which("cc") or shutil.which("gcc")

#: The harnesses' input and output: read n doubles from stdin, print one at full precision.
HARNESS_IO = r"""static int read_doubles(double *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (scanf("%lf", &v[i]) != 1) {
            return 0;
        }
    }
    return 1;
}

static void put(double x)
{
    printf(" %.17g", x);
}
"""


def compile_harness(source: str, tmp: Path, extra: tuple[Path, ...] = ()) -> Path:
    """``source`` compiled and linked with every generated C source and the ``extra`` ones
    (an architecture of a ``gearsym derive`` folder: its header found next to it); the
    executable."""
    src = tmp / "harness.c"
    src.write_text(source, encoding="utf-8")
    exe = tmp / "harness"
    dirs = [a for d in dict.fromkeys(p.parent for p in extra) for a in ("-I", str(d))]
    r = subprocess.run([CC, *CFLAGS, "-I", str(CDIR), *dirs, str(src),
                        *map(str, (*SOURCES, *extra)), "-o", str(exe), "-lm"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"compile failed:\n{r.stderr}"
    return exe


def token(x) -> str:
    if isinstance(x, (float, np.floating)):
        return repr(float(x))  # shortest round-trip text: strtod reads back the same double
    return str(x)


def run_harness(exe: Path, requests: list[list]) -> list[list[float]]:
    """Send requests (lists of tokens) and parse one result line per request."""
    text = "".join(" ".join(token(x) for x in req) + "\n" for req in requests)
    r = subprocess.run([str(exe)], input=text, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert len(lines) == len(requests)
    return [[float(x) for x in line.split()] for line in lines]


def rng_for(*key) -> np.random.Generator:
    return np.random.default_rng([20261213, *(sum(map(ord, str(k))) for k in key)])
