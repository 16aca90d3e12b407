"""The least jerk on coarse maps (issue 16.3): per built-in shift, the counts of cells by
answer (feasible: 0 by construction; infeasible: positive least jerk, demand given back or
not; none found) and the oracle's CPU time per cell (median, 95th percentile, whole map),
warm-started along each map row as ``gearsym map --least-jerk`` does.

    .venv/bin/python bench/bench_least_jerk.py                      # every built-in, 1:2 and 2:1
    .venv/bin/python bench/bench_least_jerk.py --arch dct-owc --speed 10:70:7 --dtd 10:100:10

Checks as it goes that the least jerk is 0 exactly on the feasible cells (exit 1 if not).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

import gearsym

BUILTIN = ("dct", "dct-owc", "dbt", "dbt-owc")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arch", action="append", help="architectures (default: the built-ins)")
    ap.add_argument("--shift", action="append", help="shifts (default: 1:2 and 2:1)")
    ap.add_argument("--speed", default="10:70:7")
    ap.add_argument("--dtd", default="10:100:10")
    ap.add_argument("--json", help="also write the rows as JSON here")
    args = ap.parse_args(argv)
    rows, bad = [], 0
    print("| shift | cells | feasible (0) | infeasible: least jerk > 0 | of them gear B cannot "
          "carry the demand | none found | least jerk range, m/s^3 | CPU a cell, median / p95 "
          "| whole map, CPU |")
    print("|---|---|---|---|---|---|---|---|---|")
    for arch in args.arch or BUILTIN:
        for shift in args.shift or ("1:2", "2:1"):
            t0 = time.process_time()
            m = gearsym.map(arch, shift, speed_kmh=args.speed, dtd=args.dtd, least_jerk=True,
                            boundary=False)
            cpu_map = time.process_time() - t0
            f, z = m.feasible, m.fields["least_jerk_mps3"]
            restored = m.fields["least_jerk_demand_restored"]
            cpu = m.fields["least_jerk_cpu_s"][~(f == 1.0)]
            ok = bool((z[f == 1.0] == 0.0).all())
            bad += not ok
            pos = z[(f != 1.0) & (z > 0)]
            row = {"shift": f"{arch} {shift}", "cells": int(f.size),
                   "feasible": int((f == 1.0).sum()), "positive": int(pos.size),
                   "not_restored": int((restored == 0.0).sum()),
                   "none_found": int(np.isnan(z).sum()),
                   "zero_on_infeasible": int(((f != 1.0) & (z == 0)).sum()),
                   "range": [float(pos.min()), float(pos.max())] if pos.size else None,
                   "cpu_median_s": float(np.median(cpu[cpu > 0])) if (cpu > 0).any() else 0.0,
                   "cpu_p95_s": float(np.percentile(cpu[cpu > 0], 95)) if (cpu > 0).any()
                   else 0.0, "cpu_map_s": cpu_map, "zero_exactly_on_feasible": ok}
            rows.append(row)
            rng = "-" if row["range"] is None else f"{row['range'][0]:.3g}-{row['range'][1]:.3g}"
            print(f"| {row['shift']} | {row['cells']} | {row['feasible']} | {row['positive']} | "
                  f"{row['not_restored']} | {row['none_found']} | {rng} | "
                  f"{row['cpu_median_s']:.2f} / {row['cpu_p95_s']:.2f} s | {cpu_map:.1f} s |",
                  flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
