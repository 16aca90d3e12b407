"""Closed forms print byte-identically whatever the hash seed (set and dict order)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = r"""
import gearsym
for arch in ("dbt", "docs/topologies/zf8hp.toml"):
    analysis = gearsym.analyze(gearsym.load(arch))
    for g in analysis.gears:
        print(arch, "ratio", g.name, str(g.ratio))
    for name, sm in analysis.shifts.items():
        print(arch, "shift", name, sm.element_a, sm.element_b)
        for c in ("C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8"):
            print(arch, name, c, str(sm.coefficients[c]))
        for shaft, (a, b) in sm.speed.items():
            print(arch, name, "speed", shaft, str(a), str(b))
"""

SEEDS = ("0", "1", "12345")


def test_output_is_identical_across_hash_seeds():
    procs = []
    for seed in SEEDS:
        env = {**os.environ, "PYTHONHASHSEED": seed}
        procs.append(subprocess.Popen([sys.executable, "-c", SCRIPT], cwd=ROOT, env=env,
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE))
    outputs = []
    for seed, proc in zip(SEEDS, procs, strict=True):
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, (seed, err.decode())
        outputs.append(out)
    first = outputs[0]
    lines = first.decode().splitlines()
    # dbt: 2 gears, 2 shifts; zf8hp: 9 gears, 48 shifts; 8 coefficients per shift.
    assert sum(1 for line in lines if line.split()[1] == "ratio") == 2 + 9
    assert sum(1 for line in lines if line.split()[1] == "shift") == 2 + 48
    assert sum(1 for line in lines if line.split()[2] in {f"C{i}" for i in range(1, 9)}) == (
        8 * (2 + 48))
    for seed, out in zip(SEEDS[1:], outputs[1:], strict=True):
        if out != first:
            other = out.decode().splitlines()
            where = [(i, a, b) for i, (a, b) in enumerate(zip(lines, other, strict=False))
                     if a != b][:1] or [("lengths", len(lines), len(other))]
            raise AssertionError(f"PYTHONHASHSEED={seed} differs from seed 0 at {where[0]}")
