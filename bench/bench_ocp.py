"""The optimal-control oracle against the theorems (issue 16.2): random cells per shift,
warm-started along a row of the map; agreement counts, oracle time per cell (median and
95th percentile), an example cell of each disagreement.

    .venv/bin/python bench/bench_ocp.py                  # 200 cells, built-ins + docs shifts
    .venv/bin/python bench/bench_ocp.py --cells 40 --arch dct --json out.json

Each cell: a speed uniform in (5 km/h, 95 % of the speed at which gear A, or gear B for a
downshift, reaches the motor speed limit) and a driver torque demand uniform in 5-100 %
(fixed seed); rows of ten demands share a speed and are solved in order, each from the
previous cell's solution. Times are wall clock and, in brackets, this process's CPU time
(the cost on one core when the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from gearsym.numeric import ocp
from gearsym.numeric.check import check
from gearsym.numeric.setup import setup
from gearsym.units import KMH

ROOT = Path(__file__).resolve().parents[1]
BUILTIN = ("dct", "dct-owc", "dbt", "dbt-owc")
DOCS = tuple(str(p) for p in sorted((ROOT / "docs" / "topologies").glob("*.toml")))
ROW = 10


def label(th: bool | None, found: bool) -> str:
    """The agreement class of one cell."""
    if th is None:
        return "no theorem: oracle found" if found else "no theorem: oracle none"
    if th == found:
        return "agree feasible" if th else "agree infeasible"
    return "theorem feasible, oracle none" if th else "theorem infeasible, oracle found"


def run_shift(arch: str, shift: str, cells: int, seed: int, t_tr: float = 0.2,
              dtd: tuple[float, float] = (5.0, 100.0)) -> dict:
    """``cells`` random cells of one shift: each cell's class, and the oracle's times."""
    rng = np.random.default_rng(seed)
    base = setup(arch, shift, 30.0, dtd_percent=50.0)
    c, veh = base.shift.consts, base.vehicle
    r = max(abs(c["r_A"]), abs(c["r_B"])) if not base.shift.upshift else abs(c["r_A"])
    v_lim = veh.w_max * veh.r_w / (r * c["F"]) / KMH
    rows = max(1, cells // ROW)
    out, times, cpu = [], [], []
    for _ in range(rows):
        speed = float(rng.uniform(5.0, 0.95 * v_lim))
        x0 = None
        for d in np.sort(rng.uniform(*dtd, ROW)):
            s = setup(arch, shift, speed, dtd_percent=float(d))
            th = check(s.shift, s.scenario, s.motor, t_tr, veh.dTdt_max)
            t, c0 = time.perf_counter(), time.process_time()
            res = ocp.solve(s.shift, s.scenario, s.motor, t_tr, veh.dTdt_max, x0=x0)
            times.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c0)
            x0 = res.x if res.found else x0
            print(f"\r  {Path(arch).stem} {shift}: {len(out) + 1}/{rows * ROW} cells", end="",
                  file=sys.stderr, flush=True)
            out.append({"speed_kmh": speed, "dtd_percent": float(d),
                        "class": label(th.feasible, res.found), "theorem": th.theorem,
                        "theorem_reason": th.reason, "ocp_status": res.status,
                        "ocp_worst": res.worst})
    print(file=sys.stderr)
    return {"arch": Path(arch).stem, "shift": base.shift.name, "cells": out,
            "median_s": float(np.median(times)), "p95_s": float(np.percentile(times, 95)),
            "cpu_median_s": float(np.median(cpu)), "cpu_p95_s": float(np.percentile(cpu, 95))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--arch", action="append", help="architecture(s); default built-ins + docs")
    ap.add_argument("--json", type=Path, help="write every cell here")
    ap.add_argument("--dtd", default="5:100", metavar="LO:HI",
                    help="range of the demand, percent (default 5:100; -100:-5 brakes)")
    a = ap.parse_args(argv)
    if not ocp.available():
        print(ocp.INSTALL, file=sys.stderr)
        return 2
    archs = a.arch or [*BUILTIN, *DOCS]
    results = []
    for arch in archs:
        for shift in ("up", "down"):
            lo, hi = (float(x) for x in a.dtd.split(":"))
            res = run_shift(arch, shift, a.cells, a.seed, dtd=(lo, hi))
            results.append(res)
            n = Counter(cell["class"] for cell in res["cells"])
            print(f"{res['arch']:>10} {res['shift']:>4}: " + ", ".join(
                f"{k} {v}" for k, v in sorted(n.items()))
                + f"; oracle {res['median_s'] * 1e3:.0f} ms median, "
                  f"{res['p95_s'] * 1e3:.0f} ms p95 a cell (CPU {res['cpu_median_s'] * 1e3:.0f}"
                  f" / {res['cpu_p95_s'] * 1e3:.0f} ms)", flush=True)
            for cls in ("theorem feasible, oracle none", "theorem infeasible, oracle found"):
                ex = next((cell for cell in res["cells"] if cell["class"] == cls), None)
                if ex:
                    print(f"    e.g. {cls}: {ex['speed_kmh']:.2f} km/h, DTD "
                          f"{ex['dtd_percent']:.2f} % (Theorem {ex['theorem']}: "
                          f"{ex['theorem_reason'][:160]}; IPOPT {ex['ocp_status']})")
    if a.json:
        a.json.write_text(json.dumps(results, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
