"""``gearsym fmu``: the derived driveline as an FMI 3.0 or 2.0 source FMU.

The FMU is the hybrid stick/slip driveline of the forward simulation
(:mod:`gearsym.numeric.simulate`): the reduced two-degree-of-freedom C-form of the active
shift (``I_in w_in' = C1 X + C2 Y + C3 T_A + C4 T_B``, ``I_out w_out' = C5 X + C6 Y + C7 T_A +
C8 T_B``, the constants from the generated C of the topology), the compliant wheel side of
Eq:gen2-3 and the road load of Eq:forces (generated ``gearsym_vehicle.c``). Every equation comes
from SymPy through the generated C; the FMI glue and the stick/slip event machine are rendered
from the templates ``fmu_*.j2`` (docs/fmu.md describes the variables).

The archive is deterministic: its members in a fixed order with a fixed timestamp and mode,
and the instantiation token a digest of the content, so the same input gives the same bytes.
"""

from __future__ import annotations

import hashlib
import io
import zipfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

import sympy as sp

from .. import __version__
from ..errors import GearsymError, printable
from ..numeric.vehicle import load_vehicle
from ..symbolic.model import analyze
from ..symbolic.topology import HOUSING, Topology
from .render import CPrinter, c_text, environment, header_comment, module_name, render_c

FMI_VERSIONS = ("3", "2")
#: The shared generated C the FMU compiles with, as ``generated/c`` ships it (the same for
#: every architecture: the vehicle's road load, and the runtime and C-form that the
#: architecture's code calls: its constants are checked by ``gearsym_constants_valid``).
SHARED_C = ("gearsym_vehicle.h", "gearsym_vehicle.c", "gearsym_runtime.h", "gearsym_runtime.c",
            "gearsym_cform.h", "gearsym_cform.c")
ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # the earliest a zip can say: the archive has no date
#: Unit name (FMI) -> SI base-unit exponents (kg, m, s, rad).
UNITS = {
    "rad/s": {"s": -1, "rad": 1},
    "rad/s2": {"s": -2, "rad": 1},
    "rad": {"rad": 1},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "kg": {"kg": 1},
    "m": {"m": 1},
    "m2": {"m": 2},
    "kg/m3": {"kg": 1, "m": -3},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "W": {"kg": 1, "m": 2, "s": -3},
    "s": {"s": 1},
}
#: Vehicle and motor parameters: FMU name, vehicle-file key, unit, description.
VEHICLE_PARAMETERS = (
    ("vehicle.m", "m", "kg", "vehicle mass"),
    ("vehicle.r_w", "r_w", "m", "wheel radius"),
    ("vehicle.A_f", "A_f", "m2", "frontal area"),
    ("vehicle.C_d", "C_d", "", "aerodynamic drag coefficient"),
    ("vehicle.C_r", "C_r", "", "rolling-resistance coefficient"),
    ("vehicle.rho", "rho", "kg/m3", "air density"),
    ("vehicle.g", "g", "m/s2", "gravity"),
    ("driveline.k", "k", "N.m/rad", "driveline (half-shaft) stiffness between the final drive "
     "and the wheels"),
    ("driveline.d", "d", "N.m.s/rad", "driveline (half-shaft) damping"),
    ("motor.P_max", "P_max", "W", "motor power limit: the applied torque is at most P_max/w "
     "above the corner speed"),
    ("motor.T_max", "T_max", "N.m", "motor torque limit: the command is clipped to "
     "[-T_max, min(T_max, P_max/w)]"),
)


@dataclass
class Variable:
    """One model variable of the FMU."""

    name: str
    vr: int
    type: str  # Float64, Int32, Boolean
    causality: str
    variability: str
    description: str
    unit: str = ""
    start: str | None = None
    initial: str | None = None
    derivative: int | None = None
    extra: dict = field(default_factory=dict)

    @property
    def name_attr(self) -> str:
        return quoteattr(self.name)

    @property
    def description_attr(self) -> str:
        return quoteattr(printable(self.description))


def _unit_of(top: Topology, name: str) -> str:
    """The unit of a topology parameter from where the file uses it (one use, one unit)."""
    sym = top.symbols[name]
    units = set()
    for sh in top.shafts:
        if sym in getattr(sh.inertia, "free_symbols", ()):
            units.add("kg.m2" if sh.inertia == sym else "")
        if sym in getattr(sh.damping, "free_symbols", ()):
            units.add("N.m.s/rad" if sh.damping == sym else "")
    for ps in top.planetary:
        for _, inertia, _gain in ps.pinions:
            if sym in getattr(inertia, "free_symbols", ()):
                units.add("kg.m2" if inertia == sym else "")
        if sym in getattr(ps.ratio, "free_symbols", ()):
            units.add("")
    for me in top.meshes:
        if sym in getattr(me.ratio, "free_symbols", ()):
            units.add("")
    if sym in getattr(top.final_drive, "free_symbols", ()):
        units.add("")
    return units.pop() if len(units) == 1 else ""


def _fmt(x: float) -> str:
    return repr(float(x))


@dataclass
class FmuModel:
    """What the templates need: the variables and the topology's tables."""

    top: Topology
    module: str
    variables: list[Variable]
    vr: dict[str, int]
    context: dict


def _check_names(top: Topology, names: list[str]) -> None:
    seen: dict[str, int] = {}
    for n in names:
        seen[n] = seen.get(n, 0) + 1
    clash = sorted(n for n, c in seen.items() if c > 1)
    if clash:
        raise GearsymError(
            f"{top.source}: the FMU cannot represent this topology: its names give two FMU "
            f"variables the same name ({', '.join(clash)}). The FMU names a shaft's speed "
            "SHAFT.w, an element's torque, slip and capacity ELEMENT.T, ELEMENT.slip, "
            "ELEMENT.capacity, and keeps the names time, shift, motor.*, vehicle.*, "
            "driveline.*, road.* and wheel.* for itself: rename the parameter, shaft or "
            "element.")


def model(top: Topology) -> FmuModel:
    """The FMU's variables for topology ``top`` (exit 2 for one the FMU cannot represent)."""
    an = analyze(top)
    shifts = list(an.shifts.values())
    if not shifts:
        raise GearsymError(
            f"{top.source}: the FMU cannot represent this topology: it has no single-"
            "transition shift (two gears that differ by one element off and one on), and the "
            "FMU's dynamics are the reduced models of such shifts. Add a gear, or a second "
            "gear that one element swap reaches.")
    elements = [e.name for e in top.elements]
    shafts = [s.name for s in top.shafts]
    veh = load_vehicle(None)
    inp, out = top.input.name, top.output.name
    vars_: list[Variable] = []

    def add(name, typ, causality, variability, description, **kw):
        v = Variable(name, len(vars_), typ, causality, variability, description, **kw)
        vars_.append(v)
        return v

    add("time", "Float64", "independent", "continuous", "simulation time", unit="s")
    for n, value in top.parameters.items():
        add(n, "Float64", "parameter", "tunable",
            f"topology parameter {n}: " + _use(top, n), unit=_unit_of(top, n),
            start=_fmt(value), initial="exact")
    for name, key, unit, text in VEHICLE_PARAMETERS:
        add(name, "Float64", "parameter", "tunable",
            f"{text} (vehicle-file key {key}; default: the paper's example vehicle)",
            unit=unit, start=_fmt(getattr(veh, key)), initial="exact")
    add("motor.T_command", "Float64", "input", "continuous",
        f"motor torque command on shaft {inp}, clipped to the motor limit (motor.T)",
        unit="N.m", start="0.0")
    for e in top.elements:
        kind = e.kind
        add(f"{e.name}.capacity", "Float64", "input", "continuous",
            f"commanded torque capacity of {kind} {e.name} (>= 0; a negative value counts as "
            "0" + ("; a one-way element ignores it: it carries any torque in its locking "
                   "direction" if kind.startswith("one-way") else "") + ")",
            unit="N.m", start="0.0")
    add("road.alpha", "Float64", "input", "continuous",
        "road slope (positive uphill), in the road load of Eq:forces", unit="rad",
        start=_fmt(veh.alpha))
    states = [
        (f"{inp}.w", "rad/s", f"speed of the input shaft {inp} (motor side); a state"),
        (f"{out}.w", "rad/s", f"speed of the output shaft {out}; a state"),
        ("driveline.twist", "rad", "twist of the compliant driveline, theta_out/F - "
         "theta_wheel; a state"),
        ("wheel.w", "rad/s", "wheel speed; a state"),
    ]
    state_vars = []
    for name, unit, text in states:
        state_vars.append(add(name, "Float64", "local", "continuous", text, unit=unit,
                              start="0.0", initial="exact"))
    for sv, (name, unit, _text) in zip(state_vars, states):
        du = {"rad/s": "rad/s2", "rad": "rad/s"}[unit]
        add(f"der({name})", "Float64", "local", "continuous",
            f"time derivative of {name}", unit=du, derivative=sv.vr)
    others = [s for s in shafts if s not in (inp, out)]
    for s in others:
        add(f"{s}.w", "Float64", "output", "continuous",
            f"speed of shaft {s} (kinematics of the active shift)", unit="rad/s")
    for e in elements:
        add(f"{e}.T", "Float64", "output", "continuous",
            f"torque of element {e} (acting -T on its side a, +T on b); the active shift's two "
            "elements only: an element locked through the shift carries a reaction the reduced "
            "model eliminates (reported 0)", unit="N.m")
    for e in top.elements:
        a = "housing" if e.a is HOUSING else e.a
        b = "housing" if e.b is HOUSING else e.b
        add(f"{e.name}.slip", "Float64", "output", "continuous",
            f"slip of element {e.name}, speed of {a} minus speed of {b}", unit="rad/s")
    add("motor.T", "Float64", "output", "continuous",
        "motor torque applied: the command clipped to [-T_max, min(T_max, P_max/w)]",
        unit="N.m")
    add("driveline.T", "Float64", "output", "continuous",
        "driveline torque at the wheel, k twist + d twist'", unit="N.m")
    add("road.T", "Float64", "output", "continuous",
        "road-load torque on the wheel (Eq:forces)", unit="N.m")
    add("vehicle.v", "Float64", "output", "continuous", "vehicle speed", unit="m/s")
    add("vehicle.a", "Float64", "output", "continuous", "vehicle acceleration", unit="m/s2")
    add("vehicle.jerk", "Float64", "output", "continuous",
        "vehicle jerk, exact from the state derivatives", unit="m/s3")
    for i, (which, what) in enumerate((("A", "1"), ("A", "2"), ("B", "1"), ("B", "2"))):
        add(f"event.{which}{what}", "Float64", "local", "continuous",
            f"event indicator {i + 1}: the {'off-going' if which == 'A' else 'on-coming'} "
            "element of the active shift leaves its mode when it crosses zero (its slip while "
            "slipping, its capacity margin or one-way reaction while locked)")
    listing = ", ".join(f"{i + 1} = {sm.name} ({sm.element_a} off, {sm.element_b} on)"
                        for i, sm in enumerate(shifts))
    add("shift", "Int32", "input", "discrete",
        f"the active shift, whose reduced model the FMU integrates: {listing}. Change it in "
        "gear, when the new shift's off-going element is the locked one", start="1",
        extra={"min": "1", "max": str(len(shifts))})
    for e in elements:
        add(f"{e}.locked", "Boolean", "output", "discrete",
            f"element {e} is locked (no slip)")
    names = [v.name for v in vars_]
    _check_names(top, names)
    vr = {v.name: v.vr for v in vars_}
    printer = CPrinter("p", tuple(top.parameters))
    index = {e: i for i, e in enumerate(elements)}
    shift_rows = []
    for sm in shifts:
        speeds = []
        for s in others:
            ci, co = sm.speed[s]
            speeds.append((s, printer.doprint(sp.sympify(ci)), printer.doprint(sp.sympify(co))))
        slips = []
        for e in top.elements:
            def sp_of(x, k, sm=sm):
                return "0.0" if x is HOUSING else printer.doprint(sp.sympify(sm.speed[x][k]))
            slips.append((sp_of(e.a, 0), sp_of(e.a, 1), sp_of(e.b, 0), sp_of(e.b, 1)))
        common = [index[e] for e in sm.common]
        shift_rows.append({"name": c_text(sm.name), "a": index[sm.element_a],
                           "b": index[sm.element_b], "speeds": speeds, "slips": slips,
                           "common": common})
    ctx = {
        "module": module_name(top.name), "name": top.name, "title": top.title,
        "n_real": sum(v.type == "Float64" for v in vars_),
        "vr": {k: v for k, v in vr.items()},
        "vr_params": [(vr[n], n) for n in top.parameters],
        "vr_vehicle": {key: vr[name] for name, key, _, _ in VEHICLE_PARAMETERS},
        "vr_cap0": vr[f"{elements[0]}.capacity"],
        "vr_T0": vr[f"{elements[0]}.T"], "vr_slip0": vr[f"{elements[0]}.slip"],
        "vr_shaft": [vr[f"{s}.w"] for s in others],
        "vr_x0": vr[f"{inp}.w"], "vr_dx0": vr[f"der({inp}.w)"],
        "vr_z0": vr["event.A1"], "vr_shift": vr["shift"],
        "vr_locked0": vr[f"{elements[0]}.locked"],
        "n_elements": len(elements), "n_shifts": len(shifts), "shifts": shift_rows,
        "one_way": [int(e.kind.startswith("one-way")) for e in top.elements],
        "elements": elements, "n_shafts_out": len(others),
    }
    return FmuModel(top, module_name(top.name), vars_, vr, ctx)


def _use(top: Topology, name: str) -> str:
    from .render import parameter_units

    return parameter_units(top)[name]


def _xml_env():
    env = environment().overlay()  # the shared environment keeps its filters
    # text from a topology file: no character XML 1.0 cannot hold (printable escapes them)
    env.filters = {**env.filters, "xml": lambda s: escape(printable(s), {'"': "&quot;"})}
    return env


def source_files(top: Topology, fmi: str = "3") -> dict[str, str]:
    """The FMU's files by path inside the archive (``modelDescription.xml``, ``sources/``)."""
    if fmi not in FMI_VERSIONS:
        raise GearsymError(f"--fmi {fmi}: use 3 or 2.")
    fm = model(top)
    mod = fm.module
    command = f"`gearsym fmu {Path(top.source).name} --out NAME.fmu`"
    h, c = render_c(top, command)
    shared = resources.files("gearsym.generated.c")
    env = _xml_env()
    what = f"topology '{top.name}'"
    sources = {
        f"{mod}.h": h, f"{mod}.c": c,
        **{n: shared.joinpath(n).read_text(encoding="utf-8") for n in SHARED_C},
    }
    for tpl, out in (("fmu_model.h.j2", "gearsym_fmu_model.h"),
                     ("fmu_model.c.j2", "gearsym_fmu_model.c"),
                     (f"fmu_fmi{fmi}.c.j2", f"gearsym_fmu_fmi{fmi}.c")):
        sources[out] = env.get_template(tpl).render(
            header=header_comment(tpl, what, command, "//"), variables=fm.variables, **fm.context)
    c_files = sorted(n for n in sources if n.endswith(".c"))
    body = "".join(f"{k}\n{v}" for k, v in sorted(sources.items()))
    files = {f"sources/{k}": v for k, v in sources.items()}
    ctx = {"variables": fm.variables, "units": UNITS, "module": mod, "version": __version__,
           "title": top.title, "name": top.name, "c_files": c_files,
           "outputs": [v for v in fm.variables if v.causality == "output"],
           "derivatives": [v for v in fm.variables if v.derivative is not None],
           "indicators": [v for v in fm.variables if v.name.startswith("event.")],
           "states": [v for v in fm.variables if v.initial == "exact"
                      and v.causality == "local"],
           "index": {v.vr: i + 1 for i, v in enumerate(fm.variables)},
           "initial_unknowns": sorted(
               [v for v in fm.variables if v.causality == "output" or v.derivative is not None],
               key=lambda v: v.vr)}
    md_tpl = f"fmu_md{fmi}.xml.j2"
    token_seed = env.get_template(md_tpl).render(token="", **ctx) + body
    digest = hashlib.sha256(token_seed.encode()).hexdigest()
    token = ("{" + f"{digest[:8]}-{digest[8:12]}-{digest[12:16]}-{digest[16:20]}-"
             f"{digest[20:32]}" + "}")
    files["modelDescription.xml"] = env.get_template(md_tpl).render(token=token, **ctx)
    sources_h = env.get_template("fmu_token.h.j2").render(token=token)
    files["sources/gearsym_fmu_token.h"] = sources_h
    if fmi == "3":
        files["sources/buildDescription.xml"] = env.get_template(
            "fmu_build3.xml.j2").render(**ctx)
    return files


def archive(files: dict[str, str]) -> bytes:
    """The zip of ``files``: sorted members, fixed timestamp and mode, deflated."""
    buf = io.BytesIO()
    order = sorted(files, key=lambda n: (n != "modelDescription.xml", n))
    with zipfile.ZipFile(buf, "w") as z:
        for name in order:
            info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            z.writestr(info, files[name].encode("utf-8"))
    return buf.getvalue()


def build(arch: str, out: Path, fmi: str = "3") -> Path:
    """Write the source FMU of ``arch`` (a built-in name or a topology file) to ``out``."""
    from ..outputs import new_file
    from ..symbolic.topology import load

    if out.suffix != ".fmu":
        raise GearsymError(f"--out {out}: an FMU's file name ends in .fmu.")
    top = load(arch)
    data = archive(source_files(top, fmi))
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise GearsymError(f"--out {out}: the folder {folder} does not exist.")
    with new_file(folder, out.name, binary=True) as (f, _):
        f.write(data)
    return out
