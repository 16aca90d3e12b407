"""Topology files (docs/topology-format.md): read, check, and hold them.

The first link of the chain: TOML text to frozen dataclasses of SymPy expressions. Every
rule of the format page that needs no mechanics is checked here, one small function per
section of the file; the rules about degrees of freedom and mass matrices are checked by
:mod:`gearsym.symbolic.kinematics` and :mod:`gearsym.symbolic.model`.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import sympy as sp

from ..builtins import BUILTINS
from ..errors import GearsymError, did_you_mean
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
#: Topology names whose files or C header guards (GEARSYM_<NAME>_H) would be the runtime's,
#: compared after ``-`` -> ``_`` and in lower case; so is any name that starts with gearsym_.
RESERVED_NAMES = frozenset({"runtime", "cform", "vehicle", "boundary"})
HOUSING_NAME = "housing"  # the reserved shaft name of the transmission case (speed 0)
HOUSING = None  # how a parsed topology holds the housing: a brake's `a`, any side or member

TOP_KEYS = {"name", "title", "final_drive", "parameters", "shafts", "planetary", "mesh",
             "elements", "gears"}


class Parameter(sp.Symbol):
    """A topology parameter: a real SymPy symbol that never equals gearsym's own symbols.

    SymPy identifies symbols by name and assumptions, so a parameter called ``X``, ``t`` or
    ``T_m`` would otherwise be the same object as the C-form's variable of that name. A
    distinct class keeps them apart without renaming (printers treat it as a Symbol, and it
    sorts as one, so printed forms are the same as with plain symbols).
    """

    @classmethod
    def class_key(cls):  # noqa: D102
        return sp.Symbol.class_key()


@dataclass(frozen=True)
class Shaft:
    """A rigid shaft: inertia and viscous damping (SymPy expressions), optional role."""

    name: str
    inertia: sp.Expr
    damping: sp.Expr
    role: str | None


@dataclass(frozen=True)
class Planetary:
    """A simple or double-pinion planetary set; ``ratio`` is beta = ring/sun teeth.

    A member on the housing is ``None`` (:data:`HOUSING`).
    """

    name: str
    type: str
    sun: str | None
    ring: str | None
    carrier: str | None
    ratio: sp.Expr
    #: The spinning planets: ``(label, inertia, gain)`` per kind of pinion, ``inertia`` the
    #: sum over that kind's pinions (count x each) about their own axes and ``gain`` their
    #: spin ``omega_p = omega_c + gain (omega_s - omega_c)``. Empty: massless planets.
    pinions: tuple[tuple[str, sp.Expr, sp.Expr], ...] = ()


@dataclass(frozen=True)
class Mesh:
    """An ideal fixed ratio ``omega_a = ratio * omega_b`` (a side ``None``: the housing)."""

    a: str | None
    b: str | None
    ratio: sp.Expr
    index: int


@dataclass(frozen=True)
class Element:
    """A shift element joining shaft ``a`` to shaft ``b`` (``None``: the housing).

    A brake's ``a`` is the housing; a clutch with one side on the housing keeps the side the
    file gave it, so its torque and slip keep the file's sign.
    """

    name: str
    kind: str
    a: str | None
    b: str | None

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
        raise GearsymError(f"{self.source}: no gear '{name}'"
                           f"{did_you_mean(name, [g for g, _ in self.gears])} (gears: {known}).")

    @property
    def input(self) -> Shaft:
        return next(s for s in self.shafts if s.role == "input")

    @property
    def output(self) -> Shaft:
        return next(s for s in self.shafts if s.role == "output")

    def defaults(self) -> dict[sp.Symbol, sp.Rational]:
        """Parameter symbols mapped to their default values (exact)."""
        return {self.symbols[k]: v for k, v in self.parameters.items()}


def shaft_label(name: str | None) -> str:
    """A shaft's name as a file writes it (the housing: ``housing``)."""
    return HOUSING_NAME if name is HOUSING else name


# ---------------------------------------------------------------- small checks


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


def _array(source: str, key: str, value: object) -> list:
    if not isinstance(value, list):
        raise _fail(source, key, None, f"must be an array of tables ([[{key}]]).")
    return value


def _identifier(source: str, key: str, name: object, what: str) -> str:
    """Any identifier is a valid name, keywords of Python or C included (format v2)."""
    if not isinstance(name, str) or not IDENTIFIER.match(name):
        raise _fail(source, key, name, f"{what} must be an identifier ([A-Za-z][A-Za-z0-9_]*, "
                    f"at most {MAX_NAME} characters).")
    return name


def _text(source: str, key: str, value: object) -> str:
    if not isinstance(value, str):
        raise _fail(source, key, value, "expected a string.")
    return value


def _claim(source: str, taken: dict[str, str], key: str, ident: str, what: str) -> None:
    """Names are unique across parameters, shafts, planetary sets and elements."""
    if ident in taken:
        raise _fail(source, key, ident, f"the name is already used by {taken[ident]}.")
    taken[ident] = f"{what} '{ident}'"


def _reserved() -> dict[str, str]:
    return {HOUSING_NAME: "the housing (reserved: the transmission case, speed 0, never "
                          "declared under [shafts])"}


@dataclass(frozen=True)
class _Scope:
    """What the expression and reference checks of one file need."""

    source: str
    parameters: Mapping[str, sp.Rational]
    symbols: Mapping[str, sp.Symbol]
    shafts: frozenset[str] = frozenset()


def _expression(scope: _Scope, key: str, value: object) -> sp.Expr:
    try:
        return parse_expression(value, scope.symbols, f"{scope.source}: key '{key}'")
    except TypeError:  # SymPy refuses inf and nan: a TOML inf/nan, or a literal like 1e999
        raise _fail(scope.source, key, value, "a number in it is not finite.") from None


def _at_defaults(scope: _Scope, e: sp.Expr) -> sp.Expr:
    return e.xreplace({scope.symbols[k]: v for k, v in scope.parameters.items()})


def _shaft_ref(scope: _Scope, key: str, value: object, housing: bool = True) -> str | None:
    """A declared shaft, or (where ``housing``) the reserved ``housing``: :data:`HOUSING`."""
    if housing and value == HOUSING_NAME:
        return HOUSING
    if value == HOUSING_NAME:
        raise _fail(scope.source, key, value, "a brake holds a shaft to the housing; it "
                    "cannot brake the housing itself (name a declared shaft).")
    if not isinstance(value, str) or value not in scope.shafts:
        also = f"; or {HOUSING_NAME}, the case" if housing else ""
        raise _fail(scope.source, key, value,
                    f"names no declared shaft (shafts: {', '.join(sorted(scope.shafts))}{also}).")
    return value


# ---------------------------------------------------------------- the file's sections


def _toml(text: str, source: str) -> dict:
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
    _check_keys(source, "", data, TOP_KEYS)
    for key, value in data.items():
        if isinstance(value, (dict, list)) and len(value) > MAX_ITEMS:
            raise _fail(source, key, None, f"more than {MAX_ITEMS} entries.")
    for required in ("name", "shafts", "elements", "gears"):
        if required not in data:
            raise _fail(source, required, None, "is required.")
    return data


def _header(source: str, data: dict) -> tuple[str, str]:
    name = data["name"]
    if not isinstance(name, str) or not TOPOLOGY_NAME.match(name):
        raise _fail(source, "name", name, "must match [A-Za-z][A-Za-z0-9_-]*.")
    stem = name.replace("-", "_").lower()
    if stem in RESERVED_NAMES or stem.startswith("gearsym_"):
        raise _fail(source, "name", name, "is taken by gearsym's own generated files (the C "
                    "runtime gearsym_runtime, gearsym_cform, gearsym_vehicle, "
                    "gearsym_boundary and their header guards): choose another name.")
    return name, _text(source, "title", data.get("title", ""))


def _parameters(source: str, raw: object, taken: dict[str, str]
                ) -> tuple[dict[str, sp.Rational], dict[str, sp.Symbol]]:
    """``[parameters]``: name -> exact default, and name -> its :class:`Parameter` symbol."""
    parameters: dict[str, sp.Rational] = {}
    symbols: dict[str, sp.Symbol] = {}
    for pname, pvalue in _table(source, "parameters", raw).items():
        key = f"parameters.{pname}"
        _identifier(source, key, pname, "a parameter name")
        if isinstance(pvalue, bool) or not isinstance(pvalue, (int, float)):
            raise _fail(source, key, pvalue, "a parameter default must be a number.")
        if pvalue != pvalue or pvalue in (float("inf"), float("-inf")):
            raise _fail(source, key, pvalue, "a parameter default must be finite.")
        _claim(source, taken, key, pname, "parameter")
        parameters[pname] = exact_number(pvalue, f"{source}: key '{key}'")
        symbols[pname] = Parameter(pname, real=True)
    return parameters, symbols


def _final_drive(scope: _Scope, raw: object) -> sp.Expr:
    final_drive = _expression(scope, "final_drive", raw)
    value = _at_defaults(scope, final_drive)
    if not (value.is_extended_real and value.is_finite and value > 0):  # zoo: a pole there
        raise _fail(scope.source, "final_drive", raw, "must be positive at the parameter defaults.")
    return final_drive


def _shaft(scope: _Scope, sname: str, spec: object) -> Shaft:
    key = f"shafts.{sname}"
    _check_keys(scope.source, key, spec, {"inertia", "damping", "role"})
    inertia = _expression(scope, f"{key}.inertia", spec.get("inertia", 0))
    damping = _expression(scope, f"{key}.damping", spec.get("damping", 0))
    for what, e in (("inertia", inertia), ("damping", damping)):
        value = _at_defaults(scope, e)
        if not (value.is_real and value >= 0):
            raise _fail(scope.source, f"{key}.{what}", spec.get(what),
                        f"{what} must not be negative (it is {value} at the defaults).")
    role = spec.get("role")
    if role not in (None, "input", "output"):
        raise _fail(scope.source, f"{key}.role", role, "role must be 'input' or 'output'.")
    return Shaft(sname, inertia, damping, role)


def _shafts(scope: _Scope, raw: object, taken: dict[str, str]) -> list[Shaft]:
    """``[shafts]``: each shaft, then exactly one input and one output."""
    shafts = []
    for sname, spec in _table(scope.source, "shafts", raw).items():
        key = f"shafts.{sname}"
        _identifier(scope.source, key, sname, "a shaft name")
        _claim(scope.source, taken, key, sname, "shaft")
        shafts.append(_shaft(scope, sname, spec))
    for role in ("input", "output"):
        having = [s.name for s in shafts if s.role == role]
        if len(having) != 1:
            raise _fail(scope.source, "shafts", None,
                        f"exactly one shaft must have role = '{role}' (found "
                        f"{len(having)}: {', '.join(having) or 'none'}).")
    return shafts


def _set_ratio(scope: _Scope, key: str, spec: dict, ptype: str) -> sp.Expr:
    """A set's ring/sun ratio from ``ratio`` or ``teeth``."""
    source = scope.source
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
        ratio = _expression(scope, f"{key}.ratio", spec["ratio"])
        value = _at_defaults(scope, ratio)
        if not (value.is_real and value > 0):
            raise _fail(source, f"{key}.ratio", spec["ratio"],
                        f"the ring/sun tooth ratio must be positive (it is {value}).")
    if ptype == "double-pinion" and _at_defaults(scope, ratio) == 1:
        raise _fail(source, f"{key}.ratio", spec.get("ratio", spec.get("teeth")),
                    "a double-pinion set with ring/sun ratio 1 has no carrier coupling.")
    return ratio


def _planetary_set(scope: _Scope, i: int, spec: object, taken: dict[str, str]) -> Planetary:
    source = scope.source
    key = f"planetary[{i}]"
    _check_keys(source, key, spec, {"name", "type", "sun", "ring", "carrier", "ratio", "teeth",
                                    "planet_inertia", "planets", "planet_teeth"})
    pname = spec.get("name", f"P{i + 1}")
    _identifier(source, f"{key}.name", pname, "a planetary set name")
    _claim(source, taken, f"{key}.name", pname, "planetary set")
    key = f"planetary.{pname}"
    ptype = spec.get("type", "simple")
    if ptype not in ("simple", "double-pinion"):
        raise _fail(source, f"{key}.type", ptype, "type must be 'simple' or 'double-pinion'.")
    members = {}
    for member in ("sun", "ring", "carrier"):
        if member not in spec:
            raise _fail(source, f"{key}.{member}", None, "is required.")
        members[member] = _shaft_ref(scope, f"{key}.{member}", spec[member])
    if len({spec[m] for m in members}) != 3:
        raise _fail(source, key, None, "sun, ring and carrier must be three different "
                    f"shafts (got {spec['sun']}, {spec['ring']}, {spec['carrier']}).")
    ratio = _set_ratio(scope, key, spec, ptype)
    return Planetary(pname, ptype, members["sun"], members["ring"], members["carrier"], ratio,
                     _planets(scope, key, spec, ptype, ratio))


def _planets(scope: _Scope, key: str, spec: dict, ptype: str,
             ratio: sp.Expr) -> tuple[tuple[str, sp.Expr, sp.Expr], ...]:
    """The spinning planets of a set (:attr:`Planetary.pinions`) from ``planet_inertia``
    (each planet's inertia about its own axis, default 0: massless planets, their orbiting
    mass lumped into the carrier), ``planets`` (how many) and, for a double-pinion set,
    ``planet_teeth``. Every mesh is a rolling contact of one module (Willis):

    - simple: the planet meshes the sun outside and the ring inside, ``z_r = z_s + 2 z_p``,
      so ``omega_p - omega_c = -(z_s / z_p)(omega_s - omega_c)``, ``z_s/z_p = 2/(beta - 1)``;
    - double-pinion: the sun meshes the inner pinion, the inner the outer, the outer the
      ring: ``omega_i - omega_c = -(z_s / z_i)(omega_s - omega_c)`` and
      ``omega_o - omega_c = +(z_s / z_o)(omega_s - omega_c)``.
    """
    source = scope.source
    raw = spec.get("planet_inertia", 0)
    count = spec.get("planets", 1)
    if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 64:
        raise _fail(source, f"{key}.planets", count, "the number of planets must be a whole "
                    "number from 1 to 64.")
    if ptype == "simple":
        if "planet_teeth" in spec:
            raise _fail(source, f"{key}.planet_teeth", spec["planet_teeth"], "a simple set's "
                        "planets follow from its ratio (ring teeth = sun teeth + 2 planet "
                        "teeth); planet_teeth is for double-pinion sets.")
        parts = {"planets": raw}
    else:
        if raw == 0:
            parts = {}
        elif not isinstance(raw, dict) or set(raw) != {"inner", "outer"}:
            raise _fail(source, f"{key}.planet_inertia", raw, "a double-pinion set's planet "
                        "inertia is a table { inner = EXPR, outer = EXPR } (each pinion's).")
        else:
            parts = {"inner pinions": raw["inner"], "outer pinions": raw["outer"]}
    inertias = {}
    for label, text in parts.items():
        where = f"{key}.planet_inertia" + ("" if label == "planets" else f".{label.split()[0]}")
        e = _expression(scope, where, text)
        value = _at_defaults(scope, e)
        if not (value.is_extended_real and value.is_finite and value >= 0):
            raise _fail(source, where, text, f"a planet's inertia must not be negative (it is "
                        f"{value}).")
        if e != 0:
            inertias[label] = e
    if not inertias:
        return ()
    if ptype == "simple":
        if not _at_defaults(scope, ratio) > 1:
            raise _fail(source, f"{key}.planet_inertia", raw, "a simple set with planets needs "
                        "a ring/sun ratio above 1 (ring teeth = sun teeth + 2 planet teeth).")
        return (("planets", count * inertias["planets"], -2 / (ratio - 1)),)
    teeth = spec.get("teeth")
    pt = spec.get("planet_teeth")
    ok = isinstance(pt, dict) and set(pt) == {"inner", "outer"} and all(
        isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in pt.values())
    if not isinstance(teeth, dict) or not ok:
        raise _fail(source, f"{key}.planet_teeth", pt, "a double-pinion set with planet "
                    "inertia needs its tooth counts: teeth = { sun = N, ring = N } and "
                    "planet_teeth = { inner = N, outer = N }.")
    z_s = teeth["sun"]
    gains = {"inner pinions": sp.Rational(-z_s, pt["inner"]),
             "outer pinions": sp.Rational(z_s, pt["outer"])}
    return tuple((label, count * e, gains[label]) for label, e in inertias.items())


def _planetary_sets(scope: _Scope, raw: object, taken: dict[str, str]) -> list[Planetary]:
    """``[[planetary]]``: simple and double-pinion sets (members may be on the housing)."""
    return [_planetary_set(scope, i, spec, taken)
            for i, spec in enumerate(_array(scope.source, "planetary", raw))]


def _mesh(scope: _Scope, i: int, spec: object) -> Mesh:
    source = scope.source
    key = f"mesh[{i}]"
    _check_keys(source, key, spec, {"a", "b", "ratio"})
    for side in ("a", "b", "ratio"):
        if side not in spec:
            raise _fail(source, f"{key}.{side}", None, "is required.")
    a, b = _shaft_ref(scope, f"{key}.a", spec["a"]), _shaft_ref(scope, f"{key}.b", spec["b"])
    if spec["a"] == spec["b"]:
        raise _fail(source, key, spec["a"], "a mesh must join two different shafts.")
    ratio = _expression(scope, f"{key}.ratio", spec["ratio"])
    value = _at_defaults(scope, ratio)
    if value == 0 or not value.is_finite:
        raise _fail(source, f"{key}.ratio", spec["ratio"],
                    f"a mesh ratio must not be zero or infinite (it is {value} at the "
                    "defaults).")
    return Mesh(a, b, ratio, i)


def _meshes(scope: _Scope, raw: object) -> list[Mesh]:
    """``[[mesh]]``: ideal fixed ratios ``omega_a = ratio * omega_b``."""
    return [_mesh(scope, i, spec) for i, spec in enumerate(_array(scope.source, "mesh", raw))]


def _element(scope: _Scope, ename: str, spec: object) -> Element:
    source = scope.source
    key = f"elements.{ename}"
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
        a = _shaft_ref(scope, f"{key}.a", spec["a"])
        b = _shaft_ref(scope, f"{key}.b", spec["b"])
        if spec["a"] == spec["b"]:
            raise _fail(source, key, spec["a"], "a clutch must join two different shafts.")
    else:
        _check_keys(source, key, spec, {"kind", "shaft"})
        if "shaft" not in spec:
            raise _fail(source, f"{key}.shaft", None, f"a {kind} needs a shaft.")
        a, b = HOUSING, _shaft_ref(scope, f"{key}.shaft", spec["shaft"], housing=False)
    return Element(ename, kind, a, b)


def _elements(scope: _Scope, raw: object, taken: dict[str, str]) -> list[Element]:
    """``[elements]``: clutches and brakes, friction or one-way."""
    elements = []
    for ename, spec in _table(scope.source, "elements", raw).items():
        key = f"elements.{ename}"
        _identifier(scope.source, key, ename, "an element name")
        _claim(scope.source, taken, key, ename, "element")
        elements.append(_element(scope, ename, spec))
    return elements


def _gears(source: str, raw: object, element_names: set[str]
           ) -> list[tuple[str, tuple[str, ...]]]:
    """``[gears]``: each gear's list of declared elements, each once."""
    if not isinstance(raw, dict) or not raw:
        raise _fail(source, "gears", raw, "expected a table of at least one gear.")
    gears = []
    for gname, engaged in raw.items():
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
    return gears


# ---------------------------------------------------------------- entry points


def resolve(arch: str) -> tuple[str, str]:
    """Find a topology: a built-in name or a path. Returns (text, source label)."""
    if arch in BUILTINS:
        ref = resources.files("gearsym") / "builtin" / f"{arch}.toml"
        return ref.read_text(encoding="utf-8"), f"built-in '{arch}'"
    path = Path(arch)
    if not path.exists():
        raise GearsymError(
            f"'{arch}' is neither a built-in architecture ({', '.join(BUILTINS)}) "
            f"nor a topology file that exists{did_you_mean(arch, BUILTINS)}."
        )
    return read_text_file(path, "topology file"), str(path)


def load(arch: str) -> Topology:
    """Read and check a topology file (built-in name or path); see :func:`parse`."""
    text, source = resolve(arch)
    return parse(text, source)


def parse(text: str, source: str = "<topology>") -> Topology:
    """Parse topology-file text, checking every rule that needs no mechanics."""
    data = _toml(text, source)
    name, title = _header(source, data)
    taken = _reserved()
    parameters, symbols = _parameters(source, data.get("parameters", {}), taken)
    scope = _Scope(source, parameters, symbols)
    final_drive = _final_drive(scope, data.get("final_drive", 1))
    shafts = _shafts(scope, data["shafts"], taken)
    scope = _Scope(source, parameters, symbols, frozenset(s.name for s in shafts))
    planetary = _planetary_sets(scope, data.get("planetary", []), taken)
    meshes = _meshes(scope, data.get("mesh", []))
    elements = _elements(scope, data["elements"], taken)
    gears = _gears(source, data["gears"], {e.name for e in elements})
    return Topology(name, title, source, final_drive, parameters, symbols, tuple(shafts),
                    tuple(planetary), tuple(meshes), tuple(elements), tuple(gears))
