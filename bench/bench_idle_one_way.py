"""How many map cells change where a one-way element engaged in neither gear of a shift would
lock (issue 16): the random topologies 0-40 of tests/topogen.py, every shift in motion with
such an element, before (the idle elements not checked) and after.

    .venv/bin/python bench/bench_idle_one_way.py              # seeds 0-40
    .venv/bin/python bench/bench_idle_one_way.py --seeds 5

Prints, per shift, the cells feasible (1), not feasible (0) and without a verdict (nan) of a
``gearsym.map(..., boundary=False)`` before and after, and the totals."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

import gearsym
from gearsym.numeric import envelope
from gearsym.numeric.adapters import in_motion
from gearsym.numeric.loader import load_module
from gearsym.numeric.setup import setup

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from topogen import generate  # noqa: E402

SPEEDS, ACCELS = "0:120:13", "-2:3:11"


def counts(f: np.ndarray) -> tuple[int, int, int]:
    return int((f == 1).sum()), int((f == 0).sum()), int(np.isnan(f).sum())


def maps(path: str, shift: str) -> tuple[np.ndarray, np.ndarray]:
    """The map's feasible before (idle one-way elements not checked) and after."""
    def one() -> np.ndarray:
        return gearsym.map(path, shift, speed_kmh=SPEEDS, accel=ACCELS, boundary=False,
                           figures=False).feasible
    after = one()
    saved = envelope.idle_locks, envelope.idle_one_way
    envelope.idle_locks, envelope.idle_one_way = (lambda *_: {}), (lambda _: ())
    try:
        before = one()
    finally:
        envelope.idle_locks, envelope.idle_one_way = saved
    return before, after


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=41)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="idle_one_way_"))
    total_b, total_a, changed, n_shifts = np.zeros(3, int), np.zeros(3, int), 0, 0
    for seed in range(args.seeds):
        path = tmp / f"random{seed}.toml"
        path.write_text(generate(seed).text)
        mod = load_module(str(path))
        for shift in in_motion(mod, dict(mod.PARAMETERS)):
            sh = setup(str(path), shift, 30.0, accel=0.0).shift
            if not any(k.startswith("one_way_A:") for k in sh.consts):
                continue
            try:
                before, after = maps(str(path), shift)
            except gearsym.GearsymError as exc:  # a shift the map refuses (both alike)
                print(f"random {seed} {shift}: {exc}")
                continue
            diff = int(np.sum(~((before == after) | np.isnan(before) & np.isnan(after))))
            n_shifts += 1
            changed += diff
            total_b += counts(before)
            total_a += counts(after)
            if diff:
                print(f"random {seed} {shift}: before {counts(before)} after {counts(after)} "
                      f"changed {diff}")
    print(f"{n_shifts} shifts with a one-way element of neither gear; cells (1, 0, nan) "
          f"before {tuple(map(int, total_b))} after {tuple(map(int, total_a))}; {changed} changed")


if __name__ == "__main__":
    main()
