"""Certify every feasible cell of coarse maps (issue 16, item 1): the witness of each
feasible verdict replayed by the forward hybrid simulation (gearsym.numeric.certify).

    .venv/bin/python bench/bench_certify.py                    # every built-in shift
    .venv/bin/python bench/bench_certify.py --arch docs/topologies/simpson.toml --shift all

Prints, per shift and map axis, the feasible cells, how many certify, the worst figures and
each failure with its checks."""

from __future__ import annotations

import argparse
import time

import numpy as np

import gearsym
from gearsym.numeric import certify
from gearsym.numeric.check import check
from gearsym.numeric.setup import setup

SPEEDS = "10:110:6"
AXES = {"accel": "0.25:3:5", "dtd": "-80:100:7"}


def cells(arch: str, shift: str, axis: str, speeds: str = SPEEDS, values: str | None = None):
    """The feasible cells (speed km/h, value) of the coarse map of ``arch``'s shift(s)."""
    maps = gearsym.map(arch, shift, speed_kmh=speeds, boundary=False, figures=False,
                       **{axis: values or AXES[axis]})
    if not isinstance(maps, dict):
        maps = {maps.shift: maps}
    for name, m in maps.items():
        if "R" in name.split(":"):
            continue
        for i, v in enumerate(m.speed_kmh):
            for j, x in enumerate(m.values):
                if m.feasible[i, j] == 1.0:
                    yield name, float(v), float(x)


def certify_cell(arch: str, shift: str, kmh: float, axis: str, x: float) -> dict:
    s = setup(arch, shift, kmh, **({"accel": x} if axis == "accel" else {"dtd_percent": x}))
    v = check(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    assert v.feasible, (arch, shift, kmh, axis, x, v.reason)
    w = certify.witness(s.shift, s.scenario, s.motor, 0.2, s.vehicle.dTdt_max)
    return {"theorem": v.theorem, **certify.certify(s, w)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--arch", action="append")
    p.add_argument("--shift", default=None)
    args = p.parse_args()
    archs = args.arch or ["dct", "dct-owc", "dbt", "dbt-owc"]
    for arch in archs:
        shifts = [args.shift] if args.shift else (["all"] if arch.endswith(".toml")
                                                   else ["1:2", "2:1"])
        for shift in shifts:
            for axis in AXES:
                t0 = time.process_time()
                rows = {}
                for name, kmh, x in cells(arch, shift, axis):
                    r = certify_cell(arch, name, kmh, axis, x)
                    rows.setdefault(name, []).append((kmh, x, r))
                for name, rs in rows.items():
                    ok = [r for _, _, r in rs if r["certified"]]
                    f = [r["figures"] for _, _, r in rs if "figures" in r]
                    worst = {k: max((g[k] for g in f), default=float("nan")) for k in (
                        "max_accel_deviation_mps2", "max_jerk_10ms_mps3", "max_jerk_mps3")}
                    tq = max((g["max_output_torque_deviation_Nm"] / g["output_torque_scale_Nm"]
                              for g in f), default=float("nan"))
                    print(f"{arch} {name} {axis}: {len(ok)}/{len(rs)} certified; worst "
                          f"|T_s-T_o|/scale {tq:.4f}, |a dev| "
                          f"{worst['max_accel_deviation_mps2']:.4f} m/s^2, jerk 10 ms "
                          f"{worst['max_jerk_10ms_mps3']:.3f} m/s^3 (instant "
                          f"{worst['max_jerk_mps3']:.2f}); "
                          f"{time.process_time() - t0:.0f} s CPU", flush=True)
                    for kmh, x, r in rs:
                        if not r["certified"]:
                            print(f"   FAIL {kmh:g} km/h {axis} {x:g} (Theorem {r['theorem']}):"
                                  f" {r.get('failed', r.get('reason'))}", flush=True)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
