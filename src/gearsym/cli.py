"""The ``gearsym`` command (README.md, "The command line"; docs/topology-format.md).

The last link of the chain: it parses the command line, calls the layers below, and turns
every :class:`GearsymError` into a one-paragraph message and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from . import __version__
from .builtins import BUILTINS
from .errors import GearsymError, did_you_mean
from .jsonable import jsonable
from .numeric.types import DEFAULT_TRANSFER_TIME
from .numeric.types import TRANSFER_PROFILES as PROFILES

if TYPE_CHECKING:  # the commands that derive import SymPy themselves; check and the rest don't
    import sympy as sp

    from .symbolic.model import Analysis, ShiftModel
    from .symbolic.topology import Topology

ARCH_HELP = f"a built-in architecture ({', '.join(BUILTINS)}) or the path of a topology file"


def _assignment(item: str) -> tuple[str, str, float]:
    """``NAME=VALUE`` of ``--set``: the name, the value's text and its (finite) number."""
    name, sep, text = item.partition("=")
    if not sep:
        raise GearsymError(f"--set {item!r}: expected NAME=VALUE.")
    try:
        number = float(text)
    except ValueError:
        raise GearsymError(f"--set {item!r}: value {text!r} is not a number.") from None
    if number != number or abs(number) == float("inf"):
        raise GearsymError(f"--set {item!r}: value {text!r} is not finite.")
    return name.strip(), text.strip(), number


def _parse_sets(items: Sequence[str], top: Topology) -> dict[sp.Symbol, sp.Rational]:
    """``--set NAME=VALUE`` overrides on top of the topology's defaults (exact values)."""
    from .symbolic.expr import exact_number

    values = top.defaults()
    for item in items:
        name, text, number = _assignment(item)
        if name not in top.symbols:
            raise GearsymError(
                f"--set {item!r}: unknown parameter '{name}' for {top.source}"
                f"{did_you_mean(name, top.symbols)}; known: "
                f"{', '.join(top.symbols)}."
            )
        values[top.symbols[name]] = exact_number(number, f"--set {item!r}")
    return values


def _value(expr: sp.Expr, values: dict) -> float:
    import sympy as sp

    result = expr.xreplace(values)
    if result.has(sp.zoo, sp.nan) or not result.is_number or not abs(float(result)) < 1e300:
        raise GearsymError(f"the closed form {expr} has no finite value at these parameters.")
    return float(result)


def _used(args: argparse.Namespace, values: dict) -> dict:
    """``parameters`` and ``set`` of a symbolic command's JSON: every parameter's value the
    numbers were computed with (the defaults and ``--set``), and the ``--set`` values alone."""
    given = {name: number for name, _, number in map(_assignment, args.set)}
    return {"parameters": {"topology": {s.name: float(v) for s, v in values.items()}},
            "set": given}


def _emit_json(data: object) -> None:
    json.dump(jsonable(data), sys.stdout, indent=2, allow_nan=False)  # strict JSON
    sys.stdout.write("\n")


def _load(args: argparse.Namespace) -> tuple[Analysis, dict]:
    from .symbolic.model import analyze
    from .symbolic.rules import check_values
    from .symbolic.topology import load

    top = load(args.arch)
    values = _parse_sets(args.set, top)
    an = analyze(top)
    if args.set:
        check_values(an, values, "--set " + " --set ".join(args.set))
    return an, values


# ---------------------------------------------------------------- ratios
def cmd_ratios(args: argparse.Namespace) -> None:
    an, values = _load(args)
    top = an.topology
    F = _value(top.final_drive, values)
    rows = [(g, _value(g.ratio, values)) for g in an.gears]
    if args.format == "json":
        _emit_json({
            "topology": top.name, "final_drive": F,
            "gears": [{"gear": g.name, "engaged": list(g.engaged), "ratio": r,
                       "total_ratio": r * F, "ratio_expr": str(g.ratio)} for g, r in rows],
            "shifts": list(an.shifts), **_used(args, values),
        })
        return
    print(f"{top.name}: {top.title}" if top.title else top.name)
    drive = f"{F:g}" if top.final_drive.is_number else f"{top.final_drive} = {F:g}"
    print(f"final drive {drive}; ratio = input speed / output-shaft speed")
    header = ("gear", "engaged", "ratio", "total", "closed form")
    table = [(g.name, " ".join(g.engaged), f"{r:.4f}", f"{r * F:.4f}", str(g.ratio))
             for g, r in rows]
    widths = [max(len(str(x)) for x in col) for col in zip(header, *table)]
    for row in (header, *table):
        print("  ".join(str(x).ljust(w) for x, w in zip(row, widths)).rstrip())
    print(f"single-transition shifts: {', '.join(an.shifts) or 'none'}")


# ---------------------------------------------------------------- coeffs
def _shift_model(args: argparse.Namespace) -> tuple[ShiftModel, dict, str]:
    """The shift's model with ``--subs`` applied, the ``--set`` values and a note of both."""
    from .symbolic.subs import parse_subs, substitute_model

    an, values = _load(args)
    sm = an.shift(args.shift)
    mapping = parse_subs(args.subs, an.topology)
    note = ("substituted: " + ", ".join(f"{k} = {v}" for k, v in mapping.items())
            if mapping else "")
    return substitute_model(sm, mapping), values, note


def cmd_coeffs(args: argparse.Namespace) -> None:
    from .symbolic import printing

    sm, values, note = _shift_model(args)
    top = sm.topology
    if args.format == "json":
        _emit_json({
            "topology": top.name, "shift": sm.name,
            "off_going": sm.element_a, "on_coming": sm.element_b,
            "substitutions": dict(a.split("=", 1) for a in args.subs), **_used(args, values),
            **printing.coefficients_json(sm, lambda v: _value(v, values)),
        })
        return
    if args.format == "latex":
        print(printing.coefficients_latex(sm, note))
        return
    if note:
        print(note)
    print(printing.coefficients_text(sm, lambda v: _value(v, values)))


# ---------------------------------------------------------------- equations
def cmd_equations(args: argparse.Namespace) -> None:
    from .symbolic import driveline, printing
    from .symbolic.model import T_o, w_in, w_out

    sm, values, note = _shift_model(args)
    top = sm.topology
    M, D, B = sm.mass_matrix, sm.damping_matrix, sm.element_matrix
    rhs = sm.c_form()
    mn = printing.meaning(sm)
    if args.format == "json":
        _emit_json({
            "topology": top.name, "shift": sm.name,
            "off_going": sm.element_a, "on_coming": sm.element_b, "locked": list(sm.common),
            "substitutions": dict(a.split("=", 1) for a in args.subs), **_used(args, values),
            "speeds": {k: [str(a), str(b)] for k, (a, b) in sm.speed.items()},
            "mass_matrix": [[str(x) for x in M.row(i)] for i in range(2)],
            "damping_matrix": [[str(x) for x in D.row(i)] for i in range(2)],
            "element_matrix": [[str(x) for x in B.row(i)] for i in range(2)],
            "forcing": [str(f) for f in sm.forcing()],
            "c_form": {"X": str(mn.X), "Y": str(mn.Y),
                       "damped_intermediate_shafts": list(mn.damped_intermediate),
                       "T_A": {"symbol": mn.T_A, "paper": mn.paper_T_A},
                       "T_B": {"symbol": mn.T_B, "paper": mn.paper_T_B},
                       "input": str(rhs[0]), "output": str(rhs[1])},
            "driveline": driveline.describe(),
        })
        return
    header = printing.describe_text(sm)
    out = ([note] if note else []) + header[:1]
    out.append("\nShaft speeds (kinematics, in the free speeds w_in, w_out):")
    for shaft, (a, b) in sm.speed.items():
        out.append(f"  w_{shaft} = {a * w_in + b * w_out}")
    out.append(f"\nMass-matrix form  M q' = -D q + [T_m, {-T_o / top.final_drive}] + B "
               f"[{printing.SLOT_A}, {printing.SLOT_B}],  q = [w_in, w_out]:")
    for name, mat in (("M", M), ("D", D), ("B", B)):
        for i in range(2):
            out.append(f"  {name}[{i},:] = [{mat[i, 0]},  {mat[i, 1]}]")
    out.append("\nC-form (paper, Eq:DBTcom1-2):")
    out += [ln if ln.startswith("  ") else f"  {ln}"
            for ln in printing.coefficients_text(sm).splitlines()[1:]]
    out.append("\nVehicle, driveline and no-jerk conditions (paper, section 2.1):")
    out.append(driveline.describe())
    print("\n".join(out))


# ---------------------------------------------------------------- derive
def cmd_derive(args: argparse.Namespace) -> None:
    from . import codegen
    from .symbolic.topology import load
    from .validate import output_folder

    top = load(args.arch)
    output_folder(args.out, create=False)  # created by codegen.write, once all is derived
    command = f"`gearsym derive {Path(args.arch).name} --out DIR`"
    files = codegen.architecture_files(top, command)
    from .numeric.loader import MANIFEST, manifest_text

    files[MANIFEST] = manifest_text(files, f"{codegen.module_name(top.name)}.py")
    for path in codegen.write(files, args.out):
        print(path)


# ---------------------------------------------------------------- init
def cmd_init(args: argparse.Namespace) -> None:
    from .symbolic.starter import STARTERS

    if args.file.exists():
        raise GearsymError(f"{args.file}: already exists; gearsym init never overwrites a file.")
    try:
        with open(args.file, "x", encoding="utf-8", newline="\n") as f:
            f.write(STARTERS[args.kind])
    except OSError as exc:
        raise GearsymError(f"{args.file}: cannot be written ({exc.strerror}).") from None
    if args.kind == "vehicle":
        print(f"wrote {args.file}: a vehicle and motor starter; try `gearsym check dct --shift "
              f"up --speed 65 --accel 1.0 --vehicle {args.file}`")
        return
    print(f"wrote {args.file}: a {args.kind} starter; try `gearsym ratios {args.file}`")


# ---------------------------------------------------------------- check
def set_overrides(items: Sequence[str]) -> dict[str, float]:
    """``--set NAME=VALUE`` as numbers by name (checked against the model by ``setup``)."""
    return {name: number for name, _, number in map(_assignment, items)}


def _setup(args: argparse.Namespace, shift: str, speed: float, accel: float | None,
           dtd: float | None):
    from .numeric.setup import setup
    from .validate import SYNC_TIME_S, TRANSFER_TIME_S, in_range

    in_range("--transfer-time", args.transfer_time, TRANSFER_TIME_S)
    if getattr(args, "max_sync_time", None) is not None:
        in_range("--max-sync-time", args.max_sync_time, SYNC_TIME_S)
    return setup(args.arch, shift, speed, accel=accel, dtd_percent=dtd,
                 params=set_overrides(args.set), vehicle=args.vehicle)


def _architecture(arch: str, s) -> str:
    return arch if arch in BUILTINS else s.shift.arch


def cmd_check(args: argparse.Namespace) -> None:
    from .numeric.check import check

    s = _setup(args, args.shift, args.speed, args.accel, args.dtd)
    v = check(s.shift, s.scenario, s.motor, args.transfer_time, s.vehicle.dTdt_max,
              args.max_sync_time, args.transfer_profile)
    v.architecture = _architecture(args.arch, s)
    if args.method != "theorem":
        from .numeric.ocp import decide

        v = decide(s.shift, s.scenario, s.motor, v, args.method, args.transfer_time,
                   s.vehicle.dTdt_max, args.max_sync_time)
    if args.least_jerk or args.jerk_budget is not None:
        from .numeric.least_jerk import attach

        attach(v, s, args.transfer_time, args.max_sync_time, args.jerk_budget)
    v.parameters = s.parameters()
    if args.certify:
        from .numeric.certify import attach as certify_attach

        certify_attach(v, s)
    if args.format == "json":
        if args.witness:
            v.witness  # noqa: B018 (built for the JSON: the actuation behind "feasible")
        _emit_json(v.to_dict())
        return
    from dataclasses import replace

    from .numeric.check import value_lines
    from .numeric.least_jerk import JERK_KEYS

    verdict = {True: "feasible", False: "NOT feasible", None: "no verdict"}[v.feasible]
    scn = v.values["scenario"]
    print(f"{v.architecture}, shift {v.shift} ({'up' if s.shift.upshift else 'down'}shift), "
          f"{scn['speed_kmh']:.1f} km/h, {scn['accel_mps2']:.3f} m/s^2, "
          f"DTD {scn['dtd_percent']:.1f} %")
    label = ("scenario 3, braking" if v.theorem == "regen" else f"Theorem {v.theorem}")
    label = v.values.get("blocked_by", label)
    if v.values.get("method") == "ocp":
        from .numeric.ocp import text_lines

        print(f"no-jerk gearshift: {verdict} (decided by the optimal-control oracle)")
        print(f"  {v.reason}")
        for line in text_lines(v):
            print(f"  {line}")
    else:
        print(f"no-jerk gearshift: {verdict} ({label})")
        print(f"  {v.reason}")
        for line in value_lines(replace(v, values={k: x for k, x in v.values.items()
                                                   if k not in JERK_KEYS})):
            print(f"  {line}")
    from .numeric.least_jerk import text as jerk_text

    for line in jerk_text(v):
        print(f"  {line}")
    _certify_lines(v)


def _certify_lines(v) -> None:
    if "certification" in v.values:
        from .numeric.certify import text_lines

        for line in text_lines(v.values["certification"]):
            print(f"  {line}")


def add_jerk_options(p: argparse.ArgumentParser) -> None:
    """``--least-jerk`` and ``--jerk-budget`` (check and map; issue 16.3)."""
    p.add_argument("--least-jerk", action="store_true",
                   help="also the least peak vehicle jerk, m/s^3, where no no-jerk shift "
                        "exists (0 where one does): the optimal-control oracle with the "
                        "no-jerk condition relaxed to |jerk| <= J, J minimised (gearsym[ocp]; "
                        "a local optimum, docs/certify.md)")
    p.add_argument("--jerk-budget", type=float, default=None, metavar="J",
                   help="whether a shift with a peak vehicle jerk of at most J m/s^3 exists "
                        "(implies --least-jerk)")


# ---------------------------------------------------------------- parser
def add_check_options(p: argparse.ArgumentParser) -> None:
    """The options every scenario command shares (check, map, sweep) after its axes."""
    p.add_argument("--transfer-time", type=float, default=DEFAULT_TRANSFER_TIME, metavar="S",
                   help=f"torque-transfer window t_tr, s (default {DEFAULT_TRANSFER_TIME:g}); "
                        "Theorem 2 decides over every transfer shape inside it that keeps "
                        "each element within its torque-rate limit")
    p.add_argument("--transfer-profile", choices=PROFILES, default="rate-limited",
                   help="Theorem 2's torque transfer: rate-limited (default; the best "
                        "admissible one, the off-going torque falling at the rate limit) or "
                        "linear (the paper's ramp over the whole window t_tr)")
    p.add_argument("--max-sync-time", type=float, default=None, metavar="S",
                   help="Theorem 3 and braking downshifts: longest acceptable "
                   "synchronisation time, s (default: any)")
    p.add_argument("--vehicle", metavar="FILE",
                   help="vehicle and motor TOML file (default: the paper's example vehicle)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a topology, vehicle or motor parameter (n_max in rpm)")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="output format (default: text); JSON goes to stdout alone")


#: Commands a user may look for under another name, and where they are.
COMMAND_HINTS = {"boundary": "map --boundary", "ratio": "ratios", "coefficients": "coeffs",
                 "coeff": "coeffs", "plot": "map --out DIR", "figures": "reproduce",
                 "simulate": "trajectory", "version": "--version"}


class _Parser(argparse.ArgumentParser):
    """argparse that takes every negative number as a value: ``--accel -1e3``, ``-inf``
    (argparse's own pattern knows only ``-1`` and ``-1.5``). No option starts with a digit,
    so nothing is lost."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = re.compile(
            r"-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\Z|-(inf|infinity|nan)\Z", re.IGNORECASE)

    def error(self, message: str):  # type: ignore[override]
        """argparse's message, with the user's text escaped (errors.printable) and a
        did-you-mean for an unknown command (``gearsym boundary`` -> ``gearsym map
        --boundary``)."""
        from .errors import printable

        m = re.match(r"argument COMMAND: invalid choice: '([^']*)'", message)
        if m:
            word = m.group(1)
            sub = next(a for a in self._actions if isinstance(a, argparse._SubParsersAction))
            hint = COMMAND_HINTS.get(word.lower())
            if hint:
                message += f"; did you mean `gearsym {hint}`?"
            else:
                message += did_you_mean(word, list(sub.choices))
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {printable(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="gearsym",
        description="Fundamental limits to no-jerk gearshifts of multi-speed EV transmissions, "
                    "derived symbolically from a topology file (Beaudoin & Boulet).",
        epilog="Examples: gearsym ratios dbt;  gearsym coeffs dbt --shift 1:2 --format latex;  "
               "gearsym coeffs my_gearset.toml --set I_r=0 --format json",
    )
    parser.add_argument("--version", action="version", version=f"gearsym {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def common(p: argparse.ArgumentParser, formats: Sequence[str]) -> None:
        p.add_argument("arch", metavar="ARCH", help=ARCH_HELP)
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="override a parameter default (SI units); repeatable")
        p.add_argument("--format", choices=formats, default="text",
                       help="output format (default: text); JSON goes to stdout alone")

    p = sub.add_parser("ratios", help="gear-ratio table",
                       description="The gears, the elements each engages, and the ratio "
                                   "input speed / output-shaft speed, closed form and value.")
    common(p, ("text", "json"))
    p.set_defaults(func=cmd_ratios)

    shift_help = "the shift A:B from gear A to gear B (default: the first two gears)"
    subs_help = ("substitute a parameter symbolically before the closed forms are cancelled, "
                 "e.g. I_r=0 or beta2=2*beta1 (numbers, parameter names, + - * / ** only); "
                 "repeatable")
    p = sub.add_parser("coeffs", help="closed-form C1-C8 of a shift",
                       description="The reduced equations of a shift in the paper's C-form: "
                                   "I_in w_in' = C1 X + C2 Y + C3 T_off + C4 T_on, "
                                   "I_out w_out' = C5 X + C6 Y + C7 T_off + C8 T_on "
                                   "(T_off: the off-going element's torque, T_on: the "
                                   "on-coming's).")
    common(p, ("text", "latex", "json"))
    p.add_argument("--shift", metavar="A:B", help=shift_help)
    p.add_argument("--subs", action="append", default=[], metavar="NAME=EXPR", help=subs_help)
    p.set_defaults(func=cmd_coeffs)

    p = sub.add_parser("equations", help="reduced equations of a shift, driveline, no-jerk",
                       description="Kinematics, mass-matrix form and C-form of a shift, and "
                                   "the vehicle/driveline model with the no-jerk conditions.")
    common(p, ("text", "json"))
    p.add_argument("--shift", metavar="A:B", help=shift_help)
    p.add_argument("--subs", action="append", default=[], metavar="NAME=EXPR", help=subs_help)
    p.set_defaults(func=cmd_equations)

    p = sub.add_parser("derive", help="generate NumPy and C modules for a topology",
                       description="Render the closed forms of a topology into a NumPy module "
                                   "and a C99 source and header (Theorem 1 and 3 checks), the "
                                   "same way generated/ is made for the built-ins.")
    p.add_argument("arch", metavar="FILE", help=ARCH_HELP)
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="target folder")
    p.set_defaults(func=cmd_derive)

    p = sub.add_parser("init", help="write a commented starter topology or vehicle file",
                       description="Write a commented topology file that passes `check`, to "
                                   "edit into your own gearbox (docs/topology-format.md), or "
                                   "with --kind vehicle a vehicle and motor file for "
                                   "--vehicle (docs/vehicle-format.md).")
    p.add_argument("--kind", choices=("planetary", "parallel", "vehicle"), default="planetary",
                   help="a planetary two-speed (default), a parallel-shaft dual-clutch, or a "
                        "vehicle and motor file")
    p.add_argument("file", type=Path, metavar="FILE", help="the file to create (never "
                   "overwritten)")
    p.set_defaults(func=cmd_init)

    p = sub.add_parser(
        "check", help="can this gearshift be made without jerk?",
        description="Decide whether a no-jerk gearshift is possible and which theorem "
                    "decides it (paper section 4): 1 for an upshift off a one-way element, 2 "
                    "off a friction element, 3 for a power-on downshift, regen for a braking "
                    "shift.",
        epilog="Example: gearsym check dct-owc --shift up --speed 65 --accel 1.0")
    p.add_argument("arch", metavar="ARCH",
                   help=ARCH_HELP + ", or a folder written by `gearsym derive`")
    p.add_argument("--shift", required=True, metavar="up|down|A:B",
                   help="up/down: between the two lowest gears; or A:B")
    p.add_argument("--speed", type=float, required=True, metavar="KMH",
                   help="vehicle speed at the start of the shift, km/h")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--accel", type=float, metavar="MPS2",
                     help="prescribed vehicle acceleration, m/s^2")
    how.add_argument("--dtd", type=float, metavar="PERCENT",
                     help="driver torque demand at the start, percent of the motor torque "
                          "available")
    add_check_options(p)
    p.add_argument("--method", choices=("theorem", "ocp", "auto"), default="theorem",
                   help="who decides: the paper's theorems (default), the optimal-control "
                        "oracle (ocp: direct collocation with CasADi/IPOPT, the gearsym[ocp] "
                        "extra; the theorem's verdict is shown beside it), or auto (the "
                        "oracle only where no theorem gives a verdict)")
    add_jerk_options(p)
    p.add_argument("--certify", action="store_true",
                   help="replay the verdict's witness with the forward hybrid simulation "
                        "(stick/slip, one-way elements) and report whether it certifies the "
                        "verdict, with the replay's deviations and the use of every limit "
                        "(docs/certify.md)")
    p.add_argument("--witness", action="store_true",
                   help="with --format json: add the feasible verdict's witness (the "
                        "actuation its theorem constructs, phase by phase; about a second to "
                        "build, so only on request; --certify includes it)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("reproduce", help="recompute every figure and table of the paper",
                       description="Recompute the paper's trajectories (T01, T02, T07, T03, "
                                   "T05), limit figures (LIM1, LIM2, LIMdownshift), motor maps "
                                   "(MAP1, MAP2) and Tables 2 and 4 for its example vehicle; "
                                   "write PNG, SVG, CSV, JSON, index.html and report.md.")
    p.add_argument("--out", type=Path, default=Path("results"), metavar="DIR",
                   help="output folder (default: results/)")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("trajectory", help="one no-jerk gearshift trajectory",
                       description="The phase-wise no-jerk trajectory of one shift (paper "
                                   "section 3.2): motor torque, speed and power, element "
                                   "torques; CSV on stdout or files with --out. Time t_s "
                                   "starts 0.05 s before the shift, in gear A, as the "
                                   "paper's figures do (shift_start_s in the JSON); "
                                   "t_shift_s counts from the shift's start.",
                       epilog="Examples: gearsym trajectory dct --scenario 1 --out traj/;  "
                              "gearsym trajectory dbt --shift up --speed 60 --accel 0.8")
    p.add_argument("arch", metavar="ARCH", help=ARCH_HELP)
    p.add_argument("--scenario", type=int, choices=(1, 2, 3),
                   help="a scenario of the paper's Table 3")
    p.add_argument("--shift", metavar="up|down|A:B",
                   help="up/down: between the two lowest gears; or A:B (overrides the "
                        "scenario's)")
    p.add_argument("--speed", type=float, metavar="KMH",
                   help="vehicle speed at the start of the shift, km/h")
    p.add_argument("--accel", type=float, metavar="MPS2",
                   help="prescribed vehicle acceleration, m/s^2")
    p.add_argument("--transfer-time", type=float, default=DEFAULT_TRANSFER_TIME,
                   metavar="S", help="torque-transfer window t_tr, s (default 0.2)")
    p.add_argument("--transfer-profile", choices=PROFILES, default="rate-limited",
                   help="Theorem 2's torque transfer, as for check: rate-limited (default) or "
                        "linear (the paper's ramp over t_tr)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a topology, vehicle or motor parameter (n_max in rpm)")
    p.add_argument("--vehicle", metavar="FILE",
                   help="vehicle and motor TOML file (default: the paper's example vehicle)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="write NAME.csv, NAME.png, NAME.svg and NAME.json there")
    p.add_argument("--format", choices=("csv", "json"), default="csv",
                   help="stdout format without --out (default csv)")
    p.add_argument("--method", choices=("theorem", "ocp"), default="theorem",
                   help="the theorems' construction (default) or the optimal-control "
                        "oracle's witness (gearsym[ocp]; docs/certify.md)")
    p.add_argument("--witness", action="store_true",
                   help="write and draw the construction as `check` samples its witness "
                        "(a few hundred samples, each phase boundary twice; the JSON key "
                        "witness of check) instead of every millisecond")
    p.set_defaults(func=cmd_trajectory)

    p = sub.add_parser("cache", help="the folder of derived topology modules",
                       description="Topology files are derived once per content and kept in "
                                   "a cache folder ($GEARSYM_CACHE_DIR, else "
                                   "$XDG_CACHE_HOME/gearsym, else ~/.cache/gearsym). Without "
                                   "an action: print the folder and its size.")
    p.add_argument("action", nargs="?", choices=("clear",), metavar="clear",
                   help="clear: remove every derived module")
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="output format (default: text); JSON goes to stdout alone")
    p.set_defaults(func=cmd_cache)

    p = sub.add_parser("fmu", help="export the driveline as an FMI source FMU",
                       description="Write a source FMU (FMI 3.0, or 2.0 with --fmi 2) of the "
                                   "hybrid stick/slip driveline: the reduced model of every "
                                   "shift from the generated C, lock and unlock as state "
                                   "events, model exchange and co-simulation (docs/fmu.md).",
                       epilog="Example: gearsym fmu dct --out dct.fmu")
    p.add_argument("arch", metavar="ARCH", help=ARCH_HELP)
    p.add_argument("--out", type=Path, required=True, metavar="NAME.fmu",
                   help="the FMU to write (a zip; replaced if it exists)")
    p.add_argument("--fmi", choices=("3", "2"), default="3",
                   help="FMI version (default 3)")
    p.set_defaults(func=cmd_fmu)

    from .envelope_cli import add_commands  # map and sweep (the operating envelope)

    add_commands(sub)
    from .synth_cli import add_commands as add_synth  # synth (transmission synthesis)

    add_synth(sub)
    return parser


def cmd_fmu(args: argparse.Namespace) -> None:
    from .codegen.fmu import build

    print(build(args.arch, args.out, args.fmi))


def cmd_cache(args: argparse.Namespace) -> None:
    from .numeric import loader

    if args.action == "clear":
        removed = loader.clear_cache()
        if args.format == "json":
            _emit_json({"folder": str(loader.cache_dir()), "removed": removed})
            return
        print(f"removed {removed} file{'s' * (removed != 1)} from {loader.cache_dir()}")
        return
    info = loader.cache_info()
    if args.format == "json":
        _emit_json({"folder": str(info.folder), "entries": info.entries,
                    "size_bytes": info.size})
        return
    print(info.folder)
    print(f"{info.entries} derived topology module{'s' * (info.entries != 1)}, "
          f"{info.size / 1024:.1f} KiB")



def _require_matplotlib(command: str) -> None:
    """Figures need matplotlib, an optional dependency (the ``plots`` extra)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise GearsymError(f"`gearsym {command}` draws figures with matplotlib, which is not "
                           "installed; install the plots extra: "
                           "pip install 'gearsym[plots]'.") from None


def cmd_reproduce(args: argparse.Namespace) -> None:
    _require_matplotlib("reproduce")
    from .paper import report
    from .validate import output_folder

    files = report.reproduce(output_folder(args.out))
    print(f"wrote {len(files)} files to {args.out}/; open {args.out / 'index.html'}")


def cmd_trajectory(args: argparse.Namespace) -> None:
    if args.out is not None:
        _require_matplotlib("trajectory --out")
    from .numeric import trajectory
    from .paper.scenarios import TABLE3

    if args.scenario is not None:
        row = TABLE3[args.scenario - 1]
        shift = args.shift or row.direction
        speed = row.speed_kmh if args.speed is None else args.speed
        accel = row.accel if args.accel is None else args.accel
    else:
        if args.shift is None or args.speed is None or args.accel is None:
            raise GearsymError("give --scenario N, or --shift, --speed and --accel.")
        shift, speed, accel = args.shift, args.speed, args.accel
    s = _setup(args, shift, speed, accel, None)
    if args.method == "ocp":
        from .numeric import ocp

        r = ocp.solve(s.shift, s.scenario, s.motor, args.transfer_time, s.vehicle.dTdt_max)
        if not r.found:
            raise GearsymError(f"{args.arch}, shift {s.shift.name}: the optimal-control oracle "
                               f"found no no-jerk shift to draw ({ocp.words(r)}).")
        tr = ocp.witness_trajectory(s.shift, s.scenario, s.motor, r.witness)
    else:
        tr = trajectory.for_setup(s.shift, s.scenario, s.motor, args.transfer_time,
                                  s.vehicle.dTdt_max, transfer_profile=args.transfer_profile)
        if args.witness:  # the same construction, as check's witness samples it
            from .numeric import certify

            tr = certify.to_trajectory(s.shift, s.scenario, s.motor, certify.from_trajectory(
                s.shift, s.scenario, tr), offset=trajectory.PRE)
    name = tr.name
    if args.out is not None:
        from .paper import plots
        from .paper.report import write_csv, write_json
        from .validate import output_folder


        output_folder(args.out)
        written = [write_csv(args.out / f"{name}.csv", tr.columns()),
                   write_json(args.out / f"{name}.json",
                              {**tr.summary(), "parameters": s.parameters()}),
                   *plots.save(plots.trajectory_figure(tr, title=(
                       f"{Path(args.arch).name}, shift {tr.shift}, {speed:g} km/h, "
                       f"{accel:g} m/s^2")), args.out, name)]
        for path in written:
            print(path)
        return
    if args.format == "json":
        _emit_json(jsonable({"summary": tr.summary(), "parameters": s.parameters(),
                             "columns": {k: list(v) for k, v in tr.columns().items()}}))
        return
    import csv

    w = csv.writer(sys.stdout)
    cols = tr.columns()
    w.writerow(cols)
    for row in zip(*cols.values()):
        w.writerow([f"{x:.9g}" if isinstance(x, float) else x for x in row])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gearsym`` console script. Text on stdout and every message have
    their non-printable characters escaped (errors.printable); Ctrl-C ends with one line and
    exit status 130 (no file is left half-written: gearsym.outputs)."""
    from .errors import PrintableStream, printable

    args = build_parser().parse_args(argv)
    stdout = sys.stdout
    sys.stdout = PrintableStream(stdout)
    try:
        if args.command in ("ratios", "coeffs", "equations", "derive"):
            from .budget import symbolic_budget

            with symbolic_budget(f"{args.command} {getattr(args, 'arch', '')}".strip()):
                args.func(args)
        else:
            args.func(args)
    except GearsymError as exc:
        print(f"gearsym: error: {printable(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except KeyboardInterrupt:
        print("gearsym: interrupted; files already written are complete, none is left "
              "half-written.", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug in gearsym, not bad input: no traceback unless asked
        if os.environ.get("GEARSYM_DEBUG"):
            raise
        print(f"gearsym: internal error ({type(exc).__name__}: {printable(exc)}); please "
              "report it, and set GEARSYM_DEBUG=1 to see the traceback.", file=sys.stderr)
        return 1
    finally:
        try:
            sys.stdout.flush()
        except (BrokenPipeError, ValueError):
            pass
        sys.stdout = stdout
    return 0


if __name__ == "__main__":
    sys.exit(main())
