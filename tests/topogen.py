"""Random valid topology files, a reusable test helper (issue 8.2).

``generate(seed)`` builds one file by construction and keeps it only if it is valid: 1-4
planetary sets (simple and double-pinion, members shared between sets and sometimes on the
housing), 0-2 fixed meshes, 3-7 shift elements (friction and one-way clutches and brakes,
clutches sometimes to the housing), damped or not at all, intermediate shafts massive or
massless. Gears are chosen among the element sets that leave one degree of freedom with input
and output moving, so that every single-transition shift between them has two independent
degrees of freedom; a last pass through gearsym's own ``analyze`` drops the rare file whose
exact derivation disagrees with the float screening (counted in ``Generated.attempts``).

``topologies()`` is the same as a hypothesis strategy; ``dump`` writes the TOML.
"""

from __future__ import annotations

import functools
import itertools
import random
from dataclasses import dataclass

import numpy as np

SIMPLE_TEETH = ((30, 60), (24, 66), (36, 72), (27, 63), (33, 75), (21, 69), (40, 92))
DOUBLE_PINION_TEETH = ((30, 72), (36, 90), (28, 68), (32, 88))
MESH_RATIOS = (-2.5, -1.6, 1.8, 3.2, -0.8)
HOUSING = "housing"


@dataclass(frozen=True)
class Generated:
    """One random valid topology: its seed, TOML-shaped data and text, and how many drafts
    were thrown away before it (screening and exact analysis)."""

    seed: int
    data: dict
    text: str
    attempts: int


# ---------------------------------------------------------------- TOML writing


def _value(v: object) -> str:
    if isinstance(v, bool):
        raise TypeError("no booleans in topology files")
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r}")


def _key(k: str) -> str:
    return k if k.replace("_", "a").replace("-", "a").isalnum() else _value(k)


def dump(data: dict) -> str:
    """The subset of TOML topology files use: top-level values, tables of inline tables or
    lists, and arrays of tables."""
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items()
             if not isinstance(v, (dict, list))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{_key(n)} = {_value(x)}" for n, x in v.items()]
        elif isinstance(v, list):
            for item in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{_key(n)} = {_value(x)}" for n, x in item.items()]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- float screening


def _rows(shafts: list[str], sets: list[dict], meshes: list[dict], params: dict) -> list:
    col = {s: i for i, s in enumerate(shafts)}
    rows = []

    def add(coefs):
        row = np.zeros(len(shafts))
        for s, c in coefs:
            if s != HOUSING:
                row[col[s]] += c
        rows.append(row)

    for p in sets:
        b = p["teeth"]["ring"] / p["teeth"]["sun"]
        if p.get("type", "simple") == "simple":
            add(((p["sun"], 1.0), (p["ring"], b), (p["carrier"], -(1 + b))))
        else:
            add(((p["sun"], 1.0), (p["ring"], -b), (p["carrier"], -(1 - b))))
    for m in meshes:
        add(((m["a"], 1.0), (m["b"], -params[m["ratio"]])))
    return rows


def _lock(shafts: list[str], element: dict) -> np.ndarray:
    row = np.zeros(len(shafts))
    a, b = (HOUSING, element["shaft"]) if "shaft" in element else (element["a"], element["b"])
    for s, c in ((a, 1.0), (b, -1.0)):
        if s != HOUSING:
            row[shafts.index(s)] += c
    return row


def _null(rows: list, n: int) -> np.ndarray:
    """An orthonormal basis of the null space (columns)."""
    if not rows:
        return np.eye(n)
    A = np.array(rows)
    _, s, vt = np.linalg.svd(A)
    rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
    return vt[rank:].T


# ---------------------------------------------------------------- construction


def _draft(rng: random.Random) -> dict | None:
    shafts = ["input", "output"]
    fresh = itertools.count(1)

    def new_shaft() -> str:
        name = f"s{next(fresh)}"
        shafts.append(name)
        return name

    sets = []
    for i in range(rng.randint(1, 4)):
        members: dict[str, str] = {}
        on_housing = rng.random() < 0.3
        order = ["sun", "ring", "carrier"]
        rng.shuffle(order)
        for j, member in enumerate(order):
            if j == 0 and on_housing:
                members[member] = HOUSING
                continue
            used = set(members.values())
            pool = [s for s in shafts if s not in used]
            if i == 0 and "input" not in used and j == 1:
                members[member] = "input"
            elif pool and rng.random() < 0.55:
                members[member] = rng.choice(pool)
            else:
                members[member] = new_shaft()
        double = rng.random() < 0.3
        teeth = rng.choice(DOUBLE_PINION_TEETH if double else SIMPLE_TEETH)
        spec = {"name": f"P{i + 1}"}
        if double:
            spec["type"] = "double-pinion"
        spec.update(sun=members["sun"], ring=members["ring"], carrier=members["carrier"],
                    teeth={"sun": teeth[0], "ring": teeth[1]})
        sets.append(spec)

    params: dict[str, float] = {}
    meshes = []
    for k in range(rng.choice((0, 0, 1, 1, 2))):
        a, b = rng.sample(shafts, 2)
        params[f"m{k + 1}"] = rng.choice(MESH_RATIOS)
        meshes.append({"a": a, "b": b, "ratio": f"m{k + 1}"})
    connected = {x for p in sets for x in (p["sun"], p["ring"], p["carrier"])}
    connected |= {x for m in meshes for x in (m["a"], m["b"])}
    if "output" not in connected:  # tie the output in with a mesh
        params[f"m{len(meshes) + 1}"] = rng.choice(MESH_RATIOS)
        meshes.append({"a": rng.choice([s for s in shafts if s != "output"]), "b": "output",
                       "ratio": f"m{len(meshes) + 1}"})

    elements = {}
    for k in range(rng.randint(3, 7)):
        kind = rng.choice(("clutch", "clutch", "brake", "brake", "one-way-clutch",
                           "one-way-brake"))
        if kind.endswith("brake"):
            elements[f"E{k + 1}"] = {"kind": kind, "shaft": rng.choice(shafts)}
        else:
            a, b = rng.sample(shafts + [HOUSING] * (rng.random() < 0.3), 2)
            elements[f"E{k + 1}"] = {"kind": kind, "a": a, "b": b}
    return {"shafts": shafts, "sets": sets, "meshes": meshes, "params": params,
            "elements": elements}


def _gears(rng: random.Random, d: dict) -> list[tuple[frozenset, float]] | None:
    """A set of gears (element sets with their ratios) whose every single transition has
    two independent degrees of freedom; None if none is found."""
    shafts, elements = d["shafts"], d["elements"]
    n = len(shafts)
    base = _rows(shafts, d["sets"], d["meshes"], d["params"])
    dof = _null(base, n).shape[1]
    if dof < 2 or dof - 1 > len(elements):
        return None
    i_in, i_out = shafts.index("input"), shafts.index("output")
    locks = {e: _lock(shafts, spec) for e, spec in elements.items()}

    def ratio(engaged) -> float | None:
        N = _null(base + [locks[e] for e in engaged], n)
        if N.shape[1] != 1 or abs(N[i_in, 0]) < 1e-9 or abs(N[i_out, 0]) < 1e-9:
            return None
        return float(N[i_in, 0] / N[i_out, 0])

    def shift_ok(common) -> bool:
        N = _null(base + [locks[e] for e in common], n)
        return N.shape[1] == 2 and abs(np.linalg.det(N[[i_in, i_out], :])) > 1e-9

    candidates = []
    for engaged in itertools.combinations(sorted(elements), dof - 1):
        r = ratio(engaged)
        if r is not None and 0.05 < abs(r) < 40:
            candidates.append((frozenset(engaged), r))
    rng.shuffle(candidates)
    if len(candidates) < 2:
        return None
    want = rng.randint(2, 5)
    for start in candidates[:6]:
        chosen = [start]
        for c in candidates:
            if len(chosen) == want:
                break
            if any(c[0] == g[0] or abs(c[1] - g[1]) < 1e-6 * abs(g[1]) for g in chosen):
                continue
            neighbours = [g for g in chosen if len(c[0] & g[0]) == dof - 2]
            if neighbours and all(shift_ok(c[0] & g[0]) for g in neighbours):
                chosen.append(c)
        if len(chosen) >= 2:
            return chosen
    return None


def _file(rng: random.Random, d: dict, gears: list[tuple[frozenset, float]], seed: int
          ) -> dict:
    params = dict(d["params"])
    damped = rng.random() < 0.5
    shafts = {}
    for s in d["shafts"]:
        spec: dict[str, str] = {}
        if s in ("input", "output") or rng.random() < 0.5:
            name = {"input": "I_in", "output": "I_o"}.get(s, f"I_{s}")
            params[name] = {"input": rng.choice((0.1, 0.3, 0.4)),
                            "output": rng.choice((0.02, 0.05, 0.1))}.get(
                s, rng.choice((0.005, 0.01, 0.03)))
            spec["inertia"] = name
        if damped and (s in ("input", "output") or rng.random() < 0.3):
            params[f"c_{s}"] = rng.choice((0.01, 0.02, 0.04))
            spec["damping"] = f"c_{s}"
        if s in ("input", "output"):
            spec["role"] = s
        shafts[s] = spec
    forward = sorted((g for g in gears if g[1] > 0), key=lambda g: -g[1])
    reverse = sorted((g for g in gears if g[1] < 0), key=lambda g: g[1])
    names = {g[0]: str(i + 1) for i, g in enumerate(forward)}
    names.update({g[0]: f"R{i + 1}" for i, g in enumerate(reverse)})
    data: dict = {"name": f"random-{seed}", "title": f"random topology, seed {seed}"}
    if rng.random() < 0.5:
        params["F"] = rng.choice((3.0, 5.5, 8.0))
        data["final_drive"] = "F"
    data["parameters"] = params
    data["shafts"] = shafts
    data["planetary"] = d["sets"]
    if d["meshes"]:
        data["mesh"] = d["meshes"]
    data["elements"] = d["elements"]
    data["gears"] = {names[g[0]]: sorted(g[0]) for g in forward + reverse}
    return data


@functools.cache
def generate(seed: int, max_attempts: int = 2000) -> Generated:
    """A random valid topology file, the same for the same seed (cached: treat as read-only)."""
    import gearsym
    from gearsym.symbolic.model import analyze

    rng = random.Random(seed)
    for attempt in range(max_attempts):
        d = _draft(rng)
        gears = _gears(rng, d) if d else None
        if gears is None:
            continue
        data = _file(rng, d, gears, seed)
        text = dump(data)
        try:
            analyze(gearsym.parse(text, f"<random {seed}>"))
        except gearsym.GearsymError:
            continue
        return Generated(seed, data, text, attempt)
    raise RuntimeError(f"no valid topology in {max_attempts} drafts (seed {seed})")


def topologies():
    """A hypothesis strategy of random valid topologies (shrinks towards small seeds)."""
    from hypothesis import strategies as st

    return st.integers(min_value=0, max_value=2**31 - 1).map(generate)


def idle_one_way_as_friction(text: str) -> str:
    """A generated file with every one-way element that no gear engages made the friction
    element of the same place (brake or clutch): the C-forms of every shift are the same, and
    no element of no gear can lock one (docs/certify.md, item 20). The hunted witnesses of
    the random topologies were found before that check, on these kinematics."""
    import tomllib

    topo = tomllib.loads(text)
    engaged = {e for els in topo["gears"].values() for e in els}
    lines = text.splitlines(keepends=True)
    for name, el in topo["elements"].items():
        if name in engaged or not el["kind"].startswith("one-way-"):
            continue
        i = next(k for k, line in enumerate(lines) if line.startswith(f"{name} = {{"))
        lines[i] = lines[i].replace(f'"{el["kind"]}"', f'"{el["kind"][len("one-way-"):]}"', 1)
    return "".join(lines)
