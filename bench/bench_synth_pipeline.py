"""Benchmark: the synthesis pipeline (docs/synthesis.md), screen against a naive baseline and
the whole pipeline on 1 and 2 Dask workers.

1. **Screen.** Gear subsets screened per second by the batched screen
   (``gearsym.synth.screen.gear_table``: one batched SVD per layout) against a naive baseline
   that builds and solves each subset's speed constraints one at a time
   (``numpy.linalg.matrix_rank`` and ``lstsq`` per subset), on the same layouts of two simple
   sets, and the same verdicts (ratios) from both.
2. **Pipeline.** Two simple sets, four elements, three forward gears: enumeration, screen,
   duplicates, ratio targets (first 2.5..4.5, spread 3..6, progressive), then the ranking
   (SymPy derivation of each survivor, map on a speed x accel grid) of every survivor (or
   the first ``--top``) on a local Dask cluster of 1 and of 2 worker processes, each with
   an empty derivation cache, so each run derives every survivor again (the stages before
   the ranking run once, in this process; wall-clock times), and per survivor the CPU time
   of its derivation and of its map, measured on the worker.

    python bench/bench_synth_pipeline.py [--top N] [--workers 1,2] [--layouts 300]

Run on one core for the one-worker figures: taskset -c 0 python bench/bench_synth_pipeline.py
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from itertools import combinations
from pathlib import Path

import numpy as np

from gearsym.synth.fit import Targets
from gearsym.synth.run import DEFAULT_BETAS, apply_targets, run
from gearsym.synth.screen import element_rows, free_dof, gear_table, set_rows
from gearsym.synth.space import SIMPLE, Space, layouts, possible_elements


def naive_ratios(layout, elements, size, betas) -> np.ndarray:
    """The baseline: one subset at a time, rank and solve (w_output = 1) with NumPy."""
    S = set_rows(layout, betas)
    E = element_rows(layout, elements)
    n = len(layout.shafts)
    out = []
    for sub in combinations(range(len(elements)), size):
        A = np.vstack([S, E[list(sub)]])
        if np.linalg.matrix_rank(A) != n - 1:
            out.append(np.nan)
            continue
        row = np.zeros(n)
        row[layout.output] = 1.0
        w = np.linalg.lstsq(np.vstack([A, row]), np.r_[np.zeros(len(A)), 1.0], rcond=None)[0]
        if abs(w[layout.input]) < 1e-9 or not np.allclose(A @ w, 0, atol=1e-9):
            out.append(np.nan)
        else:
            out.append(w[layout.input])
    return np.array(out)


def bench_screen(space: Space, count: int) -> dict:
    betas = DEFAULT_BETAS[:space.sets]
    work = []
    for lay in layouts(space):
        size = free_dof(lay, betas) - 1
        if 1 <= size < space.elements:
            work.append((lay, possible_elements(lay), size))
        if len(work) == count:
            break
    subsets = 0
    t = time.process_time()      # CPU time: the machine may be shared
    fast = [gear_table(lay, el, size, betas)[1] for lay, el, size in work]
    t_fast = time.process_time() - t
    t = time.process_time()
    slow = [naive_ratios(lay, el, size, betas) for lay, el, size in work]
    t_slow = time.process_time() - t
    agree = True
    for a, b in zip(fast, slow):
        subsets += len(a)
        ok = np.isfinite(a) & np.isfinite(b)
        agree &= bool((np.isfinite(a) == np.isfinite(b)).all() and
                      np.allclose(a[ok], b[ok], rtol=1e-9))
    return {"layouts": len(work), "gear_subsets": subsets,
            "batched_per_cpu_second": round(subsets / t_fast),
            "naive_per_cpu_second": round(subsets / t_slow),
            "speedup": round(t_slow / t_fast, 1), "same_ratios": agree}


def bench_pipeline(top: int, speed: str, accel: str, workers: tuple[int, ...] = (1, 2)
                   ) -> list[dict]:
    """Enumeration, screen, duplicates and the ratio fit once (one process), then the
    ranking of the first ``top`` survivors (0: all) on each number of worker processes,
    each with an empty derivation cache; per survivor the CPU seconds its task spent
    deriving the file (SymPy) and mapping it, measured on the worker."""
    from gearsym.api import range_values
    from gearsym.synth.rank import run_tasks, table
    from gearsym.synth.toml_out import to_toml

    space = Space((SIMPLE, SIMPLE), 4, 3)
    t0 = time.perf_counter()
    result = run(space)
    t1 = time.perf_counter()
    apply_targets(result, Targets(first=(2.5, 4.5), spread=(3.0, 6.0), progressive=True))
    t2 = time.perf_counter()
    chosen = result.survivors[:top] if top else result.survivors
    names = [f"synth-{i:04d}" for i in range(1, len(chosen) + 1)]
    out = []
    for n_workers in workers:
        with tempfile.TemporaryDirectory() as d:
            os.environ["GEARSYM_CACHE_DIR"] = str(Path(d) / "cache")   # derive every one
            files = []
            for c, n in zip(chosen, names):
                p = Path(d) / f"{n}.toml"
                p.write_text(to_toml(c, n))
                files.append(str(p))
            t = time.perf_counter()
            results = run_tasks(files, range_values(speed, "--speed"),
                                range_values(accel, "--accel"),
                                {"i_fd": 4.0}, 0.2, workers=n_workers)
            t3 = time.perf_counter()
            rows = table(chosen, names, results, space.forward)
        derive = np.array([r["derive_s"] for r in results])
        mapped = np.array([r["map_s"] for r in results])
        out.append({"workers": n_workers, "counts": result.counts, "ranked": len(rows),
                    "enumerate_screen_dedup_s": round(t1 - t0, 2), "fit_s": round(t2 - t1, 2),
                    "rank_s": round(t3 - t, 2),
                    "rank_s_per_survivor": round((t3 - t) / len(rows), 3),
                    # CPU on the workers; the first task of each worker also imports
                    # SymPy and SciPy: the median is the steady cost
                    "derive_cpu_s_per_survivor": {"mean": round(derive.mean(), 3),
                                                  "median": round(np.median(derive), 3)},
                    "map_cpu_s_per_survivor": {"mean": round(mapped.mean(), 3),
                                               "median": round(np.median(mapped), 3)},
                    "task_cpu_s": round(derive.sum() + mapped.sum(), 2),
                    "total_s": round(t2 - t0 + t3 - t, 2),
                    "ranking": [(r["name"], round(r["coverage"], 12)) for r in rows]})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=0,
                    help="survivors ranked (default 0: all of them)")
    ap.add_argument("--workers", default="1,2",
                    help="worker processes of each ranking run (default 1,2)")
    ap.add_argument("--layouts", type=int, default=300,
                    help="layouts in the screen comparison (default 300)")
    ap.add_argument("--speed", default="10:120:6")
    ap.add_argument("--accel", default="0.5:3:6")
    ap.add_argument("--skip-pipeline", action="store_true")
    args = ap.parse_args()
    print(json.dumps({"screen": bench_screen(Space((SIMPLE, SIMPLE), 3, 3), args.layouts)}))
    if not args.skip_pipeline:
        runs = bench_pipeline(args.top, args.speed, args.accel,
                              tuple(int(w) for w in args.workers.split(",")))
        for r in runs:
            print(json.dumps({"pipeline": r}), flush=True)
        print(json.dumps({"same_ranking_on_every_run":
                          all(r["ranking"] == runs[0]["ranking"] for r in runs)}))


if __name__ == "__main__":
    main()
