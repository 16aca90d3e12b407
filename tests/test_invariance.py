"""Issue 8.1: a verdict does not depend on how a file is written (topology format, version 2:
"Orientation is a naming choice for friction elements", "Order does not matter", and free
names). Hypothesis draws variants of every built-in and every file in docs/topologies: a/b
swaps of friction clutches, reordered shafts, planetary sets, meshes, elements, parameters and
gears, renamed shafts, elements, parameters and sets. Each variant is written back to TOML (a
small writer below), derived from scratch (gearsym.numeric.loader.load_module on the file) and
must give the ratios and the ``check`` JSON of the original, up to the sign of a swapped
element's own reported torque.

Gears are not renamed: the shift names (``A:B``) are the gear names.
"""

from __future__ import annotations

import functools
import json
import math
import re
from pathlib import Path

import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gearsym.numeric import adapters, loader, types
from gearsym.numeric import check as dispatch
from gearsym.numeric.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parent.parent
BUILTIN_DIR = ROOT / "src" / "gearsym" / "builtin"
FILES = sorted(BUILTIN_DIR.glob("*.toml")) + sorted((ROOT / "docs" / "topologies").glob("*.toml"))
VEH = load_vehicle(None)
MOTOR = types.Motor(VEH.P_max, VEH.T_max, VEH.w_max)
KMH = 1 / 3.6
SCENARIOS = ((30.0, 0.8), (18.0, 1.0), (40.0, -1.0))  # (km/h, m/s^2): driving and braking
MAX_SHIFTS = 3  # per file: the eight-speed has dozens of single-transition shifts
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
TORQUE_KEYS = {"off_going_torque_Nm": "off", "on_coming_torque_Nm": "on",
               "on_coming_torque_transfer_end_Nm": "on"}


# ------------------------------------------------------------------ a tiny TOML writer
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string for these (ASCII) texts
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_-]*", k) else json.dumps(k)


def dumps(doc: dict) -> str:
    """TOML text of a parsed topology: scalars, tables of scalars or inline tables, arrays of
    tables (whose values are scalars or inline tables)."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in doc.items()
             if not isinstance(v, (dict, list)) or (isinstance(v, list) and v
                                                     and not isinstance(v[0], dict))]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{_key(k)}]"] + [f"{_key(a)} = {_value(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += ["", f"[[{_key(k)}]]"] + [f"{_key(a)} = {_value(b)}"
                                                   for a, b in item.items()]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ variants
def _rename_expr(text, names: dict[str, str]):
    if not isinstance(text, str):
        return text
    return IDENT.sub(lambda m: names.get(m.group(0), m.group(0)), text)


def variant(doc: dict, data) -> tuple[dict, dict[str, str], set[str]]:
    """A drawn rewrite of ``doc``; returns it, the map new name -> original name (elements,
    shafts, parameters, sets) and the set of (original) elements whose a/b were swapped."""
    draw = data.draw
    params = list(doc.get("parameters", {}))
    shafts = list(doc.get("shafts", {}))
    elements = list(doc.get("elements", {}))
    sets = [p.get("name") for p in doc.get("planetary", []) if "name" in p]
    rename: dict[str, str] = {}
    for kind, names in (("p", params), ("s", shafts), ("e", elements), ("g", sets)):
        if draw(st.booleans(), label=f"rename {kind}"):
            rename.update({n: f"{kind}{i}_{n[::-1]}x" for i, n in enumerate(names)})
    swapped = {e for e in elements
               if doc["elements"][e].get("kind") == "clutch" and "a" in doc["elements"][e]
               and draw(st.booleans(), label=f"swap {e}")}

    def r(name):
        return rename.get(name, name)

    out: dict = {}
    for key in ("name", "title", "final_drive"):
        if key in doc:
            out[key] = _rename_expr(doc[key], rename) if key == "final_drive" else doc[key]
    order = draw(st.permutations(params), label="parameter order")
    out["parameters"] = {r(p): doc["parameters"][p] for p in order}
    out["shafts"] = {r(s): {k: (_rename_expr(v, rename) if k in ("inertia", "damping") else v)
                            for k, v in doc["shafts"][s].items()}
                     for s in draw(st.permutations(shafts), label="shaft order")}
    for table in ("planetary", "mesh"):
        if table not in doc:
            continue
        items = []
        for item in draw(st.permutations(doc[table]), label=f"{table} order"):
            new = {}
            for k, v in item.items():
                if k in ("sun", "ring", "carrier", "a", "b", "name"):
                    new[k] = r(v)
                elif k == "ratio":
                    new[k] = _rename_expr(v, rename)
                else:
                    new[k] = v
            items.append(new)
        out[table] = items
    els = {}
    for e in draw(st.permutations(elements), label="element order"):
        spec = dict(doc["elements"][e])
        for k in ("a", "b", "shaft"):
            if k in spec:
                spec[k] = r(spec[k])
        if e in swapped:
            spec["a"], spec["b"] = spec["b"], spec["a"]
        els[r(e)] = spec
    out["elements"] = els
    gears = list(doc["gears"])
    out["gears"] = {g: [r(e) for e in doc["gears"][g]]
                    for g in draw(st.permutations(gears), label="gear order")}
    for key, value in doc.items():  # anything else (none today), unchanged
        out.setdefault(key, value)
    return out, {v: k for k, v in rename.items()}, swapped


# ------------------------------------------------------------------ results
def _shifts(module) -> list[str]:
    """A few shifts made in motion (a shift between reverse and a forward gear exits 2)."""
    names = sorted(adapters.in_motion(module, dict(module.PARAMETERS)))
    return names if len(names) <= MAX_SHIFTS else names[:MAX_SHIFTS - 1] + names[-1:]


def results(module, shifts: list[str], back: dict[str, str]) -> dict:
    """Ratios and check JSON of ``shifts``, with every name mapped back to the original."""
    params = {back.get(k, k): v for k, v in module.PARAMETERS.items()}
    forward = {v: k for k, v in back.items()}
    local = {forward.get(k, k): v for k, v in params.items()}
    out = {"ratios": adapters.call(module.ratios, local), "checks": {}}
    for name in shifts:
        sh = adapters.shift_of(module, name, local)
        for kmh, a in SCENARIOS:
            sc = adapters.scenario(sh, VEH, MOTOR, kmh * KMH, accel=a)
            v = dispatch.check(sh, sc, MOTOR).as_json()
            v["reason"] = _rename_expr(v["reason"], back)
            v["off"], v["on"] = back.get(sh.off, sh.off), back.get(sh.on, sh.on)
            out["checks"][(name, kmh, a)] = v
    return out


def _same(a, b, path="") -> None:
    if isinstance(a, dict):
        assert set(a) == set(b), (path, set(a) ^ set(b))
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        if a is None or b is None or math.isnan(a):
            assert a is b or (a is not None and b is not None and math.isnan(b)), (path, a, b)
        else:
            assert b == pytest.approx(a, rel=1e-6, abs=1e-3), (path, a, b)
    elif isinstance(a, str):
        number = r"-?\d+\.\d+"  # the figures are compared as numbers, not as text
        assert re.sub(number, "#", a) == re.sub(number, "#", b), (path, a, b)
    else:
        assert a == b, (path, a, b)


def _signed(result: dict, swapped: set[str]) -> dict:
    """Undo the one change the format allows: a swapped element's own torque sign."""
    for v in result["checks"].values():
        for key, which in TORQUE_KEYS.items():
            if key in v and v[which] in swapped and v[key] is not None:
                v[key] = -v[key]
    return result


@functools.cache
def _baseline(path: str):
    module = loader.load_module(path)
    shifts = _shifts(module)
    return tomllib.loads(Path(path).read_text(encoding="utf-8")), shifts, results(module, shifts,
                                                                                 {})


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_writer_round_trips(path):
    doc = tomllib.loads(path.read_text(encoding="utf-8"))
    assert tomllib.loads(dumps(doc)) == doc


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_check_does_not_depend_on_how_the_file_is_written(path, tmp_path_factory):
    doc, shifts, want = _baseline(str(path))
    examples = 2 if path.stem == "zf8hp" else 3

    @settings(max_examples=examples, deadline=None, derandomize=True,
              suppress_health_check=list(HealthCheck))
    @given(data=st.data())
    def check_variant(data):
        new, back, swapped = variant(doc, data)
        file = tmp_path_factory.mktemp("variant") / path.name
        file.write_text(dumps(new), encoding="utf-8")
        module = loader.load_module(str(file))
        got = _signed(results(module, shifts, back), swapped)
        _same(want, got)

    check_variant()


def test_swapping_the_dct_clutch_keeps_scenario_1(tmp_path):
    """The issue's example: C1 of the dct written b -> a keeps "feasible (Theorem 2)" for
    scenario 1 and Theorem 3's verdict for scenario 2."""
    doc = tomllib.loads((BUILTIN_DIR / "dct.toml").read_text(encoding="utf-8"))
    c1 = doc["elements"]["C1"]
    c1["a"], c1["b"] = c1["b"], c1["a"]
    file = tmp_path / "dct.toml"
    file.write_text(dumps(doc), encoding="utf-8")
    for arch in ("dct", str(file)):
        module = loader.load_module(arch)
        up = adapters.shift_of(module, "up", dict(module.PARAMETERS))
        v1 = dispatch.check(up, adapters.scenario(up, VEH, MOTOR, 65 * KMH, accel=1.0), MOTOR)
        down = adapters.shift_of(module, "down", dict(module.PARAMETERS))
        v2 = dispatch.check(down, adapters.scenario(down, VEH, MOTOR, 18 * KMH, accel=1.0),
                            MOTOR)
        assert (v1.feasible, v1.theorem) == (True, "2"), v1.reason
        assert (v2.feasible, v2.theorem) == (True, "3"), v2.reason
