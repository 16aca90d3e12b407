"""Benchmark: the synthesis screen (docs/synthesis.md), structures screened per second.

For each space: the wall time of ``gearsym.synth.run.run`` (enumeration, numeric screen of
every gear, structural canonical form, kinematic key) and the labelled structures (``raw``)
and gear subsets (one batched SVD each, one layout per class of set renumberings) it
screened per second. The issue's goal is 10^4 candidates a second on one core.

    python bench/bench_synth.py [--big]

Run on one core: taskset -c 0 python bench/bench_synth.py --big
"""

from __future__ import annotations

import argparse
import json
import time

from gearsym.synth.run import plan
from gearsym.synth.run import run as synth
from gearsym.synth.space import SIMPLE, Space


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true",
                    help="also two sets with four and six elements and three sets with two "
                         "(about 60 s)")
    args = ap.parse_args()
    spaces = [Space((SIMPLE,), 2, 2), Space((SIMPLE, SIMPLE), 2, 2),
              Space((SIMPLE, SIMPLE), 3, 3)]
    if args.big:
        spaces += [Space((SIMPLE, SIMPLE), 4, 3), Space((SIMPLE, SIMPLE), 6, 4, reverse=True),
                   Space((SIMPLE,) * 3, 2, 2, free_input=False, housing=False)]
    for space in spaces:
        t = time.perf_counter()
        layouts = plan(space)
        result = synth(space, layouts_plan=layouts)
        seconds = time.perf_counter() - t
        gears = layouts.subsets
        print(json.dumps({"sets": space.sets, "elements": space.elements,
                          "forward": space.forward, "counts": result.counts,
                          "seconds": round(seconds, 2),
                          "raw_per_second": round(result.counts["raw"] / seconds),
                          "gear_subsets_per_second": round(gears / seconds)}))


if __name__ == "__main__":
    main()
