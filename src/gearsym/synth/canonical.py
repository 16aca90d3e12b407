"""Structural and kinematic identity of candidates (docs/synthesis.md, "Duplicates").

The typed graph of a candidate has a node per set (typed simple or double-pinion), per member
(typed sun, ring or carrier, joined to its set), per shaft (typed input, output or plain,
joined to the members it carries), the housing, a node per element (typed clutch or brake,
joined to the shafts it connects) and a node per gear (joined to the elements it engages).
A type-preserving isomorphism maps each set's sun, ring and carrier to those of one set of the
same type, so it is fixed by a permutation of the sets: a shaft is known by its members (the
free input shaft by its role), an element by its two ends (at most one per pair), a gear by
its elements. The canonical form is therefore the least encoding over the permutations of
same-type sets -- exact, and at most 3! encodings (a one-way brake is an element of its own
type, ``F``). ``typed_graph`` builds the networkx graph
that the tests (and ``--verify-structure``) check it against with ``networkx.is_isomorphic``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from itertools import permutations
from typing import TYPE_CHECKING

import numpy as np

from .screen import ratios_of
from .space import MEMBERS, Element, Layout, possible_elements

if TYPE_CHECKING:
    import networkx as nx


def set_permutations(types: Sequence[str]) -> list[tuple[int, ...]]:
    """Every numbering ``p`` of the sets (set ``i`` becomes ``p[i]``) that puts them in the
    canonical order of their types (``sorted(types)``): a relabelled copy of a candidate,
    whatever order its sets' types come in, has the same numberings up to composition."""
    order = sorted(types)
    return [p for p in permutations(range(len(types)))
            if all(order[p[i]] == types[i] for i in range(len(types)))]


def _shaft_codes(layout: Layout, perm: Sequence[int]) -> list[tuple]:
    """Each shaft's code under a renumbering of the sets (its role, its members); the
    housing's last (index -1)."""
    codes = []
    for i, members in enumerate(layout.shafts):
        role = "in" if i == layout.input else "out" if i == layout.output else ""
        codes.append((role, tuple(sorted((perm[a], m) for a, m in members))))
    codes.append(("housing", tuple(sorted((perm[a], m) for a, m in layout.housing))))
    return codes


@lru_cache(maxsize=4096)
def _layout_encodings(layout: Layout) -> tuple[tuple[tuple, list[tuple]], ...]:
    """The renumberings that give the least layout part of the encoding (the shafts and the
    housing, compared first), with their shaft codes: only these can give the least
    encoding of a candidate, usually one of them (the layout has no symmetry)."""
    coded = []
    for p in set_permutations(layout.types):
        codes = _shaft_codes(layout, p)
        coded.append(((tuple(sorted(codes[:-1])), codes[-1]), codes))
    least = min(head for head, _ in coded)
    return tuple((head, codes) for head, codes in coded if head == least)


def _encode(head: tuple, codes: list[tuple], elements: Sequence[Element],
            gears: Sequence[Sequence[int]]) -> tuple:
    def element(e: Element) -> tuple:
        kind, a, b = e
        ends = sorted([codes[a], codes[b]]) if kind == "C" else [codes[-1], codes[a]]
        return (kind, tuple(ends))

    elems = [element(e) for e in elements]
    gear_codes = tuple(sorted(tuple(sorted(elems[k] for k in g)) for g in gears))
    return (*head, tuple(sorted(elems)), gear_codes)


def structural_key(layout: Layout, elements: Sequence[Element],
                   gears: Sequence[Sequence[int]] = ()) -> tuple:
    """The canonical form: equal for two candidates exactly when their typed graphs are
    isomorphic (the gears as a set of element sets; their order is not structure)."""
    return (tuple(sorted(layout.types)),
            min(_encode(head, codes, elements, gears)
                for head, codes in _layout_encodings(layout)))


def kinematic_key(layout: Layout, elements: Sequence[Element],
                  gears: Sequence[Sequence[int]], samples: np.ndarray,
                  digits: int = 9) -> tuple:
    """Equal for two candidates whose gears have the same ratios as functions of the set
    ratios, up to a renaming of same-type sets, and engage as many one-way brakes each: the
    least, over the permutations, of the sorted tuple of each gear's ratios at the sample
    points (rounded to ``digits``) followed by its count of one-way brakes (so which shifts
    release a one-way brake is part of the key)."""
    return kinematic_keys(layout, [(elements, gears)], samples, digits)[0]


def kinematic_keys(layout: Layout,
                   candidates: Sequence[tuple[Sequence[Element], Sequence[Sequence[int]]]],
                   samples: np.ndarray, digits: int = 9) -> list[tuple]:
    """:func:`kinematic_key` of several candidates ``(elements, gears)`` on one layout, their
    distinct gears solved in one batched SVD."""
    universe = {e: k for k, e in enumerate(possible_elements(layout))}
    distinct: dict[tuple[int, ...], int] = {}
    rows = []
    for elements, gears in candidates:
        ids = [universe[("B" if e[0] == "F" else e[0], e[1], e[2])] for e in elements]
        for g in gears:
            rows.append(distinct.setdefault(tuple(sorted(ids[k] for k in g)), len(distinct)))
    subsets = np.array(list(distinct), dtype=np.intp)
    perms = set_permutations(layout.types)
    points = np.concatenate([samples[:, list(p)] for p in perms])       # set i: column p[i]
    table = ratios_of(layout, list(universe), subsets, points)         # (perms*samples, gears)
    rounded = [[float(f"{x:.{digits}g}") for x in col] for col in table.T]
    m = len(samples)
    out, at = [], 0
    for elements, gears in candidates:
        mine = rows[at:at + len(gears)]
        at += len(gears)
        one_way = [sum(elements[k][0] == "F" for k in g) for g in gears]
        out.append(min(tuple(sorted((*rounded[r][j * m:(j + 1) * m], n)
                                    for r, n in zip(mine, one_way)))
                       for j in range(len(perms))))
    return out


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
        g.add_edge(("element", k), ("shaft", b) if kind == "C" else "housing")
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


__all__ = ["structural_key", "kinematic_key", "kinematic_keys", "typed_graph", "isomorphic",
           "sample_betas", "set_permutations"]
