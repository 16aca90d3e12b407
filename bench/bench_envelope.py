"""Benchmark: the operating envelope, batched, against one ``gearsym.check`` per point.

Measured in one run, each against a baseline measured in the same run:

(a) A 200 x 200 map of the dct's 1:2 upshift (Theorem 2; 5-120 km/h, 0-3 m/s^2) with
    ``gearsym.map`` (batched Theorem 2), against a loop of ``gearsym.check`` calls over a
    random sample of the same points (time per point, extrapolated); the verdicts on the
    sample must agree (cells within the solver tolerance of a limit excepted).
(b) A 40 x 31 map of the dbt's 2:1 downshift (Theorem 3 on a coupled model: where T_max
    would make the off-going brake drive, the held-torque inertia phase, integrated for all
    those points at once), against the same ``gearsym.check`` loop over a sample.
(c) A 100-design sweep (P_max x T_max, 10 x 10, on a 20 x 20 envelope) with ``gearsym.sweep``
    on a local Dask cluster of 1 and of 2 worker processes (scaling; the results must be
    equal).

    python bench/bench_envelope.py [--grid N] [--naive N] [--designs-side N]

Run on one core: taskset -c 0 python bench/bench_envelope.py --skip-sweep (the sweep's
scaling needs two cores).
"""

from __future__ import annotations

import argparse
import datetime
import os
import time

import numpy as np

import gearsym

SPEED = (5.0, 120.0)
ACCEL = (0.0, 3.0)
SEED = 20261214


def bench_map(n: int, naive: int, arch: str = "dct", shift: str = "1:2", label: str = "(a)",
              n_accel: int | None = None) -> None:
    n_accel = n_accel or n
    gearsym.map(arch, shift, speed_kmh=(*SPEED, 2), accel=(*ACCEL, 2), boundary=False)
    gearsym.check(arch, shift, speed_kmh=50.0, accel=1.0)  # imports and caches warm
    t0 = time.perf_counter()
    m = gearsym.map(arch, shift, speed_kmh=(*SPEED, n), accel=(*ACCEL, n_accel),
                    boundary=False)
    t_map = time.perf_counter() - t0
    rng = np.random.default_rng(SEED)
    cells = [(int(i), int(j)) for i, j in zip(rng.integers(0, n, naive),
                                               rng.integers(0, n_accel, naive))]
    disagree = 0
    t0 = time.perf_counter()
    verdicts = [gearsym.check(arch, shift, speed_kmh=float(m.speed_kmh[i]),
                              accel=float(m.values[j])) for i, j in cells]
    t_naive = (time.perf_counter() - t0) / naive
    for (i, j), v in zip(cells, verdicts):
        fe = m.feasible[i, j]
        cell = None if fe != fe else bool(fe == 1.0)
        if cell != v.feasible and abs(m["margin"][i, j]) > 1e-3:
            disagree += 1
    points = n * n_accel
    per_point = t_map / points
    theorems = {str(k): int(c) for k, c in zip(*np.unique(m["theorem"], return_counts=True))}
    print(f"{label} map {arch} {shift}, {n} x {n_accel} = {points} points (theorems "
          f"{theorems}):")
    print(f"    gearsym.map          {t_map:8.2f} s   ({per_point * 1e6:8.1f} us a point)")
    print(f"    gearsym.check loop   {t_naive * 1e3:8.2f} ms a point ({naive} points), "
          f"about {t_naive * points:.0f} s for the map")
    goal = "   (goal >= 100x; map < 10 s)" if label == "(a)" else ""
    print(f"    speed-up per point   {t_naive / per_point:8.0f}x{goal}")
    print(f"    verdicts that disagree on the sample: {disagree} (must be 0)")
    if disagree:
        raise SystemExit("the batched map disagrees with check")


def bench_sweep(side: int, grid: int) -> None:
    vary = {"P_max": (150e3, 250e3, side), "T_max": (350.0, 550.0, side)}
    env = {"speed_kmh": (*SPEED, grid), "accel": (*ACCEL, grid)}
    times, results = {}, {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        results[workers] = gearsym.sweep("dct", "1:2", vary=vary, workers=workers, **env)
        times[workers] = time.perf_counter() - t0
    same = results[1] == results[2]
    print(f"(c) sweep dct 1:2, {side * side} designs x {grid * grid} points, local Dask cluster "
          f"(processes):")
    for w, t in times.items():
        print(f"    {w} worker{'s' if w > 1 else ' '}            {t:8.2f} s   "
              f"({t / side**2 * 1e3:.0f} ms a design, cluster start included)")
    print(f"    scaling 1 -> 2       {times[1] / times[2]:8.2f}x  (same result: {same}; "
          f"{os.cpu_count()} CPUs, machine shared)")
    best = results[1]["designs"][0]
    print(f"    best design {best['params']}: coverage {100 * best['coverage']:.1f} %")
    if not same:
        raise SystemExit("the 1- and 2-worker sweeps differ")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=200, help="map side (default 200)")
    ap.add_argument("--naive", type=int, default=100, help="check calls in the baseline")
    ap.add_argument("--designs-side", type=int, default=10, help="sweep: designs per axis")
    ap.add_argument("--sweep-grid", type=int, default=20, help="sweep: envelope side")
    ap.add_argument("--skip-sweep", action="store_true")
    args = ap.parse_args()
    print(f"bench_envelope {datetime.date.today()} (affinity: "
          f"{len(os.sched_getaffinity(0))} CPU)")
    bench_map(args.grid, args.naive)
    bench_map(40, 20, "dbt", "2:1", "(b)", 31)
    if not args.skip_sweep:
        bench_sweep(args.designs_side, args.sweep_grid)


if __name__ == "__main__":
    main()
