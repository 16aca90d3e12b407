"""Ranking the survivors by no-jerk coverage (issue 17, item 5; docs/synthesis.md, "Ranking").

Per survivor: the no-jerk coverage of every shift made in motion -- the share of the grid
speed x acceleration where ``gearsym map`` (the same verdicts as ``check``: Theorems 1-3 of
the paper, eqs. ``eq:cform`` on) finds the shift feasible -- and their mean, next to the ratio
spread, the step unevenness, the element count and the largest element slip speed. The map
stage runs on Dask distributed (a local cluster by default, or ``--scheduler``), one task per
survivor file; a Pareto front over the five criteria is marked, and the ranking (coverage
first) is the same whatever runs the tasks.

The survivor's topology file is derived by SymPy once on the worker (the derivation cache of
``check FILE``); this module itself is numeric.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from .run import Candidate
from .screen import element_rows, set_rows

#: The criteria of the Pareto front and whether more is better.
CRITERIA = (("coverage", True), ("spread", True), ("step_unevenness", False),
            ("elements", False), ("max_slip_per_input", False))


def slip_speeds(c: Candidate) -> np.ndarray:
    """Per gear (rows) and element (columns), the element's slip ``w_a - w_b`` (``w_a`` for
    a brake) per unit input speed, at the candidate's set ratios: the null vector of the set
    and engaged elements' speed constraints (docs/synthesis.md, "The screen"), scaled to
    ``w_input = 1``. Engaged elements slip 0."""
    S = set_rows(c.layout, c.betas)
    E = element_rows(c.layout, c.elements)
    out = np.zeros((len(c.gears), len(c.elements)))
    for j, g in enumerate(c.gears):
        A = np.vstack([S, E[list(g)]])
        w = np.linalg.svd(A)[2][-1]
        w = w / w[c.layout.input]
        out[j] = E @ w
        out[j, list(g)] = 0.0
    return out


def metrics(c: Candidate, forward: int) -> dict:
    """The ranking's criteria but coverage: ``spread`` (first over last forward ratio),
    ``step_unevenness`` (standard deviation of the log steps ``ln(r_i / r_(i+1))``, 0 for a
    geometric progression), ``elements`` and ``max_slip_per_input`` (the largest open
    element's slip speed over the input speed, in any gear)."""
    r = np.asarray(c.ratios[:forward], dtype=float)
    steps = np.log(r[:-1] / r[1:])
    return {"spread": float(r[0] / r[-1]),
            "step_unevenness": float(steps.std()) if len(steps) > 1 else 0.0,
            "elements": len(c.elements),
            "max_slip_per_input": float(np.abs(slip_speeds(c)).max())}


def coverage_task(path: str, speeds: np.ndarray, values: np.ndarray, params: dict,
                  transfer_time: float) -> dict:
    """The no-jerk coverage of every shift of the file ``path`` made in motion, on the grid
    speed (km/h) x acceleration (m/s^2) (runs on a Dask worker), with the CPU seconds of
    this task's thread spent deriving the file (``derive_s``: SymPy, or the derivation
    cache) and mapping it (``map_s``). Bad input comes back as ``{"error": message}``, so
    no worker prints a traceback."""
    from .. import api
    from ..errors import GearsymError
    from ..numeric.loader import load_module

    try:
        start = time.thread_time()
        load_module(path)  # the map finds it again in this process's modules
        derived = time.thread_time()
        maps = api.map(path, "all", speed_kmh=speeds, accel=values, params=params,
                       transfer_time=transfer_time, boundary=False, figures=False)
        mapped = time.thread_time()
    except GearsymError as exc:
        return {"file": path, "error": str(exc)}
    maps = maps if isinstance(maps, dict) else {maps.shift: maps}
    per = {k: m.coverage for k, m in maps.items()}
    return {"file": path, "coverage_by_shift": per,
            "coverage": float(np.mean(list(per.values()))) if per else 0.0,
            "derive_s": derived - start, "map_s": mapped - derived}


def pareto(rows: Sequence[dict]) -> list[bool]:
    """Whether each row is on the Pareto front of :data:`CRITERIA` (no other row is at least
    as good on every criterion and better on one)."""
    def better_or_equal(a: dict, b: dict) -> bool:
        return all((a[k] >= b[k]) if up else (a[k] <= b[k]) for k, up in CRITERIA)

    def strictly(a: dict, b: dict) -> bool:
        return any((a[k] > b[k]) if up else (a[k] < b[k]) for k, up in CRITERIA)

    return [not any(better_or_equal(o, r) and strictly(o, r) for o in rows if o is not r)
            for r in rows]


def ranked(rows: list[dict]) -> list[dict]:
    """The rows sorted by coverage (highest first), then spread (highest), then step
    unevenness, element count, largest slip (lowest), then name; ``rank`` 1.. and ``pareto``
    added. Coverage is rounded to 12 digits for the order, so runs that differ in the last
    bit (none should) keep one order."""
    key = lambda r: (-round(r["coverage"], 12), -round(r["spread"], 12),  # noqa: E731
                     round(r["step_unevenness"], 12), r["elements"],
                     round(r["max_slip_per_input"], 12), r["name"])
    out = sorted(rows, key=key)
    for i, (r, p) in enumerate(zip(out, pareto(out)), start=1):
        r["rank"], r["pareto"] = i, p
    return out


def run_tasks(files: Sequence[str], speeds: np.ndarray, values: np.ndarray, params: dict,
              transfer_time: float, scheduler: str | None = None, workers: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """:func:`coverage_task` for every file on Dask: ``scheduler`` (``tcp://HOST:PORT``), or a
    local cluster of ``workers`` processes, or by default a local cluster of one worker with
    threads in this process. Results in the order of ``files``."""
    try:
        from distributed import TimeoutError as DaskTimeout
        from distributed import wait
    except ImportError:
        from ..errors import GearsymError

        raise GearsymError("ranking runs the map stage on Dask distributed: pip install "
                           "'gearsym[sweep]'.") from None
    from ..dask_client import DeferredInterrupt, connect, probe_scheduler, quiet_logs
    from ..errors import GearsymError

    cluster = None
    if scheduler is not None:
        probe_scheduler(scheduler)
    with DeferredInterrupt() as interrupt:
        client, cluster = connect(scheduler, workers, 1)
        quiet = False
        try:
            futures = [client.submit(coverage_task, f, speeds, values, params, transfer_time,
                                     pure=False) for f in files]
            done, pending = 0, set(futures)
            try:
                while pending:
                    interrupt.check()
                    try:
                        finished, pending = wait(pending, timeout=0.25,
                                                 return_when="FIRST_COMPLETED")
                    except (TimeoutError, DaskTimeout):
                        continue
                    for future in finished:
                        done += 1
                        if progress is not None:
                            progress(done, len(futures))
                        r = future.result()
                        if "error" in r:
                            raise GearsymError(f"{r['file']}: {r['error']}")
            except KeyboardInterrupt:
                quiet = True
                raise
            return client.gather(futures)
        finally:
            # a worker slow to stop at close is killed by its nanny: not news either
            with quiet_logs("distributed", "tornado", enabled=quiet), \
                    quiet_logs("distributed.nanny"):
                client.close()
                if cluster is not None:
                    cluster.close()


def table(survivors: Sequence[Candidate], names: Sequence[str], results: Sequence[dict],
          forward: int) -> list[dict]:
    """The ranked table from :func:`run_tasks`' results: per survivor its name, file,
    coverage (overall and per shift) and :func:`metrics`, with ``rank`` and ``pareto``."""
    rows = []
    for c, name, res in zip(survivors, names, results):
        row = {"name": name, "file": res["file"], "coverage": res["coverage"],
               "coverage_by_shift": res["coverage_by_shift"], **metrics(c, forward),
               "ratios": list(c.ratios), "set_ratios": list(c.betas)}
        if not all(math.isfinite(row[k]) for k, _ in CRITERIA):
            raise ValueError(f"{name}: a criterion is not finite")
        rows.append(row)
    return ranked(rows)


def rank(survivors: Sequence[Candidate], names: Sequence[str], files: Sequence[str],
         forward: int, speeds: np.ndarray, values: np.ndarray, params: dict,
         transfer_time: float = 0.2, scheduler: str | None = None, workers: int | None = None,
         progress: Callable[[int, int], None] | None = None) -> list[dict]:
    """The ranked table (:func:`table`) of the survivors' files mapped on Dask."""
    results = run_tasks(files, speeds, values, params, transfer_time, scheduler, workers,
                        progress)
    return table(survivors, names, results, forward)


def figure(rows: Sequence[dict], path_stem) -> list:
    """Coverage against spread, the Pareto front marked; PNG and SVG at ``path_stem``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    front = [r for r in rows if r["pareto"]]
    rest = [r for r in rows if not r["pareto"]]
    ax.scatter([r["spread"] for r in rest], [100 * r["coverage"] for r in rest], s=18,
               color="0.6", label="survivor")
    ax.scatter([r["spread"] for r in front], [100 * r["coverage"] for r in front], s=36,
               color="C3", marker="D", label="Pareto front (5 criteria)")
    for r in front:
        ax.annotate(r["name"].replace("synth-", ""), (r["spread"], 100 * r["coverage"]),
                    fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("ratio spread r_1 / r_last")
    ax.set_ylabel("no-jerk coverage, mean over shifts (%)")
    ax.set_title("Survivors: no-jerk coverage against spread")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = []
    for ext in ("png", "svg"):
        p = f"{path_stem}.{ext}"
        fig.savefig(p, dpi=120)
        out.append(p)
    plt.close(fig)
    return out


__all__ = ["CRITERIA", "slip_speeds", "metrics", "coverage_task", "pareto", "ranked",
           "run_tasks", "table", "rank", "figure"]
