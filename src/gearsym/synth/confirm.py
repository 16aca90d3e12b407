"""``--verify-same``: the duplicate stage's merges checked by ``gearsym same`` and exact
ratio functions (docs/synthesis.md, "Duplicates"). This path imports SymPy (it derives the
written files); the search never imports it unless asked.

A structural merge is confirmed when ``same`` finds the two files the same structure and the
same gearbox. A kinematic merge (the key is a numeric hash: ratios at three random points) is
decided exactly: confirmed when the gears' ratio functions, derived in SymPy from the two
files, are equal up to a renaming of same-type set ratios; ``same`` then says whether the two
are also the same gearbox dynamically (usually not: a kinematic class holds different
structures, with different inertias and shifts).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from pathlib import Path

import sympy as sp

from ..same import same
from ..symbolic import kinematics
from ..symbolic.topology import load
from .run import Candidate
from .space import type_automorphisms
from .toml_out import to_toml


def ratio_functions(path: Path) -> list[sp.Expr]:
    """Every gear's ratio ``w_input / w_output`` of a file, as SymPy functions."""
    top = load(str(path))
    field = kinematics.Field(top)
    return [sp.cancel(kinematics.gear(top, field, g).ratio) for g, _ in top.gears]


def _same_functions(fa: Sequence[sp.Expr], fb: Sequence[sp.Expr], types: Sequence[str]
                    ) -> bool:
    symbols = {s.name: s for f in (*fa, *fb) for s in f.free_symbols}
    betas = [symbols.get(f"beta{i + 1}", sp.Symbol(f"beta{i + 1}")) for i in range(len(types))]
    want = sorted(map(sp.srepr, fb))
    for p in type_automorphisms(types):
        renamed = [sp.cancel(f.xreplace({betas[i]: betas[p[i]] for i in range(len(types))}))
                   for f in fa]
        if sorted(map(sp.srepr, renamed)) == want:
            return True
    return False


def confirm(structural: Sequence[tuple[Candidate, Candidate]],
            kinematic: Sequence[tuple[Candidate, Candidate]], types: Sequence[str]) -> dict:
    """Check the sampled merges; returns the counts (``checked``, ``confirmed``, and for the
    kinematic ones ``same_gearbox``) and the unconfirmed pairs' ``why``."""
    out = {"structural": {"checked": 0, "confirmed": 0, "unconfirmed": []},
           "kinematic": {"checked": 0, "confirmed": 0, "same_gearbox": 0, "unconfirmed": []}}
    with tempfile.TemporaryDirectory(prefix="gearsym-same-") as tmp:
        def files(a: Candidate, b: Candidate, n: int) -> tuple[Path, Path]:
            pa, pb = Path(tmp) / f"a{n}.toml", Path(tmp) / f"b{n}.toml"
            pa.write_text(to_toml(a, f"a{n}"), encoding="utf-8")
            pb.write_text(to_toml(b, f"b{n}"), encoding="utf-8")
            return pa, pb

        for n, (a, b) in enumerate(structural):
            pa, pb = files(a, b, n)
            r = same(str(pa), str(pb))
            out["structural"]["checked"] += 1
            if r["same"] and r["structure"]:
                out["structural"]["confirmed"] += 1
            else:
                out["structural"]["unconfirmed"].append(
                    {"a": a.to_dict(), "b": b.to_dict(), "why": r.get("why", "")})
        for n, (a, b) in enumerate(kinematic, start=len(structural)):
            pa, pb = files(a, b, n)
            k = out["kinematic"]
            k["checked"] += 1
            if _same_functions(ratio_functions(pa), ratio_functions(pb), types):
                k["confirmed"] += 1
            else:
                k["unconfirmed"].append({"a": a.to_dict(), "b": b.to_dict(),
                                         "why": "the ratio functions differ"})
            k["same_gearbox"] += bool(same(str(pa), str(pb))["same"])
    return out
