"""Benchmark: the synthesis screen (docs/synthesis.md), structures screened per second.

For each space: the wall time of ``gearsym.synth.run.run`` (enumeration, numeric screen of
every gear, structural canonical form, kinematic key) and the labelled structures (``raw``)
and gear subsets (one batched SVD each) it screened per second. The issue's goal is 10^4
candidates a second on one core.

    python bench/bench_synth.py [--big]

Run on one core: taskset -c 0 python bench/bench_synth.py --big
"""

from __future__ import annotations

import argparse
import json
import time
from math import comb

from gearsym.synth.run import DEFAULT_BETAS
from gearsym.synth.run import run as synth
from gearsym.synth.screen import free_dof
from gearsym.synth.space import SIMPLE, Space, layouts, possible_elements


def gear_subsets(space: Space) -> int:
    """How many element subsets of the gear size the screen solves."""
    total = 0
    for lay in layouts(space):
        size = free_dof(lay, DEFAULT_BETAS[:space.sets]) - 1
        if 1 <= size < space.elements:
            total += comb(len(possible_elements(lay)), size)
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true",
                    help="also two sets, four elements, three forward gears (about 80 s)")
    args = ap.parse_args()
    spaces = [Space((SIMPLE,), 2, 2), Space((SIMPLE, SIMPLE), 2, 2),
              Space((SIMPLE, SIMPLE), 3, 3)]
    if args.big:
        spaces.append(Space((SIMPLE, SIMPLE), 4, 3))
    for space in spaces:
        t = time.perf_counter()
        result = synth(space)
        seconds = time.perf_counter() - t
        gears = gear_subsets(space)
        print(json.dumps({"sets": space.sets, "elements": space.elements,
                          "forward": space.forward, "counts": result.counts,
                          "seconds": round(seconds, 2),
                          "raw_per_second": round(result.counts["raw"] / seconds),
                          "gear_subsets_per_second": round(gears / seconds)}))


if __name__ == "__main__":
    main()
