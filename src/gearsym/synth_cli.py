"""``gearsym synth``: enumerate planetary gearboxes, remove duplicates, screen them
numerically and write a topology file per survivor (docs/synthesis.md)."""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

from .errors import GearsymError
from .jsonable import jsonable


def _betas(text: str | None, n: int) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise GearsymError(f"--beta {text!r}: expected {n} comma-separated numbers.") from None
    if len(values) != n:
        raise GearsymError(f"--beta {text!r}: expected {n} value(s), one per set, got "
                           f"{len(values)}.")
    if not all(0 < v < 1e3 for v in values) or 1.0 in values:
        raise GearsymError(f"--beta {text!r}: ring/sun ratios must be positive, finite and "
                           "not 1.")
    return values


def _range(text: str | None, option: str) -> tuple[float, float] | None:
    """``LO:HI``, two positive finite numbers with LO < HI."""
    if text is None:
        return None
    parts = text.split(":")
    try:
        lo, hi = (float(x) for x in parts)
    except ValueError:
        raise GearsymError(f"{option} {text!r}: expected LO:HI, two numbers.") from None
    if not (0 < lo < hi < 1e6):
        raise GearsymError(f"{option} {text!r}: expected 0 < LO < HI, finite.")
    return lo, hi


def _targets(args: argparse.Namespace):
    from .synth.fit import Targets

    ring_sun = _range(args.ring_sun, "--ring-sun") or (1.5, 4.5)
    if ring_sun[0] <= 1.0:
        raise GearsymError(f"--ring-sun {args.ring_sun!r}: a ring has more teeth than its "
                           "sun, so LO must exceed 1.")
    if args.reverse_ratio is not None and not args.reverse:
        raise GearsymError("--reverse-ratio needs --reverse (a reverse gear to fit).")
    return Targets(first=_range(args.first, "--first"), spread=_range(args.spread, "--spread"),
                   reverse=_range(args.reverse_ratio, "--reverse-ratio"),
                   progressive=args.progressive, ring_sun=ring_sun)


DEFAULT_MAX_SUBSETS = 3e7     # about 10 min of CPU for the screen alone

RANK_COLUMNS = ("rank", "name", "pareto", "coverage", "spread", "step_unevenness",
                "elements", "max_slip_per_input", "ratios", "set_ratios", "coverage_by_shift",
                "file")


def _rank(args: argparse.Namespace, result, survivors: list[dict], out: Path) -> dict:
    """Item 5: the map stage on Dask, the ranked table (CSV, JSON) and the figure."""
    from .api import Progress
    from .synth.rank import figure, rank

    speeds, values = args.rank_speeds, args.rank_accels
    params = {"i_fd": args.final_drive}
    bar = Progress("synth rank", not args.quiet)
    start = time.monotonic()
    try:
        table = rank(result.survivors, [s["name"] for s in survivors],
                     [s["file"] for s in survivors], result.space.forward, speeds, values,
                     params, args.transfer_time, args.scheduler, args.workers, bar)
    except BaseException:
        bar.end()
        raise
    seconds = time.monotonic() - start
    run_on = (args.scheduler if args.scheduler else
              f"a local cluster of {args.workers} worker process(es)" if args.workers
              else "a local cluster of one thread")
    ranking = {"speed_kmh": speeds, "accel_mps2": values, "final_drive": args.final_drive,
               "transfer_time_s": args.transfer_time, "seconds": seconds, "run_on": run_on,
               "table": table}
    (out / "ranked.json").write_text(json.dumps(jsonable(ranking), indent=2) + "\n",
                                     encoding="utf-8")
    with open(out / "ranked.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(RANK_COLUMNS)
        for r in table:
            w.writerow([" ".join(f"{x:.9g}" for x in r[k]) if k in ("ratios", "set_ratios")
                        else " ".join(f"{a}={b:.6g}" for a, b in r[k].items())
                        if k == "coverage_by_shift" else
                        f"{r[k]:.9g}" if isinstance(r[k], float) else r[k]
                        for k in RANK_COLUMNS])
    try:
        figure(table, out / "ranking")
    except ImportError:
        print("synth: matplotlib is not installed, no ranking figure (pip install "
              "'gearsym[plots]')", file=sys.stderr)
    return ranking


def _grid_axis(text: str, option: str, bounds):
    from .api import range_values

    return range_values(text, option, bounds)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def cmd_synth(args: argparse.Namespace) -> None:
    from .synth.run import SUBSETS_PER_SECOND, plan, run
    from .synth.space import DOUBLE, SIMPLE, Space
    from .synth.toml_out import to_toml
    from .validate import output_folder

    if not 1 <= args.sets <= 3:
        raise GearsymError(f"--sets {args.sets}: this version enumerates 1 to 3 planetary "
                           "sets.")
    if not 0 <= args.double_pinion <= args.sets:
        raise GearsymError(f"--double-pinion {args.double_pinion}: between 0 and --sets "
                           f"({args.sets}).")
    if not 2 <= args.elements <= 6:
        raise GearsymError(f"--elements {args.elements}: this version places 2 to 6 shift "
                           "elements.")
    if args.max_subsets < 0:
        raise GearsymError(f"--max-subsets {args.max_subsets}: not negative.")
    if args.verify_same is not None and args.verify_same < 1:
        raise GearsymError(f"--verify-same {args.verify_same}: at least 1 merge of each "
                           "kind.")
    if not 2 <= args.forward <= 2 ** args.elements:
        raise GearsymError(f"--forward {args.forward}: at least 2 forward gears.")
    types = (SIMPLE,) * (args.sets - args.double_pinion) + (DOUBLE,) * args.double_pinion
    space = Space(types, args.elements, args.forward, args.reverse,
                  free_input=not args.no_free_input, housing=not args.no_housing,
                  one_way=args.one_way)
    betas = _betas(args.beta, args.sets)
    targets = _targets(args)
    if args.rank:
        from .validate import ACCEL_MPS2, SPEED_KMH

        if args.scheduler is not None:
            from .dask_client import scheduler_address

            scheduler_address(args.scheduler)
        if args.workers is not None and not 1 <= args.workers <= 256:
            raise GearsymError(f"--workers {args.workers}: from 1 to 256.")
        if not (0 < args.final_drive < 100):
            raise GearsymError(f"--final-drive {args.final_drive}: between 0 and 100.")
        if not (0 < args.transfer_time <= 10):
            raise GearsymError(f"--transfer-time {args.transfer_time}: seconds, between 0 "
                               "and 10.")
        args.rank_speeds = _grid_axis(args.speed, "--speed", SPEED_KMH)
        args.rank_accels = _grid_axis(args.accel, "--accel", ACCEL_MPS2)
    elif args.scheduler is not None or args.workers is not None:
        raise GearsymError("--scheduler and --workers run the ranking's map stage: give "
                           "--rank too.")
    output_folder(args.out, create=False)       # fail before the search, not after
    verify = None
    if args.verify_structure:
        try:
            import networkx  # noqa: F401
        except ImportError:
            raise GearsymError("--verify-structure needs networkx; install the synth extra: "
                               "pip install 'gearsym[synth]'.") from None
        from .synth.canonical import isomorphic, typed_graph

        def verify(a, b) -> bool:
            return isomorphic(typed_graph(a.layout, a.elements, a.gears),
                              typed_graph(b.layout, b.elements, b.gears))

    if args.verify_same is not None:
        try:
            import networkx  # noqa: F401
        except ImportError:
            raise GearsymError("--verify-same needs networkx; install the synth extra: "
                               "pip install 'gearsym[synth]'.") from None
    start = time.monotonic()
    layouts_plan = plan(space, betas)
    estimate = layouts_plan.subsets / SUBSETS_PER_SECOND
    if layouts_plan.subsets > args.max_subsets:
        raise GearsymError(
            f"the space is too big for --max-subsets {args.max_subsets:g}: its screen solves "
            f"{layouts_plan.subsets:.3g} gear subsets on {len(layouts_plan.orbits)} layouts "
            f"(one per class of set renumberings; {layouts_plan.labelled_layouts} labelled), "
            f"about {_duration(estimate)} of CPU at {SUBSETS_PER_SECOND:.0e} subsets a second, "
            "before the gear lists; raise --max-subsets to run it anyway.")
    if not args.quiet:
        print(f"synth: {len(layouts_plan.orbits)} layouts to screen "
              f"({layouts_plan.labelled_layouts} labelled), {layouts_plan.subsets:.3g} gear "
              f"subsets, about {_duration(estimate)} of CPU for the screen",
              file=sys.stderr, flush=True)
    step = [0.0]

    def progress(done: int, total: int, valid: int) -> None:
        now = time.monotonic()
        if not args.quiet and (done == total or now - step[0] > 1.0):
            step[0] = now
            left = (now - start) * (total - done) / done
            print(f"synth: {done}/{total} layouts screened, {valid} valid candidates "
                  f"({now - start:.0f} s, about {_duration(left)} left)", file=sys.stderr,
                  flush=True)

    result = run(space, betas, progress, verify, layouts_plan,
                 merge_sample=args.verify_same or 0)
    same_checks = None
    if args.verify_same is not None:
        from .synth.confirm import confirm

        same_checks = confirm(result.structural_merges, result.kinematic_merges, space.types)
        same_checks["merges"] = result.merges
    rejected = []
    if targets.active:
        from .synth.run import apply_targets

        rejected = apply_targets(result, targets)
    seconds = time.monotonic() - start
    out = output_folder(args.out)
    survivors = []
    for i, c in enumerate(result.survivors, start=1):
        name = f"synth-{i:04d}"
        path = out / f"{name}.toml"
        path.write_text(to_toml(c, name), encoding="utf-8")
        survivors.append({"name": name, "file": str(path), **c.to_dict()})
    options = {"sets": args.sets, "double_pinion": args.double_pinion,
               "elements": args.elements, "forward": args.forward, "reverse": args.reverse,
               "free_input": space.free_input, "housing": space.housing,
               "one_way": space.one_way,
               "set_ratios": list(result.betas)}
    from .synth.run import WHY

    discarded = [{"reason": k, "structures": v, "why": WHY[k]}
                 for k, v in result.discarded.items()]
    if targets.active:
        from .synth.fit import WHY as FIT_WHY

        options["targets"] = targets.to_dict()
        discarded += [{"reason": k, "candidates": v, "why": FIT_WHY[k]}
                      for k, v in result.discarded_by_targets.items()]
    report = {"options": options, "counts": result.counts, "discarded": discarded,
              "seconds": seconds,
              "survivors": survivors}
    if targets.active:
        report["rejected_by_targets"] = rejected
    if same_checks is not None:
        report["same_checks"] = same_checks
    if args.rank:
        report["ranking"] = _rank(args, result, survivors, out)
        result.counts["ranked"] = len(report["ranking"]["table"])
    (out / "synth.json").write_text(json.dumps(jsonable(report), indent=2) + "\n",
                                    encoding="utf-8")
    with open(out / "survivors.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["name", "gear", "engaged", "ratio"])
        for s in survivors:
            for g in s["gears"]:
                w.writerow([s["name"], g["gear"], " ".join(g["engaged"]), f"{g['ratio']:.9g}"])
    if args.format == "json":
        json.dump(jsonable(report), sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    c = result.counts
    print(f"search space: {args.sets} set(s) ({args.double_pinion} double-pinion), "
          f"{args.elements} elements, {args.forward} forward gear(s)"
          f"{' and a reverse' if args.reverse else ''}")
    for key in ("layouts", "layout_orbits", "raw", "valid", "one_way_variants",
                "valid_structures", "structurally_unique", "structurally_unique_structures",
                "kinematically_unique", "meeting_targets", "ranked"):
        if key in c:
            print(f"  {key.replace('_', ' ')}: {c[key]}")
    print("raw structures discarded:")
    for d in discarded:
        if "structures" in d:
            print(f"  {d['structures']}: {d['why']}")
    if targets.active:
        print("survivors discarded by the ratio targets:")
        for d in discarded:
            if "candidates" in d and d["candidates"]:
                print(f"  {d['candidates']}: {d['why']}")
    if same_checks is not None:
        st, kn = same_checks["structural"], same_checks["kinematic"]
        print(f"gearsym same confirmed {st['confirmed']} of {st['checked']} sampled structural "
              f"merges (of {result.merges['structural']}); exact ratio functions confirmed "
              f"{kn['confirmed']} of {kn['checked']} sampled kinematic merges (of "
              f"{result.merges['kinematic']}), {kn['same_gearbox']} of them the same gearbox")
    print(f"wrote {len(survivors)} topology files, synth.json and survivors.csv to {out}/ "
          f"({seconds:.1f} s)")
    if args.rank:
        rk = report["ranking"]
        print(f"ranked by no-jerk coverage ({rk['seconds']:.1f} s on {rk['run_on']}): "
              "ranked.csv, ranked.json, ranking.png, ranking.svg")
        for r in rk["table"][:10]:
            print(f"  {r['rank']:3d}. {r['name']}  coverage {100 * r['coverage']:5.1f} %  "
                  f"spread {r['spread']:.3g}  elements {r['elements']}"
                  f"{'  (Pareto)' if r['pareto'] else ''}")


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth", help="enumerate planetary gearboxes and screen them",
        description="Enumerate every way to join 1 to 3 planetary sets into shafts, place "
                    "the input, the output and the shift elements, keep those whose gears "
                    "each leave one degree of freedom with a finite non-zero ratio and "
                    "follow one another by single transitions, remove structural and "
                    "kinematic duplicates, and write a topology file per survivor "
                    "(docs/synthesis.md).",
        epilog="Example: gearsym synth --sets 2 --elements 3 --forward 3 --out synth/")
    p.add_argument("--sets", type=int, default=2, metavar="N",
                   help="planetary sets, 1 to 3 (default 2)")
    p.add_argument("--double-pinion", type=int, default=0, metavar="M",
                   help="how many of the sets are double-pinion (default 0)")
    p.add_argument("--elements", type=int, default=3, metavar="K",
                   help="shift elements (clutches and brakes), 2 to 6 (default 3)")
    p.add_argument("--forward", type=int, default=3, metavar="F",
                   help="forward gears wanted (default 3)")
    p.add_argument("--reverse", action="store_true", help="want one reverse gear too")
    p.add_argument("--one-way", action="store_true",
                   help="also every variant in which brakes that can be are one-way brakes "
                        "(each released in an upshift, freewheeling in every later gear)")
    p.add_argument("--beta", metavar="B1,B2",
                   help="nominal ring/sun ratios of the sets, at which gear order and sign "
                        "are decided (default 2.13,2.87,3.41)")
    p.add_argument("--first", metavar="LO:HI",
                   help="ratio target: the first gear's ratio in LO..HI (the set ratios are "
                        "fitted per candidate; those that cannot meet a target are dropped)")
    p.add_argument("--spread", metavar="LO:HI",
                   help="ratio target: the spread, first over last forward ratio, in LO..HI")
    p.add_argument("--reverse-ratio", metavar="LO:HI",
                   help="ratio target: the reverse ratio's magnitude in LO..HI")
    p.add_argument("--progressive", action="store_true",
                   help="ratio target: each step r_i/r_(i+1) no larger than the one before")
    p.add_argument("--ring-sun", metavar="LO:HI",
                   help="the ring/sun ratios the fit may use (default 1.5:4.5, what real "
                        "teeth make)")
    p.add_argument("--rank", action="store_true",
                   help="rank the survivors by no-jerk coverage on Dask: ranked.csv, "
                        "ranked.json and ranking.png/.svg (coverage against spread, the "
                        "Pareto front marked)")
    p.add_argument("--speed", default="10:120:6", metavar="LO:HI:N",
                   help="with --rank: the grid's vehicle speeds, km/h (default 10:120:6)")
    p.add_argument("--accel", default="0.5:3:6", metavar="LO:HI:N",
                   help="with --rank: the grid's accelerations, m/s^2 (default 0.5:3:6)")
    p.add_argument("--final-drive", type=float, default=4.0, metavar="I",
                   help="with --rank: the survivors' final drive i_fd (default 4)")
    p.add_argument("--transfer-time", type=float, default=0.2, metavar="S",
                   help="with --rank: the torque transfer time, s (default 0.2)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="with --rank: a local Dask cluster of N worker processes (default: "
                        "one worker thread in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="with --rank: run the map stage on this Dask scheduler, "
                        "tcp://HOST:PORT")
    p.add_argument("--no-free-input", action="store_true",
                   help="the input must be a set member's shaft (no clutch-only input shaft)")
    p.add_argument("--no-housing", action="store_true",
                   help="no member permanently on the housing")
    p.add_argument("--verify-structure", action="store_true",
                   help="confirm every structural duplicate by a networkx isomorphism")
    p.add_argument("--verify-same", type=int, metavar="N",
                   help="check a sample of N structural and N kinematic merges with gearsym "
                        "same and exact ratio functions (SymPy); the counts go to synth.json")
    p.add_argument("--max-subsets", type=float, default=DEFAULT_MAX_SUBSETS, metavar="N",
                   help="refuse a space whose screen solves more gear subsets (the estimate "
                        f"is printed; default {DEFAULT_MAX_SUBSETS:.0e})")
    p.add_argument("--out", type=Path, required=True, metavar="DIR",
                   help="folder for the survivors' TOML, synth.json and survivors.csv")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="output format (default: text); JSON goes to stdout alone")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_synth)
    add_same(sub)


def cmd_same(args: argparse.Namespace) -> None:
    from .same import same

    result = same(args.a, args.b)
    if args.format == "json":
        json.dump(jsonable(result), sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return
    print(f"same gearbox dynamically: {'yes' if result['same'] else 'no'}")
    print(f"same structure: {'yes' if result['structure'] else 'no'}")
    if not result["same"]:
        print(f"why not: {result['why']}")
    m = result["mapping"]
    if m:
        print("mapping (A -> B):")
        for key in ("shafts", "sets", "elements", "gears", "parameters"):
            pairs = ", ".join(f"{x} -> {y}" for x, y in m[key].items())
            print(f"  {key}: {pairs or '-'}")
        if m["parameters_b"]:
            pairs = ", ".join(f"{x} = {y}" for x, y in m["parameters_b"].items())
            print(f"  B's parameters set to A's values: {pairs}")
        if m["reversed"]:
            print(f"  clutches with sides a and b swapped: {', '.join(m['reversed'])}")
        for side in ("a", "b"):
            if m["fused"][side]:
                print(f"  engaged in every gear of {side.upper()}, fused away: "
                      f"{', '.join(m['fused'][side])}")


def add_same(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "same", help="whether two topology files are the same gearbox",
        description="Whether two topology files (or built-in names) describe the same "
                    "gearbox: structurally (an isomorphism of their typed graphs of sets, "
                    "members, shafts, elements and gears) and dynamically (equal gear ratios, "
                    "reduced equations and C1..C8 of every shift under a mapping of gears, "
                    "elements and parameters, checked in SymPy; an element engaged in every "
                    "gear may be fused away). The mapping is printed (docs/synthesis.md).",
        epilog="Example: gearsym same docs/topologies/simpson.toml synth/synth-0003.toml")
    p.add_argument("a", metavar="A", help="a topology file or built-in name")
    p.add_argument("b", metavar="B", help="a topology file or built-in name")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="output format (default: text); JSON goes to stdout alone")
    p.set_defaults(func=cmd_same)
