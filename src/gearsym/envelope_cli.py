"""``gearsym map`` and ``gearsym sweep``: the operating envelope on the command line
(the version-2 part of the CLI contract). Registered by :func:`add_commands`."""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import sys
from pathlib import Path

from .builtins import BUILTINS
from .errors import GearsymError

ARCH_HELP = (f"a built-in architecture ({', '.join(BUILTINS)}), the path of a topology "
             "file, or a folder written by `gearsym derive`")


def _map_options(p: argparse.ArgumentParser) -> None:
    # A range may start with a minus (--accel -2:3:26): let argparse take it as a value, as
    # it does plain negative numbers.
    p._negative_number_matcher = re.compile(r"^-\d+$|^-\d*\.\d+$|^-[\d.eE+-]*:")
    p.add_argument("arch", metavar="ARCH", help=ARCH_HELP)
    p.add_argument("--shift", required=True, metavar="up|down|A:B|all",
                   help="up/down: between the two lowest gears; A:B; or all (every "
                        "single-transition shift)")
    p.add_argument("--speed", required=True, metavar="LO:HI:N",
                   help="vehicle speeds, km/h: N values from LO to HI, both included")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--accel", metavar="LO:HI:N", help="vehicle accelerations, m/s^2")
    how.add_argument("--dtd", metavar="LO:HI:N",
                     help="driver torque demands, percent of the motor torque available")
    from .cli import add_check_options

    add_check_options(p)
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="also write CSV (a row per point), JSON and a figure (PNG, SVG) there")


def add_commands(sub) -> None:
    """Add ``map`` and ``sweep`` to the ``gearsym`` parser's subcommands."""
    p = sub.add_parser(
        "map", help="check's verdict on a grid over the operating envelope",
        description="The verdict of `gearsym check` on every point of a speed x acceleration "
                    "(or driver demand) grid, with the limit that decides each point, its "
                    "margin, and the feasibility boundary (largest and smallest feasible "
                    "acceleration or demand per speed).",
        epilog="Example: gearsym map dct --shift 1:2 --speed 5:120:60 --accel 0:3:61 "
               "--out map/")
    _map_options(p)
    p.add_argument("--boundary", action="store_true",
                   help="print the feasibility boundary per speed instead of the grid")
    from .cli import add_jerk_options

    add_jerk_options(p)
    p.add_argument("--jerk-levels", default=None, metavar="J1,J2,...",
                   help="contour levels of --least-jerk's shading, m/s^3 (default 2,5,10)")
    p.set_defaults(func=cmd_map)

    p = sub.add_parser(
        "sweep", help="maps over every combination of varied design parameters",
        description="A map for every combination of the varied parameters and each design's "
                    "coverage (the fraction of the envelope's points where a no-jerk shift "
                    "is feasible, per shift and overall), ranked, on Dask distributed (pip install "
                    "'gearsym[sweep]'): a local cluster of threads by default, --workers N "
                    "local processes, or --scheduler tcp://HOST:PORT; without Dask, in this "
                    "process.",
        epilog="Example: gearsym sweep dct --shift 1:2 --vary P_max=150e3:250e3:5 "
               "--vary i2=5:7:5 --speed 5:120:40 --accel 0:3:31")
    _map_options(p)
    p.add_argument("--vary", action="append", default=[], required=True,
                   metavar="NAME=LO:HI:N", help="a varied parameter (repeatable)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, tcp://HOST:PORT (default: a local "
                        "cluster)")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="a local Dask cluster of N worker processes (default: a local "
                        "cluster of threads; without Dask, this process)")
    p.set_defaults(func=cmd_sweep)


def _sets(items) -> dict[str, float]:
    from .cli import set_overrides

    return set_overrides(items)


def _kw(args) -> dict:
    from .validate import SYNC_TIME_S, TRANSFER_TIME_S, in_range

    in_range("--transfer-time", args.transfer_time, TRANSFER_TIME_S)  # as check does
    if args.max_sync_time is not None:
        in_range("--max-sync-time", args.max_sync_time, SYNC_TIME_S)
    kw = {"speed_kmh": args.speed, "transfer_time": args.transfer_time,
          "vehicle": args.vehicle, "params": _sets(args.set),
          "max_sync_time": args.max_sync_time, "transfer_profile": args.transfer_profile}
    kw["accel" if args.accel is not None else "dtd"] = (args.accel if args.accel is not None
                                                         else args.dtd)
    return kw


def _out_dir(path: Path | None) -> None:
    """Check that ``--out`` can be created (nothing is created before the run succeeds)."""
    if path is not None:
        from .validate import output_folder

        output_folder(path, create=False)


def _figures_or_note(what: str) -> bool:
    """Whether matplotlib (the ``plots`` extra) is there to draw ``what``; if not, say on
    stderr which figure is skipped and how to get it (the CSV and JSON are written anyway)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print(f"gearsym: note: {what} not drawn: matplotlib is not installed (pip install "
              "'gearsym[plots]'); the CSV and JSON are written.", file=sys.stderr)
        return False
    return True


def _progress() -> bool:
    """A progress bar only on a terminal (no carriage-return frames in a log file), unless
    ``GEARSYM_PROGRESS`` says otherwise (``1`` always, ``0`` never)."""
    forced = os.environ.get("GEARSYM_PROGRESS", "").strip()
    if forced in ("0", "1"):
        return forced == "1"
    return sys.stderr.isatty()


def _emit(data) -> None:
    json.dump(data, sys.stdout, indent=2)
    sys.stdout.write("\n")


def _file_name(shift: str) -> str:
    return "map_" + shift.replace(":", "-")


def cmd_map(args: argparse.Namespace) -> None:
    from . import api
    from .numeric.least_jerk import DEFAULT_LEVELS, check_budget, parse_levels

    levels = DEFAULT_LEVELS if args.jerk_levels is None else parse_levels(args.jerk_levels)
    if args.jerk_budget is not None:
        check_budget(args.jerk_budget)
    jerk = args.least_jerk or args.jerk_budget is not None or args.jerk_levels is not None
    _out_dir(args.out)
    maps = api.map(args.arch, args.shift, progress=_progress(), least_jerk=jerk,
                   jerk_budget=args.jerk_budget, **_kw(args))
    maps = maps if isinstance(maps, dict) else {maps.shift: maps}
    drawn = False
    if args.out is not None:
        from . import outputs
        from .jsonable import jsonable
        from .validate import output_folder

        drawn = _figures_or_note("the map figure (" + ", ".join(
            f"{_file_name(n)}.png/.svg" for n in maps) + ")")
        output_folder(args.out)
        for name, m in maps.items():
            base = _file_name(name)
            rows = m.to_rows()

            def table(fh, rows=rows) -> None:
                w = csv.DictWriter(fh, fieldnames=list(rows[0]))
                w.writeheader()
                w.writerows(rows)

            outputs.write_with(args.out / f"{base}.csv", table)
            outputs.write_text(args.out / f"{base}.json",
                               json.dumps(m.to_dict(), indent=1) + "\n")
            if drawn:
                from .paper import map_figure

                map_figure.save(map_figure.map_figure(m), args.out, base)
                if jerk:
                    from .paper.jerk_figure import least_jerk_figure

                    map_figure.save(least_jerk_figure(m, levels), args.out,
                                    f"{base}_least_jerk")
            outputs.write_text(args.out / f"{base}_boundary.json",
                               json.dumps(jsonable(m.boundary), indent=1) + "\n")
    if args.boundary:
        _print_boundary(args, maps)
        return
    if args.format == "json":
        if len(maps) == 1 and args.shift != "all":
            _emit(next(iter(maps.values())).to_dict())
        else:
            first = next(iter(maps.values()))
            _emit({"architecture": first.architecture, "shift": "all",
                   "maps": [m.to_dict() for m in maps.values()]})
        return
    for m in maps.values():
        _print_map(m)
        if jerk:
            from .numeric.least_jerk import map_lines

            for line in map_lines(m, levels, args.jerk_budget):
                print(line)
    if args.out is not None:
        print(f"wrote CSV, JSON{' and figures' if drawn else ''} to {args.out}/")


def _print_boundary(args, maps) -> None:
    from .jsonable import jsonable

    if args.format == "json":
        first = next(iter(maps.values()))
        data = {"architecture": first.architecture,
                "boundary": {k: jsonable(m.boundary) for k, m in maps.items()},
                "parameters": first.parameters}
        _emit(data)
        return
    for name, m in maps.items():
        b = m.boundary
        print(f"{m.architecture}, shift {name}: feasibility boundary per speed "
              "('>=' / '<=': the limit lies beyond the grid's range)")
        print(f"{'km/h':>8} {'a_max m/s2':>11} {'DTD_max %':>10} {'a_min m/s2':>11} "
              f"{'DTD_min %':>10}")
        for i, v in enumerate(b["speed_kmh"]):
            cells = [_bound_cell(b, key, edge, i) for key, edge in (
                ("accel_max_mps2", "max_at_range_end"), ("dtd_max_percent", "max_at_range_end"),
                ("accel_min_mps2", "min_at_range_end"), ("dtd_min_percent", "min_at_range_end"))]
            print(f"{v:8.2f} {cells[0]:>11} {cells[1]:>10} {cells[2]:>11} {cells[3]:>10}")


def _bound_cell(b: dict, key: str, edge: str, i: int) -> str:
    x = b[key][i]
    if x != x:
        return "-"
    return ((">=" if "max" in key else "<=") if b[edge][i] else "") + f"{x:.3f}"


def _print_map(m) -> None:
    import numpy as np

    f = m.fields
    unit = "m/s^2" if m.axis == "accel_mps2" else "%"
    print(f"{m.architecture}, shift {m.shift}: {100 * m.coverage:.1f} % of "
          f"{f['feasible'].size} points feasible ('#' feasible, '.' not, '?' no verdict); "
          f"rows: {m.axis.split('_')[0]} ({unit}) high to low, columns: speed (km/h) low to "
          "high")
    step = max(1, len(m.speed_kmh) // 100)
    for j in range(len(m.values) - 1, -1, -1):
        col = f["feasible"][::step, j]
        line = "".join("?" if x != x else ("#" if x == 1.0 else ".") for x in col)
        print(f"{m.values[j]:9.3f} {line}")
    print(f"{'':9} {m.speed_kmh[0]:g} .. {m.speed_kmh[-1]:g} km/h")
    names, counts = np.unique(m["binding"], return_counts=True)
    print("deciding limit: " + "; ".join(f"{n} {c}" for n, c in zip(names, counts)))


def cmd_sweep(args: argparse.Namespace) -> None:
    from . import api
    from .numeric.envelope import parse_range

    vary = {}
    for item in args.vary:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise GearsymError(f"--vary {item!r}: expected NAME=LO:HI:N.")
        parse_range(text, f"--vary {name.strip()}")
        vary[name.strip()] = text
    if args.workers is not None and args.workers < 1:
        raise GearsymError(f"--workers {args.workers}: must be at least 1.")
    _out_dir(args.out)
    result = api.sweep(args.arch, args.shift, vary=vary, scheduler=args.scheduler,
                       workers=args.workers, progress=_progress(), **_kw(args))
    if args.out is not None:
        from . import outputs
        from .validate import output_folder

        output_folder(args.out)
        outputs.write_text(args.out / "sweep.json", json.dumps(result, indent=1) + "\n")

        def table(fh) -> None:
            w = csv.writer(fh)
            shifts = list(result["designs"][0]["coverage_by_shift"])
            w.writerow([*result["varied"], "coverage", *(f"coverage_{s}" for s in shifts)])
            for d in result["designs"]:
                w.writerow([*d["params"].values(), d["coverage"],
                            *d["coverage_by_shift"].values()])

        outputs.write_with(args.out / "sweep.csv", table)
        if _figures_or_note("the sweep figure (sweep.png/.svg)"):
            from .paper import map_figure

            map_figure.save(map_figure.sweep_figure(result), args.out, "sweep")
    if args.format == "json":
        _emit(result)
        return
    print(f"{result['architecture']}, shift {result['shift']}: {len(result['designs'])} "
          "designs, ranked by coverage (fraction of envelope points feasible)")
    for rank, d in enumerate(result["designs"], 1):
        params = ", ".join(f"{k}={v:g}" for k, v in d["params"].items())
        per = "; ".join(f"{k}: {100 * v:.1f} %" for k, v in d["coverage_by_shift"].items())
        print(f"{rank:4d}. {100 * d['coverage']:5.1f} %  {params}  ({per})")
