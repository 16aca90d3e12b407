"""Structural and kinematic identity of candidates (docs/synthesis.md, "Duplicates").

The typed graph of a candidate has a node per set (typed simple or double-pinion), per member
(typed sun, ring or carrier, joined to its set), per shaft (typed input, output or plain,
joined to the members it carries), the housing, a node per element (typed clutch or brake,
joined to the shafts it connects) and a node per gear (joined to the elements it engages).
A type-preserving isomorphism maps each set's sun, ring and carrier to those of one set of the
same type, so it is fixed by a permutation of the sets: a shaft is known by its members (the
free input shaft by its role), an element by its two ends (at most one per pair), a gear by
its elements. The canonical form is therefore the least encoding over the permutations of
same-type sets -- exact, and at most 3! encodings. ``typed_graph`` builds the networkx graph
that the tests (and ``--verify-structure``) check it against with ``networkx.is_isomorphic``.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import permutations
from typing import TYPE_CHECKING

import numpy as np

from .screen import ratios_of
from .space import MEMBERS, Element, Layout

if TYPE_CHECKING:
    import networkx as nx


def set_permutations(types: Sequence[str]) -> list[tuple[int, ...]]:
    """Every numbering ``p`` of the sets (set ``i`` becomes ``p[i]``) that puts them in the
    canonical order of their types (``sorted(types)``): a relabelled copy of a candidate,
    whatever order its sets' types come in, has the same numberings up to composition."""
    order = sorted(types)
    return [p for p in permutations(range(len(types)))
            if all(order[p[i]] == types[i] for i in range(len(types)))]


def _encode(layout: Layout, elements: Sequence[Element], gears: Sequence[Sequence[int]],
            perm: Sequence[int]) -> tuple:
    def shaft(i: int) -> tuple:
        if i < 0:
            return ("housing", tuple(sorted((perm[a], m) for a, m in layout.housing)))
        role = "in" if i == layout.input else "out" if i == layout.output else ""
        return (role, tuple(sorted((perm[a], m) for a, m in layout.shafts[i])))

    def element(e: Element) -> tuple:
        kind, a, b = e
        ends = sorted([shaft(a), shaft(b)]) if kind == "C" else [shaft(-1), shaft(a)]
        return (kind, tuple(ends))

    shafts = tuple(sorted(shaft(i) for i in range(len(layout.shafts))))
    elems = [element(e) for e in elements]
    gear_codes = tuple(sorted(tuple(sorted(elems[k] for k in g)) for g in gears))
    return (tuple(sorted(layout.types)), shafts, shaft(-1), tuple(sorted(elems)), gear_codes)


def structural_key(layout: Layout, elements: Sequence[Element],
                   gears: Sequence[Sequence[int]] = ()) -> tuple:
    """The canonical form: equal for two candidates exactly when their typed graphs are
    isomorphic (the gears as a set of element sets; their order is not structure)."""
    return min(_encode(layout, elements, gears, p) for p in set_permutations(layout.types))


def kinematic_key(layout: Layout, elements: Sequence[Element],
                  gears: Sequence[Sequence[int]], samples: np.ndarray,
                  digits: int = 9) -> tuple:
    """Equal for two candidates whose gears have the same ratios as functions of the set
    ratios, up to a renaming of same-type sets: the least, over the permutations, of the
    sorted tuple of each gear's ratios at the sample points (rounded to ``digits``)."""
    subsets = np.array([list(g) for g in gears], dtype=np.intp)
    perms = set_permutations(layout.types)
    points = np.concatenate([samples[:, list(p)] for p in perms])       # set i: column p[i]
    table = ratios_of(layout, elements, subsets, points)               # (perms*samples, gears)
    best = None
    for j in range(len(perms)):
        block = table[j * len(samples):(j + 1) * len(samples)].T       # gears x samples
        code = tuple(sorted(tuple(float(f"{x:.{digits}g}") for x in r) for r in block))
        best = code if best is None or code < best else best
    return best


def typed_graph(layout: Layout, elements: Sequence[Element],
                gears: Sequence[Sequence[int]] = ()) -> nx.Graph:
    """The typed graph of a candidate (node attribute ``t``), for networkx."""
    import networkx as nx

    g = nx.Graph()
    g.add_node("housing", t="housing")
    for i, kind in enumerate(layout.types):
        g.add_node(("set", i), t=kind)
        for m, name in enumerate(MEMBERS):
            g.add_node(("member", i, m), t=name)
            g.add_edge(("set", i), ("member", i, m))
    for s, members in enumerate(layout.shafts):
        role = "input" if s == layout.input else "output" if s == layout.output else "shaft"
        g.add_node(("shaft", s), t=role)
        for a, m in members:
            g.add_edge(("shaft", s), ("member", a, m))
    for a, m in layout.housing:
        g.add_edge("housing", ("member", a, m))
    for k, (kind, a, b) in enumerate(elements):
        g.add_node(("element", k), t=kind)
        g.add_edge(("element", k), ("shaft", a))
        g.add_edge(("element", k), "housing" if kind == "B" else ("shaft", b))
    for j, gear in enumerate(gears):
        g.add_node(("gear", j), t="gear")
        for k in gear:
            g.add_edge(("gear", j), ("element", k))
    return g


def isomorphic(g1: nx.Graph, g2: nx.Graph) -> bool:
    """Type-preserving isomorphism of two typed graphs (networkx VF2)."""
    import networkx as nx

    return nx.is_isomorphic(g1, g2, node_match=lambda x, y: x["t"] == y["t"])


def sample_betas(types: Sequence[str], count: int, seed: int = 17) -> np.ndarray:
    """Generic set ratios for the kinematic key: ``count`` points, uniform in 1.5..4.5
    (a fixed seed: the key is reproducible); column ``j`` belongs to the set numbered ``j``
    in the canonical order of :func:`set_permutations`."""
    rng = np.random.default_rng(seed)
    return rng.uniform(1.5, 4.5, size=(count, len(types)))


__all__ = ["structural_key", "kinematic_key", "typed_graph", "isomorphic", "sample_betas",
           "set_permutations"]
