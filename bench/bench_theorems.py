"""Benchmark: the no-jerk checks, vectorised and compiled, against the scalar solver.

Measured in one run, each against a naive baseline measured in the same run:

(a) Theorems 1 and 3 over 10^6 random scenarios with the vectorised
    ``solver.theorem1_batch`` / ``theorem3_batch``, against a per-scenario Python loop over the
    scalar solver (``solver.theorem1`` / ``theorem3`` on ``Scenario`` objects), measured on a
    few thousand of the same scenarios and extrapolated; the two must agree on those.
(b) The generated C (generated/c, compiled here with -O2): ns per ``gearsym_<arch>_theorem1``
    and ``_theorem3`` call over 10^6 calls (clock_gettime), against the scalar Python call;
    the C verdicts must agree with the vectorised ones.
(c) A Theorem 2 check (``solver.check`` on the dct in the paper's scenario 1), median of
    several runs.

    python bench/bench_theorems.py [--scenarios N] [--naive N] [--c-calls N]

Run on one core: taskset -c 0 python bench/bench_theorems.py
"""

from __future__ import annotations

import argparse
import datetime
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from gearsym import units
from gearsym.generated import dct, dct_owc
from gearsym.generated import vehicle as vehicle_load
from gearsym.numeric import adapters, theorem1, theorem3, types
from gearsym.numeric import check as dispatch
from gearsym.numeric.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent
CDIR = ROOT / "generated" / "c"
T_TR = types.DEFAULT_TRANSFER_TIME
SEED = 20261213
# Speeds and accelerations of the random scenarios: power-on shifts of the paper's vehicle.
SPEED_KMH = (10.0, 120.0)
ACCEL = (0.2, 2.5)

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "dct.h"
#include "dct_owc.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    long calls = argc > 1 ? atol(argv[1]) : 1000000L;
    int repeats = argc > 2 ? atoi(argv[2]) : 3;
    int n, i, r, feasible1 = 0, feasible3 = 0;
    long k;
    double *w, *a, *T, sink = 0.0, best1 = 1e300, best3 = 1e300, bestk = 1e300, bestp = 1e300;
    volatile double keep;
    gearsym_dct_owc_params p1;
    gearsym_dct_params p3;
    gearsym_dct_owc_constants c1;
    gearsym_dct_constants c3;
    gearsym_dct_owc_motor m1;
    gearsym_dct_motor m3;
    gearsym_theorem3_plan plan;
    if (scanf("%lf %lf %lf %d", &m1.P_max, &m1.T_max, &m1.w_max, &n) != 4 || n <= 0) {
        return 1;
    }
    m3.P_max = m1.P_max;
    m3.T_max = m1.T_max;
    m3.w_max = m1.w_max;
    w = malloc(sizeof *w * (size_t)(2 * n));
    a = malloc(sizeof *a * (size_t)(2 * n));
    T = malloc(sizeof *T * (size_t)(2 * n));
    if (!w || !a || !T) {
        return 1;
    }
    for (i = 0; i < 2 * n; ++i) { /* n Theorem 1 scenarios, then n Theorem 3 ones */
        if (scanf("%lf %lf %lf", &w[i], &a[i], &T[i]) != 3) {
            return 1;
        }
    }
    gearsym_dct_owc_default_params(&p1);
    gearsym_dct_default_params(&p3);
    if (gearsym_dct_owc_constants_of(GEARSYM_DCT_OWC_SHIFT_1_2, &p1, &c1) != 0 ||
        gearsym_dct_constants_of(GEARSYM_DCT_SHIFT_2_1, &p3, &c3) != 0) {
        return 1;
    }
    if (gearsym_theorem3_prepare(&c3, &m3, &plan) != 0) {
        return 1;
    }
    for (i = 0; i < n; ++i) { /* verdicts, to check against Python */
        double P, L, t, tp;
        const int r3 = gearsym_theorem3(&c3, &m3, w[n + i], a[n + i], T[n + i], &t);
        feasible1 += gearsym_theorem1(&c1, &m1, w[i], a[i], T[i], 0.2, &P, &L) ==
                     GEARSYM_FEASIBLE;
        feasible3 += r3 == GEARSYM_FEASIBLE;
        if (gearsym_theorem3_planned(&plan, w[n + i], a[n + i], T[n + i], &tp) != r3 ||
            tp != t) {
            return 2; /* the planned call must be the same check */
        }
    }
    for (r = 0; r < repeats; ++r) {
        double t0, P, L, t;
        t0 = now();
        for (k = 0; k < calls; ++k) {
            i = (int)(k % n);
            sink += gearsym_theorem1(&c1, &m1, w[i], a[i], T[i], 0.2, &P, &L) + P;
        }
        t0 = now() - t0;
        best1 = t0 < best1 ? t0 : best1;
        t0 = now();
        for (k = 0; k < calls; ++k) {
            i = n + (int)(k % n);
            sink += gearsym_theorem3(&c3, &m3, w[i], a[i], T[i], &t) + t;
        }
        t0 = now() - t0;
        best3 = t0 < best3 ? t0 : best3;
        t0 = now();
        for (k = 0; k < calls; ++k) {
            i = n + (int)(k % n);
            sink += gearsym_theorem3_planned(&plan, w[i], a[i], T[i], &t) + t;
        }
        t0 = now() - t0;
        bestp = t0 < bestp ? t0 : bestp;
        t0 = now();
        for (k = 0; k < calls; ++k) {
            p3.p_I_m = 0.3 + 1e-12 * (double)(k & 7);
            sink += gearsym_dct_constants_of(GEARSYM_DCT_SHIFT_2_1, &p3, &c3) + c3.C1;
        }
        t0 = now() - t0;
        bestk = t0 < bestk ? t0 : bestk;
    }
    keep = sink;
    (void)keep;
    printf("%d %d %.6g %.6g %.6g %.6g\n", feasible1, feasible3, 1e9 * best1 / (double)calls,
           1e9 * best3 / (double)calls, 1e9 * bestk / (double)calls,
           1e9 * bestp / (double)calls);
    free(w);
    free(a);
    free(T);
    return 0;
}
"""


def paper_motor() -> types.Motor:
    veh = load_vehicle(None)
    return types.Motor(veh.P_max, veh.T_max, veh.w_max)


def random_scenarios(sh: types.Shift, n: int, rng: np.random.Generator) -> dict:
    """n random (speed, acceleration) scenarios as the batch functions take them."""
    veh = load_vehicle(None)
    v = rng.uniform(*SPEED_KMH, n) * units.KMH
    a = rng.uniform(*ACCEL, n)
    T_o = vehicle_load.output_torque(m=veh.m, r_w=veh.r_w, A_f=veh.A_f, C_d=veh.C_d,
                                     C_r=veh.C_r, rho=veh.rho, g=veh.g, alpha=veh.alpha,
                                     v=v, a_r=a)["T_o"]
    F = sh.consts["F"]
    return {"v": v, "a": a, "w_out0": F * v / veh.r_w, "a_out": F * a / veh.r_w, "T_o": T_o}


def scenario_objects(sh: types.Shift, sc: dict, n: int) -> list[types.Scenario]:
    veh, motor = load_vehicle(None), paper_motor()
    return [adapters.scenario(sh, veh, motor, float(sc["v"][i]), accel=float(sc["a"][i]))
            for i in range(n)]


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def theorem3_verdict(b: dict, motor: types.Motor) -> np.ndarray:
    """theorem3.theorem3's verdict from the batch: True, False or None (the batch's own
    ``no_verdict``: the off-going element would have to drive under every admissible law)."""
    return np.where(b["feasible"], True, np.where(b["no_verdict"], None, False))


def bench_batch(args, rng) -> dict:
    motor = paper_motor()
    res = {}
    for theorem, mod, shift in (("1", dct_owc, "up"), ("3", dct, "down")):
        sh = adapters.shift_of(mod, shift, dict(mod.PARAMETERS))
        sc = random_scenarios(sh, args.scenarios, rng)
        if theorem == "1":
            def batch(sc=sc, sh=sh):
                return theorem1.theorem1_batch(sh, motor, sc["w_out0"], sc["a_out"], sc["T_o"],
                                             T_TR)

            def scalar(s, sh=sh):
                return theorem1.theorem1(sh, s, motor, T_TR)
        else:
            def batch(sc=sc, sh=sh):
                return theorem3.theorem3_batch(sh, motor, sc["w_out0"], sc["a_out"], sc["T_o"])

            def scalar(s, sh=sh):
                return theorem3.theorem3(sh, s, motor)
        t_batch = best_of(batch, args.repeats)
        b = batch()
        objs = scenario_objects(sh, sc, args.naive)
        t0 = time.perf_counter()
        verdicts = [scalar(s) for s in objs]
        t_naive = (time.perf_counter() - t0) / args.naive
        # The baseline must agree, or the comparison means nothing.
        n = args.naive
        if theorem == "1":
            assert all(v.feasible == bool(f) for v, f in zip(verdicts, b["feasible"][:n]))
            got = np.array([v.values["required_power_W"] for v in verdicts])
            assert np.allclose(got, b["P_m"][:n], rtol=1e-12, atol=0)
            share = float(np.mean(b["feasible"]))
        else:
            want = theorem3_verdict(b, motor)[:n]
            assert all(v.feasible == w for v, w in zip(verdicts, want))
            got = np.array([np.nan if v.values["sync_time_s"] is None
                            else v.values["sync_time_s"] for v in verdicts])
            assert np.allclose(got, b["t_s"][:n], rtol=1e-12, atol=0, equal_nan=True)
            share = float(np.mean(b["feasible"]))
        res[theorem] = {"shift": sh, "scenarios": sc, "batch": b, "t_batch": t_batch,
                        "t_naive": t_naive, "share": share,
                        "arch": mod.NAME, "shift_name": sh.name}
    return res


def bench_c(args, batch: dict) -> dict | None:
    cc = args.cc or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        print("no C compiler: skipping the C benchmark", file=sys.stderr)
        return None
    motor = paper_motor()
    n = args.c_scenarios
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = Path(tmp) / "bench.c", Path(tmp) / "bench"
        src.write_text(HARNESS, encoding="utf-8")
        cmd = [cc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I",
               str(CDIR), str(src), str(CDIR / "dct.c"), str(CDIR / "dct_owc.c"),
               str(CDIR / "gearsym_runtime.c"), str(CDIR / "gearsym_cform.c"), "-o",
               str(exe), "-lm"]
        subprocess.run(cmd, check=True)
        lines = [f"{motor.P_max!r} {motor.T_max!r} {motor.w_max!r} {n}"]
        for th in ("1", "3"):
            sc = batch[th]["scenarios"]
            lines += [" ".join(repr(float(sc[k][i])) for k in ("w_out0", "a_out", "T_o"))
                      for i in range(n)]
        r = subprocess.run([str(exe), str(args.c_calls), str(args.repeats)],
                           input="\n".join(lines) + "\n", capture_output=True, text=True,
                           check=True)
    f1, f3, ns1, ns3, nsk, nsp = r.stdout.split()
    # The C verdicts on the first n scenarios must match the vectorised ones.
    b1, b3 = batch["1"]["batch"], batch["3"]["batch"]
    want1 = int(np.sum(b1["feasible"][:n]))
    want3 = int(np.sum(b3["feasible"][:n]))
    assert (int(f1), int(f3)) == (want1, want3), ((f1, f3), (want1, want3))
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    return {"1": float(ns1), "3": float(ns3), "constants": float(nsk), "planned": float(nsp),
            "cc": version.splitlines()[0] if version else cc}


def bench_theorem2(args) -> dict:
    veh, motor = load_vehicle(None), paper_motor()
    sh = adapters.shift_of(dct, "up", dict(dct.PARAMETERS))
    sc = adapters.scenario(sh, veh, motor, 65 * units.KMH, accel=1.0)
    times, v = [], None
    for _ in range(args.t2_runs):
        t0 = time.perf_counter()
        v = dispatch.check(sh, sc, motor, T_TR, veh.dTdt_max)
        times.append(time.perf_counter() - t0)
    assert v.theorem == "2" and v.feasible is True, v.reason
    return {"ms": 1e3 * statistics.median(times), "runs": args.t2_runs,
            "delta_m_max": v.values["delta_m_max_rad_s"],
            "delta_m_required": v.values["delta_m_required_rad_s"]}


def _time(seconds: float) -> str:
    if seconds >= 1:
        return f"{seconds:.{0 if seconds >= 100 else 1 if seconds >= 10 else 2}f} s"
    if seconds >= 1e-3:
        return f"{1e3 * seconds:.1f} ms"
    if seconds >= 1e-6:
        return f"{1e6 * seconds:.1f} µs"
    return f"{1e9 * seconds:.0f} ns"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=10**6,
                        help="random scenarios for the vectorised checks (default 10^6)")
    parser.add_argument("--naive", type=int, default=2000,
                        help="scenarios measured with the scalar solver (default 2000)")
    parser.add_argument("--c-calls", type=int, default=10**6,
                        help="timed calls of each C function (default 10^6)")
    parser.add_argument("--c-scenarios", type=int, default=4096,
                        help="distinct scenarios the C calls cycle through (default 4096)")
    parser.add_argument("--repeats", type=int, default=3, help="best of (default 3)")
    parser.add_argument("--t2-runs", type=int, default=7,
                        help="Theorem 2 runs, median (default 7)")
    parser.add_argument("--cc", help="C compiler (default: cc or gcc on PATH)")
    args = parser.parse_args()
    args.naive = min(args.naive, args.scenarios)
    args.c_scenarios = min(args.c_scenarios, args.scenarios)
    rng = np.random.default_rng(SEED)

    batch = bench_batch(args, rng)
    c = bench_c(args, batch)
    t2 = bench_theorem2(args)

    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    where = "one core" if cores == 1 else f"{cores} cores"
    n = args.scenarios
    print(f"random scenarios: {n} power-on shifts of the paper's vehicle at "
          f"{SPEED_KMH[0]:g}-{SPEED_KMH[1]:g} km/h, {ACCEL[0]:g}-{ACCEL[1]:g} m/s^2; paper "
          f"motor; scalar baseline on the first {args.naive}, which agree with the batch")
    if c:
        print(f"C: {c['cc']}, -O2, {args.c_calls} calls cycling over {args.c_scenarios} "
              f"scenarios, best of {args.repeats}")
    print()
    print(f"| measured on {where} ({datetime.date.today().isoformat()}) | time |")
    print("|---|---|")
    names = {"1": ("Theorem 1", "theorem1"), "3": ("Theorem 3", "theorem3")}
    for th in ("1", "3"):
        r = batch[th]
        label, fn = names[th]
        per = r["t_batch"] / n
        print(f"| {label} ({r['arch']} {r['shift_name']}), `{fn}_batch`, {n:,} scenarios "
              f"({100 * r['share']:.0f} % feasible) | {_time(r['t_batch'])} "
              f"({_time(per)} a scenario) |")
        print(f"| {label}, scalar `solver.{fn}` loop ({args.naive} measured) | "
              f"{_time(r['t_naive'])} a scenario (about {_time(r['t_naive'] * n)} for "
              f"{n:,}) |")
        print(f"| {label}, speed-up of the batch | {r['t_naive'] / per:,.0f}x |")
        if c:
            ns = c[th]
            arch = r["arch"].replace("-", "_")
            print(f"| {label}, C `gearsym_{fn}` on {arch} constants (-O2) | {ns:.0f} ns a call, "
                  f"{r['t_naive'] / (1e-9 * ns):,.0f}x the scalar Python call |")
            if th == "3":
                print(f"| {label}, C `gearsym_theorem3_planned` (the shift's part prepared once "
                      f"by `gearsym_theorem3_prepare`) | {c['planned']:.0f} ns a call |")
    if c:
        print(f"| C `gearsym_dct_constants_of` (one shift's C-form constants) | "
              f"{c['constants']:.0f} ns a call |")
    print(f"| Theorem 2 (`solver.check`, dct 1:2 at 65 km/h and 1.0 m/s^2, scenario 1) | "
          f"{t2['ms']:.1f} ms (median of {t2['runs']}) |")


if __name__ == "__main__":
    main()
