"""Theorem 1's verdicts over the measured maps (docs/theorem1.md, "Gear B after the inertia
phase"): feasible / not / no verdict per upshift off a one-way element, and the smallest
spare motor torque gear B has at the end of the construction over the feasible cells.

    nice .venv/bin/python bench/bench_theorem1_inertia.py OUT.json [SEEDS]

The shifts: dbt-owc and dct-owc 1:2, every upshift off a one-way element of
docs/topologies/*.toml and of tests/topogen.py's random topologies 0..SEEDS-1 (default 40),
over 5-120 km/h x 24 with --accel -2:3:26 and --dtd 0:100:26 (gearsym.map, boundary=False).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

import gearsym
from gearsym.numeric.adapters import in_motion, scenario
from gearsym.numeric.gear_b import gear_B_batch
from gearsym.numeric.loader import load_module
from gearsym.numeric.setup import setup
from gearsym.units import KMH, PERCENT

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
SPEEDS, AXES = "5:120:24", (("accel", "-2:3:26"), ("dtd", "0:100:26"))


def one_way_upshifts(arch: str) -> list[str]:
    """The module's shifts in motion that Theorem 1 decides (upshift, off-going one-way)."""
    out, module = [], load_module(arch)
    for name in in_motion(module, dict(module.PARAMETERS)):
        sh = setup(arch, name, 50.0, accel=0.0).shift
        if sh.upshift and sh.off_one_way:
            out.append(name)
    return out


def spare(arch: str, shift: str, m) -> float:
    """The smallest spare motor torque of gear B at shift_end_s over the feasible cells."""
    s = setup(arch, shift, 50.0, accel=0.0)
    ok = np.asarray(m.feasible) == 1.0
    if not ok.any():
        return float("nan")
    v = np.repeat(np.asarray(m.speed_kmh), len(m.values)).reshape(ok.shape)[ok] * KMH
    x = np.tile(np.asarray(m.values), len(m.speed_kmh)).reshape(ok.shape)[ok]
    kw = {"accel": x} if m.axis == "accel_mps2" else {"dtd": x * PERCENT}
    sc = scenario(s.shift, s.vehicle, s.motor, v, **kw)
    end = np.asarray(m["shift_end_s"])[ok]
    g = gear_B_batch(s.shift, s.motor, sc.w_out0, sc.a_out, sc.T_o, end)
    return float(np.min(g["margin"]))


def main(path: str, seeds: int = 40) -> None:
    from topogen import generate

    tmp = Path(tempfile.mkdtemp(prefix="thm1-"))
    archs = ["dbt-owc", "dct-owc", *sorted(str(p) for p in (ROOT / "docs/topologies").glob(
        "*.toml"))]
    for seed in range(seeds):
        f = tmp / f"random{seed}.toml"
        f.write_text(generate(seed).text)
        archs.append(str(f))
    out = {}
    for arch in archs:
        for shift in one_way_upshifts(arch):
            for axis, rng in AXES:
                m = gearsym.map(arch, shift, speed_kmh=SPEEDS, boundary=False, **{axis: rng})
                f = np.asarray(m.feasible)
                key = f"{Path(arch).stem} {shift} {axis}"
                out[key] = [int((f == 1).sum()), int((f == 0).sum()), int(np.isnan(f).sum()),
                            spare(arch, shift, m)]
                print(key, out[key], flush=True)
    Path(path).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:]))
