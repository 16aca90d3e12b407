"""Topology files (``../shared/spec/topology-format.md``): read, check, and hold them.

The first link of the chain: TOML text to frozen dataclasses of SymPy expressions. Every
rule of the format page that needs no mechanics is checked here; the rules about degrees of
freedom and mass matrices are checked by :mod:`gearsym.kinematics` and :mod:`gearsym.model`.
"""

from __future__ import annotations

import keyword
import re
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import sympy as sp

from ..builtins import BUILTINS
from ..errors import GearsymError
from ..validate import read_text_file
from .expr import IDENTIFIER, MAX_NAME, exact_number, parse_expression

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TOPOLOGY_NAME = re.compile(rf"[A-Za-z][A-Za-z0-9_-]{{0,{MAX_NAME - 1}}}\Z")
GEAR_NAME = re.compile(rf"[A-Za-z0-9][A-Za-z0-9_]{{0,{MAX_NAME - 1}}}\Z")
MAX_ITEMS = 64  # entries of one table (parameters, shafts, ...): bounds the derivation
MAX_TEETH = 100_000
ELEMENT_KINDS = ("clutch", "brake", "one-way-clutch", "one-way-brake")
HOUSING = None  # the `a` side of every brake

# Names gearsym itself uses in equations and generated code; a parameter may not take them.
RESERVED = frozenset({"X", "Y", "t", "T_m", "T_o", "T_A", "T_B", "w_in", "w_out"})
C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto "
    "if inline int long register restrict return short signed sizeof static struct switch "
    "typedef union unsigned void volatile while".split()
)

_TOP_KEYS = {"name", "title", "final_drive", "parameters", "shafts", "planetary", "mesh",
             "elements", "gears"}


@dataclass(frozen=True)
class Shaft:
    """A rigid shaft: inertia and viscous damping (SymPy expressions), optional role."""

    name: str
    inertia: sp.Expr
    damping: sp.Expr
    role: str | None


@dataclass(frozen=True)
class Planetary:
    """A simple or double-pinion planetary set; ``ratio`` is beta = ring/sun teeth."""

    name: str
    type: str
    sun: str
    ring: str
    carrier: str
    ratio: sp.Expr


@dataclass(frozen=True)
class Mesh:
    """An ideal fixed ratio ``omega_a = ratio * omega_b``."""

    a: str
    b: str
    ratio: sp.Expr
    index: int


@dataclass(frozen=True)
class Element:
    """A shift element joining shaft ``a`` (``None``: the housing) to shaft ``b``."""

    name: str
    kind: str
    a: str | None
    b: str

    @property
    def one_way(self) -> bool:
        return self.kind.startswith("one-way")


@dataclass(frozen=True)
class Topology:
    """One transmission, as its topology file describes it."""

    name: str
    title: str
    source: str
    final_drive: sp.Expr
    parameters: dict[str, sp.Rational]
    symbols: dict[str, sp.Symbol]
    shafts: tuple[Shaft, ...]
    planetary: tuple[Planetary, ...]
    meshes: tuple[Mesh, ...]
    elements: tuple[Element, ...]
    gears: tuple[tuple[str, tuple[str, ...]], ...]

    def shaft(self, name: str) -> Shaft:
        return next(s for s in self.shafts if s.name == name)

    def element(self, name: str) -> Element:
        return next(e for e in self.elements if e.name == name)

    def gear(self, name: str) -> tuple[str, ...]:
        for gear, engaged in self.gears:
            if gear == name:
                return engaged
        known = ", ".join(g for g, _ in self.gears)
        raise GearsymError(f"{self.source}: no gear '{name}' (gears: {known}).")

    @property
    def input(self) -> Shaft:
        return next(s for s in self.shafts if s.role == "input")

    @property
    def output(self) -> Shaft:
        return next(s for s in self.shafts if s.role == "output")

    def defaults(self) -> dict[sp.Symbol, sp.Rational]:
        """Parameter symbols mapped to their default values (exact)."""
        return {self.symbols[k]: v for k, v in self.parameters.items()}


def _fail(source: str, key: str, value: object, why: str) -> GearsymError:
    shown = "" if value is None else f" = {value!r}"
    return GearsymError(f"{source}: key '{key}'{shown}: {why}")


def _check_keys(source: str, key: str, table: object, allowed: set[str]) -> dict:
    if not isinstance(table, dict):
        raise _fail(source, key, table, "expected a table.")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise _fail(source, f"{key}.{unknown[0]}" if key else unknown[0], table[unknown[0]],
                    f"unknown key; allowed here: {', '.join(sorted(allowed))}.")
    return table


def _table(source: str, key: str, value: object) -> dict:
    if not isinstance(value, dict):
        raise _fail(source, key, value, "expected a table.")
    return value


def _identifier(source: str, key: str, name: object, what: str) -> str:
    if not isinstance(name, str) or not IDENTIFIER.match(name):
        raise _fail(source, key, name, f"{what} must be an identifier ([A-Za-z][A-Za-z0-9_]*, "
                    f"at most {MAX_NAME} characters).")
    if keyword.iskeyword(name) or keyword.issoftkeyword(name) or name in C_KEYWORDS:
        raise _fail(source, key, name, f"{what} may not be a Python or C keyword.")
    return name


def _text(source: str, key: str, value: object) -> str:
    if not isinstance(value, str):
        raise _fail(source, key, value, "expected a string.")
    return value


def resolve(arch: str) -> tuple[str, str]:
    """Find a topology: a built-in name or a path. Returns (text, source label)."""
    if arch in BUILTINS:
        ref = resources.files("gearsym") / "builtin" / f"{arch}.toml"
        return ref.read_text(encoding="utf-8"), f"built-in '{arch}'"
    path = Path(arch)
    if not path.exists():
        raise GearsymError(
            f"'{arch}' is neither a built-in architecture ({', '.join(BUILTINS)}) "
            "nor a topology file that exists."
        )
    return read_text_file(path, "topology file"), str(path)


def load(arch: str) -> Topology:
    """Read and check a topology file (built-in name or path); see :func:`parse`."""
    text, source = resolve(arch)
    return parse(text, source)


def parse(text: str, source: str = "<topology>") -> Topology:
    """Parse topology-file text, checking every rule that needs no mechanics."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        # tomllib names only the position; show the line, which names the key as written.
        at, lines = re.search(r"at line (\d+)", str(exc)), text.split("\n")
        shown = f": {lines[int(at[1]) - 1].strip()!r}" if at and int(at[1]) <= len(lines) else ""
        raise GearsymError(f"{source}: not valid TOML ({exc}){shown}.") from None
    except (ValueError, RecursionError) as exc:  # an integer over Python's digit limit
        why = "arrays or tables nested too deep" if isinstance(exc, RecursionError) else exc
        raise GearsymError(f"{source}: not valid TOML ({why}).") from None
    _check_keys(source, "", data, _TOP_KEYS)
    for key, value in data.items():
        if isinstance(value, (dict, list)) and len(value) > MAX_ITEMS:
            raise _fail(source, key, None, f"more than {MAX_ITEMS} entries.")

    for required in ("name", "shafts", "elements", "gears"):
        if required not in data:
            raise _fail(source, required, None, "is required.")
    name = data["name"]
    if not isinstance(name, str) or not TOPOLOGY_NAME.match(name):
        raise _fail(source, "name", name, "must match [A-Za-z][A-Za-z0-9_-]*.")
    title = _text(source, "title", data.get("title", ""))

    taken: dict[str, str] = {}

    def claim(key: str, ident: str, what: str) -> None:
        if ident in taken:
            raise _fail(source, key, ident, f"the name is already used by {taken[ident]}.")
        taken[ident] = f"{what} '{ident}'"

    # parameters
    params_raw = _table(source, "parameters", data.get("parameters", {}))
    parameters: dict[str, sp.Rational] = {}
    symbols: dict[str, sp.Symbol] = {}
    declared_elements = data["elements"] if isinstance(data["elements"], dict) else {}
    for pname, pvalue in params_raw.items():
        key = f"parameters.{pname}"
        _identifier(source, key, pname, "a parameter name")
        if pname in RESERVED or pname.startswith("T_") and pname[2:] in declared_elements:
            raise _fail(source, key, pname, "this name is reserved for gearsym's own variables.")
        if isinstance(pvalue, bool) or not isinstance(pvalue, (int, float)):
            raise _fail(source, key, pvalue, "a parameter default must be a number.")
        if pvalue != pvalue or pvalue in (float("inf"), float("-inf")):
            raise _fail(source, key, pvalue, "a parameter default must be finite.")
        claim(key, pname, "parameter")
        parameters[pname] = exact_number(pvalue, f"{source}: key '{key}'")
        symbols[pname] = sp.Symbol(pname, real=True)

    def expression(key: str, value: object) -> sp.Expr:
        try:
            return parse_expression(value, symbols, f"{source}: key '{key}'")
        except TypeError:  # SymPy refuses inf and nan: a TOML inf/nan, or a literal like 1e999
            raise _fail(source, key, value, "a number in it is not finite.") from None

    def at_defaults(e: sp.Expr) -> sp.Expr:
        return e.xreplace({symbols[k]: v for k, v in parameters.items()})

    final_drive = expression("final_drive", data.get("final_drive", 1))
    value = at_defaults(final_drive)
    if not (value.is_extended_real and value.is_finite and value > 0):  # zoo: a pole there
        raise _fail(source, "final_drive", data.get("final_drive"),
                    "must be positive at the parameter defaults.")

    # shafts
    shafts_raw = _table(source, "shafts", data["shafts"])
    shafts: list[Shaft] = []
    for sname, spec in shafts_raw.items():
        key = f"shafts.{sname}"
        _identifier(source, key, sname, "a shaft name")
        claim(key, sname, "shaft")
        _check_keys(source, key, spec, {"inertia", "damping", "role"})
        inertia = expression(f"{key}.inertia", spec.get("inertia", 0))
        damping = expression(f"{key}.damping", spec.get("damping", 0))
        for what, e in (("inertia", inertia), ("damping", damping)):
            value = at_defaults(e)
            if not (value.is_real and value >= 0):
                raise _fail(source, f"{key}.{what}", spec.get(what),
                            f"{what} must not be negative (it is {value} at the defaults).")
        role = spec.get("role")
        if role not in (None, "input", "output"):
            raise _fail(source, f"{key}.role", role, "role must be 'input' or 'output'.")
        shafts.append(Shaft(sname, inertia, damping, role))
    for role in ("input", "output"):
        having = [s.name for s in shafts if s.role == role]
        if len(having) != 1:
            raise _fail(source, "shafts", None,
                        f"exactly one shaft must have role = '{role}' (found "
                        f"{len(having)}: {', '.join(having) or 'none'}).")
    shaft_names = {s.name for s in shafts}

    def shaft_ref(key: str, value: object) -> str:
        if not isinstance(value, str) or value not in shaft_names:
            raise _fail(source, key, value,
                        f"names no declared shaft (shafts: {', '.join(sorted(shaft_names))}).")
        return value

    # planetary sets
    planetary: list[Planetary] = []
    plan_raw = data.get("planetary", [])
    if not isinstance(plan_raw, list):
        raise _fail(source, "planetary", None, "must be an array of tables ([[planetary]]).")
    for i, spec in enumerate(plan_raw):
        key = f"planetary[{i}]"
        _check_keys(source, key, spec, {"name", "type", "sun", "ring", "carrier", "ratio",
                                        "teeth"})
        pname = spec.get("name", f"P{i + 1}")
        _identifier(source, f"{key}.name", pname, "a planetary set name")
        claim(f"{key}.name", pname, "planetary set")
        key = f"planetary.{pname}"
        ptype = spec.get("type", "simple")
        if ptype not in ("simple", "double-pinion"):
            raise _fail(source, f"{key}.type", ptype, "type must be 'simple' or 'double-pinion'.")
        members = {}
        for member in ("sun", "ring", "carrier"):
            if member not in spec:
                raise _fail(source, f"{key}.{member}", None, "is required.")
            members[member] = shaft_ref(f"{key}.{member}", spec[member])
        if len(set(members.values())) != 3:
            raise _fail(source, key, None, "sun, ring and carrier must be three different "
                        f"shafts (got {members['sun']}, {members['ring']}, {members['carrier']}).")
        if ("ratio" in spec) == ("teeth" in spec):
            raise _fail(source, key, None, "give exactly one of 'ratio' and 'teeth'.")
        if "teeth" in spec:
            teeth = _check_keys(source, f"{key}.teeth", spec["teeth"], {"sun", "ring"})
            counts = {}
            for member in ("sun", "ring"):
                n = teeth.get(member)
                if isinstance(n, bool) or not isinstance(n, int) or not 0 < n <= MAX_TEETH:
                    raise _fail(source, f"{key}.teeth.{member}", n,
                                f"a tooth count must be a positive integer up to {MAX_TEETH}.")
                counts[member] = n
            ratio = sp.Rational(counts["ring"], counts["sun"])
        else:
            ratio = expression(f"{key}.ratio", spec["ratio"])
            value = at_defaults(ratio)
            if not (value.is_real and value > 0):
                raise _fail(source, f"{key}.ratio", spec["ratio"],
                            f"the ring/sun tooth ratio must be positive (it is {value}).")
        if ptype == "double-pinion" and at_defaults(ratio) == 1:
            raise _fail(source, f"{key}.ratio", spec.get("ratio", spec.get("teeth")),
                        "a double-pinion set with ring/sun ratio 1 has no carrier coupling.")
        planetary.append(Planetary(pname, ptype, members["sun"], members["ring"],
                                   members["carrier"], ratio))

    # meshes
    meshes: list[Mesh] = []
    mesh_raw = data.get("mesh", [])
    if not isinstance(mesh_raw, list):
        raise _fail(source, "mesh", None, "must be an array of tables ([[mesh]]).")
    for i, spec in enumerate(mesh_raw):
        key = f"mesh[{i}]"
        _check_keys(source, key, spec, {"a", "b", "ratio"})
        for side in ("a", "b", "ratio"):
            if side not in spec:
                raise _fail(source, f"{key}.{side}", None, "is required.")
        a, b = shaft_ref(f"{key}.a", spec["a"]), shaft_ref(f"{key}.b", spec["b"])
        if a == b:
            raise _fail(source, key, a, "a mesh must join two different shafts.")
        ratio = expression(f"{key}.ratio", spec["ratio"])
        value = at_defaults(ratio)
        if value == 0 or not value.is_finite:
            raise _fail(source, f"{key}.ratio", spec["ratio"],
                        f"a mesh ratio must not be zero or infinite (it is {value} at the "
                        "defaults).")
        meshes.append(Mesh(a, b, ratio, i))

    # elements
    elements_raw = _table(source, "elements", data["elements"])
    elements: list[Element] = []
    for ename, spec in elements_raw.items():
        key = f"elements.{ename}"
        _identifier(source, key, ename, "an element name")
        claim(key, ename, "element")
        if not isinstance(spec, dict):
            raise _fail(source, key, spec, "expected a table.")
        kind = spec.get("kind")
        if kind not in ELEMENT_KINDS:
            raise _fail(source, f"{key}.kind", kind,
                        f"kind must be one of {', '.join(ELEMENT_KINDS)}.")
        if kind.endswith("clutch"):
            _check_keys(source, key, spec, {"kind", "a", "b"})
            for side in ("a", "b"):
                if side not in spec:
                    raise _fail(source, f"{key}.{side}", None, f"a {kind} needs shafts a and b.")
            a, b = shaft_ref(f"{key}.a", spec["a"]), shaft_ref(f"{key}.b", spec["b"])
            if a == b:
                raise _fail(source, key, a, "a clutch must join two different shafts.")
        else:
            _check_keys(source, key, spec, {"kind", "shaft"})
            if "shaft" not in spec:
                raise _fail(source, f"{key}.shaft", None, f"a {kind} needs a shaft.")
            a, b = HOUSING, shaft_ref(f"{key}.shaft", spec["shaft"])
        elements.append(Element(ename, kind, a, b))
    element_names = {e.name for e in elements}

    # gears
    gears_raw = data["gears"]
    if not isinstance(gears_raw, dict) or not gears_raw:
        raise _fail(source, "gears", gears_raw, "expected a table of at least one gear.")
    gears: list[tuple[str, tuple[str, ...]]] = []
    for gname, engaged in gears_raw.items():
        key = f"gears.{gname}"
        if not GEAR_NAME.match(gname):
            raise _fail(source, key, gname, "a gear name must match [A-Za-z0-9][A-Za-z0-9_]*.")
        if not isinstance(engaged, list) or not all(isinstance(e, str) for e in engaged):
            raise _fail(source, key, engaged, "expected a list of element names.")
        for e in engaged:
            if e not in element_names:
                raise _fail(source, key, engaged,
                            f"'{e}' is not a declared element (elements: "
                            f"{', '.join(sorted(element_names))}).")
        if len(set(engaged)) != len(engaged):
            raise _fail(source, key, engaged, "an element is listed twice.")
        gears.append((gname, tuple(engaged)))

    return Topology(name, title, source, final_drive, parameters, symbols, tuple(shafts),
                    tuple(planetary), tuple(meshes), tuple(elements), tuple(gears))
