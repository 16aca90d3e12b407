"""Theorem 2's inertia phase from the motor torque the transfer ends with (docs/theorem2.md,
"Gear B after the inertia phase"): per 1:2 map, the verdicts (feasible / not / no verdict),
the cells whose verdict differs from an earlier run's, and T_m(t_end) - G(t_end), the step
from the transfer's end motor torque to gear B's that the inertia phase used to start with.

    nice .venv/bin/python bench/bench_theorem2_m0.py OUT.json [BEFORE.json]

The maps: dbt, zf8hp, simpson, ravigneaux and dct 1:2 over 5-120 km/h x 24 with
--accel -2:3:26 and --dtd 0:100:26 (gearsym.map, boundary=False). BEFORE.json is this
script's output of an earlier tree (its "feasible" arrays); run the earlier tree with
``verdicts`` only (``python -c "import bench_theorem2_m0 as b; b.verdicts('OUT.json')"``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import gearsym
from gearsym.numeric import theorem2_batch
from gearsym.numeric.adapters import scenario
from gearsym.numeric.gear_b import gear_B_batch
from gearsym.numeric.setup import setup
from gearsym.units import KMH, PERCENT

ROOT = Path(__file__).resolve().parents[1]
ARCHS = ("dbt", *(str(ROOT / f"docs/topologies/{n}.toml") for n in ("zf8hp", "simpson",
                                                                     "ravigneaux")), "dct")
SPEEDS, AXES = "5:120:24", (("accel", "-2:3:26"), ("dtd", "0:100:26"))


def maps():
    """(key, arch, map) of every measured map."""
    for arch in ARCHS:
        for axis, rng in AXES:
            m = gearsym.map(arch, "1:2", speed_kmh=SPEEDS, boundary=False, **{axis: rng})
            yield f"{Path(arch).stem} 1:2 {axis}", arch, m


def counts(f: np.ndarray) -> list[int]:
    return [int((f == 1).sum()), int((f == 0).sum()), int(np.isnan(f).sum())]


def verdicts(path: str) -> None:
    """Only the verdicts (an earlier tree)."""
    out = {k: {"counts": counts(np.asarray(m.feasible)),
               "feasible": np.asarray(m.feasible).tolist(),
               "inertia_s": np.asarray(m["inertia_duration_s"], float).tolist()}
           for k, _, m in maps()}
    Path(path).write_text(json.dumps(out))


def step(arch: str, m) -> dict:
    """T_m(t_end) - G(t_end) over the cells with a sufficient transfer: its extremes and the
    cell (km/h, axis value) of the largest |.|."""
    s = setup(arch, "1:2", 50.0, accel=0.0)
    sh, motor = s.shift, s.motor
    t1 = np.asarray(m["transfer_start_s"], float).ravel()
    ok = np.flatnonzero(np.isfinite(t1))
    if not len(ok):
        return {}
    v = np.repeat(np.asarray(m.speed_kmh), len(m.values)) * KMH
    x = np.tile(np.asarray(m.values, float), len(m.speed_kmh))
    kw = {"accel": x} if m.axis == "accel_mps2" else {"dtd": x * PERCENT}
    sc = scenario(sh, s.vehicle, motor, v, **kw)
    b = theorem2_batch.Batch(sh, motor, s.vehicle.dTdt_max, sc.w_out0, sc.a_out, sc.T_o,
                             sc.T_m0)
    dm = np.asarray(m["delta_m_required_rad_s"], float).ravel()[ok]
    w1 = dm + b.r_A * b.w_out(ok, t1[ok])
    t_end, w_end, M0 = theorem2_batch.transfer_end(b, ok, t1[ok], w1, 0.2)
    G = gear_B_batch(sh, motor, sc.w_out0[ok], sc.a_out[ok], sc.T_o[ok], t_end)["T_m"]
    d = M0 - G
    k = int(np.argmax(np.abs(d)))
    return {"cells": len(ok), "min_Nm": float(d.min()), "max_Nm": float(d.max()),
            "largest": [float(v[ok[k]] / KMH), float(x[ok[k]]), float(d[k])],
            "delta_s_max_rad_s": float(np.max(w_end - b.r_A * b.w_out(ok, t_end)))}


def main(path: str, before: str | None = None) -> None:
    old = json.loads(Path(before).read_text()) if before else {}
    out = {}
    for key, arch, m in maps():
        f = np.asarray(m.feasible, float)
        d = np.asarray(m["inertia_duration_s"], float)
        r = {"counts": counts(f), "feasible": f.tolist(), "inertia_s": d.tolist(),
             "step": step(arch, m)}
        if key in old:
            f0 = np.asarray(old[key]["feasible"], float)
            flip = np.argwhere(~((f == f0) | (np.isnan(f) & np.isnan(f0))))
            r["before"] = old[key]["counts"]
            r["flips"] = [[float(m.speed_kmh[i]), float(m.values[j]), f0[i, j], f[i, j]]
                          for i, j in flip]
            change = d - np.asarray(old[key]["inertia_s"], float)
            if np.isfinite(change).any():  # the inertia phase's largest change, s, and where
                i, j = np.unravel_index(np.nanargmax(np.abs(change)), change.shape)
                r["inertia_change"] = [float(m.speed_kmh[i]), float(m.values[j]),
                                       float(change[i, j])]
        out[key] = r
        print(key, r["counts"], r.get("before"), r.get("flips"), r.get("inertia_change"),
              r["step"], flush=True)
    Path(path).write_text(json.dumps(out))


if __name__ == "__main__":
    main(*sys.argv[1:])
