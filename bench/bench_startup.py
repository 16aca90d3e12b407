"""Benchmark: start-up of the ``gearsym`` command, without SymPy on the numeric path.

Each figure is the wall time of a fresh Python process (median of ``--repeat`` runs, the
variants interleaved), against a naive baseline measured in the same run:

(a) CLI start-up (``gearsym --version``) and (b) a built-in check (``gearsym check dct --shift
    up --speed 65 --accel 1.0``): as now, against the same call that first imports what the
    code before issue 9 imported on every start (SymPy, ``gearsym.symbolic.topology`` and
    ``gearsym.symbolic.model``);
(c) a check on a topology file (``docs/topologies/simpson.toml``) with the model cache warm,
    against the same call with an empty cache folder each time (a SymPy derivation, as every
    call was before the cache).

Every process must agree on the verdict, and the processes of the numeric path must load no
SymPy (checked in each of them).

    python bench/bench_startup.py [--repeat N]

Run on one core: taskset -c 0 python bench/bench_startup.py
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIMPSON = ROOT / "docs" / "topologies" / "simpson.toml"
OLD_IMPORTS = "import sympy, gearsym.symbolic.topology, gearsym.symbolic.model\n"
PROGRAM = """
import contextlib, io, json, sys
{imports}from gearsym.cli import main
out = io.StringIO()
with contextlib.redirect_stdout(out):
    try:
        status = main({argv!r})
    except SystemExit as exc:
        status = exc.code
text = out.getvalue()
feasible = json.loads(text)["feasible"] if text.startswith("{{") else None
print(json.dumps({{"status": status, "feasible": feasible, "sympy": "sympy" in sys.modules}}))
"""
CHECK = ["check", "dct", "--shift", "up", "--speed", "65", "--accel", "1.0", "--format", "json"]
CHECK_FILE = ["check", str(SIMPSON), "--shift", "1:2", "--speed", "50", "--accel", "1.0",
              "--format", "json"]


def run(argv: list[str], imports: str = "", cache: Path | None = None) -> tuple[float, dict]:
    """Wall time of one process, and what it reported."""
    env = dict(os.environ)
    if cache is not None:
        env["GEARSYM_CACHE_DIR"] = str(cache)
    code = PROGRAM.format(imports=imports, argv=argv)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       check=True)
    elapsed = time.perf_counter() - t0
    return elapsed, json.loads(r.stdout.strip().splitlines()[-1])


def compare(label: str, new, old, repeat: int, new_sympy: bool = False) -> tuple[float, float]:
    """Median times of ``new()`` and ``old()`` (interleaved); checks that they agree."""
    times_new, times_old = [], []
    for _ in range(repeat):
        for fn, times in ((new, times_new), (old, times_old)):
            elapsed, report = fn()
            times.append(elapsed)
            if fn is new:
                assert report["sympy"] == new_sympy, (label, report)
                first_new = report
            else:
                first_old = report
        assert first_new["status"] == first_old["status"] == 0, (label, first_new, first_old)
        assert first_new["feasible"] == first_old["feasible"], (label, first_new, first_old)
    a, b = statistics.median(times_new), statistics.median(times_old)
    print(f"{label:<44} {a * 1e3:8.0f} ms {b * 1e3:8.0f} ms {b / a:8.1f}x")
    return a, b


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(f"gearsym start-up, {datetime.date.today()}, median of {args.repeat} processes, "
          f"Python {sys.version.split()[0]}")
    print(f"{'':<44} {'now':>11} {'baseline':>11} {'speed-up':>9}")
    with tempfile.TemporaryDirectory(prefix="gearsym-bench-") as tmp:
        warm = Path(tmp) / "warm"
        run(CHECK_FILE, cache=warm)  # fill the cache once
        cold = iter(range(10**6))
        compare("gearsym --version (baseline: + SymPy)",
                lambda: run(["--version"], cache=warm),
                lambda: run(["--version"], OLD_IMPORTS, cache=warm), args.repeat)
        compare("check dct, built-in (baseline: + SymPy)",
                lambda: run(CHECK, cache=warm),
                lambda: run(CHECK, OLD_IMPORTS, cache=warm), args.repeat)
        compare("check simpson.toml, cached (baseline: derived)",
                lambda: run(CHECK_FILE, cache=warm),
                lambda: run(CHECK_FILE, cache=Path(tmp) / f"cold{next(cold)}"), args.repeat)


if __name__ == "__main__":
    main()
