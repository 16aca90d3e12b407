"""Transmission synthesis (docs/synthesis.md): the counts of every stage against a hand count
and an independent brute force written here (exact rational arithmetic, its own enumeration,
its own typed graph for networkx, SymPy for the ratio functions); the canonical form's
invariance under relabelling; every survivor's file read back by gearsym.

Kinematics (format page, "Kinematics"): simple set w_s + b w_r = (1 + b) w_c, double-pinion
w_s - b w_r = (1 - b) w_c, a locked clutch w_a = w_b, a brake w_a = 0.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import random
from fractions import Fraction
from itertools import combinations, permutations, product
from math import comb
from pathlib import Path
from types import SimpleNamespace

import networkx as nx
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from test_synth_fit import solve_file  # tomllib and scipy's null space, the laws in the test

from gearsym.cli import main
from gearsym.synth.canonical import structural_key
from gearsym.synth.run import DEFAULT_BETAS, run
from gearsym.synth.space import DOUBLE, SIMPLE, Layout, Space
from gearsym.synth.toml_out import to_toml

FREE = "free"      # the brute force's name of the free input shaft
ROOT = Path(__file__).resolve().parent.parent


@functools.cache
def _run(space):
    return run(space)


# ------------------------------------------------------------------ the brute force
def _rank_null(rows: list[list[Fraction]], ncols: int) -> tuple[int, list[list[Fraction]]]:
    """Exact rank and a null-space basis of ``rows`` (Gauss-Jordan over the rationals)."""
    m = [list(r) for r in rows]
    pivots: list[int] = []
    r = 0
    for c in range(ncols):
        p = next((i for i in range(r, len(m)) if m[i][c] != 0), None)
        if p is None:
            continue
        m[r], m[p] = m[p], m[r]
        piv = m[r][c]
        m[r] = [x / piv for x in m[r]]
        for i in range(len(m)):
            if i != r and m[i][c] != 0:
                f = m[i][c]
                m[i] = [x - f * y for x, y in zip(m[i], m[r])]
        pivots.append(c)
        r += 1
    basis = []
    for free in (c for c in range(ncols) if c not in pivots):
        v = [Fraction(0)] * ncols
        v[free] = Fraction(1)
        for i, c in enumerate(pivots):
            v[c] = -m[i][free]
        basis.append(v)
    return r, basis


def _set_coefs(kind: str, b) -> tuple:
    return (1, -b, b - 1) if kind == DOUBLE else (1, b, -1 - b)


# (types, k, forward, reverse, free_input, housing) -> (labelled layouts, labelled structures)
RAW: dict = {}


@functools.cache
def brute_force(types, k, forward, reverse=False, free_input=True, housing=True, betas=None):
    """Every labelled candidate of the space, from the definitions in docs/synthesis.md:
    members joined into shafts by restricted-growth labels, every subset of the chosen
    elements tried as a gear, every ordered choice of gears tried as a gear list."""
    n = len(types)
    betas = [Fraction(str(b)) for b in (betas or DEFAULT_BETAS[:n])]
    out = []
    for names, fixed, inp, outp in _brute_layouts(n, free_input, housing):
        out += _brute_layout(types, betas, names, fixed, inp, outp, k, forward, reverse)
        key = (types, k, forward, reverse, free_input, housing)
        n_lay, n_raw = RAW.get(key, (0, 0))
        e = len(names) * (len(names) - 1) // 2 + len(names) - 2
        RAW[key] = (n_lay + 1, n_raw + comb(e, k))
    return out


def _brute_layouts(n, free_input=True, housing=True):
    """Every labelled layout: (shaft names, members on the housing, input, output), the
    members joined by restricted-growth labels."""
    members = [(i, m) for i in range(n) for m in range(3)]

    def labelings(j, labels, top):
        if j == len(members):
            yield list(labels)
            return
        for lab in range(top + 2):
            labels.append(lab)
            yield from labelings(j + 1, labels, max(top, lab))
            labels.pop()

    for labels in labelings(0, [], -1):
        blocks: dict[int, set] = {}
        for mem, lab in zip(members, labels):
            blocks.setdefault(lab, set()).add(mem)
        if any(len({a for a, _ in b}) < len(b) for b in blocks.values()):
            continue                                    # two members of one set together
        blist = [frozenset(b) for b in blocks.values()]
        for h in [None, *(range(len(blist)) if housing else [])]:
            fixed = blist[h] if h is not None else frozenset()
            shafts = [b for i, b in enumerate(blist) if i != h]
            for free in ([False, True] if free_input else [False]):
                names = shafts + ([FREE] if free else [])
                for inp, outp in product(names, names):
                    if inp == outp or outp == FREE or (free and inp != FREE):
                        continue
                    yield names, fixed, inp, outp


def _reduced(types, betas, names, fixed, G):
    """The set laws with the gear's locks substituted: clutched shafts merged into one speed,
    braked ones (and the housing's members) set to 0. None when an element is redundant in
    the graph (it closes a loop of locks). Returns the rows over the free groups and each
    shaft's group (None: held)."""
    parent = {s: s for s in [*names, "H"]}

    def root(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for e in G:
        a, b = (tuple(e[1]) if e[0] == "C" else (e[1], "H"))
        ra, rb = root(a), root(b)
        if ra == rb:
            return None
        parent[ra] = rb
    held = root("H")
    groups = sorted({root(s) for s in names if root(s) != held}, key=lambda x: names.index(x))
    col = {g: j for j, g in enumerate(groups)}
    group_of = {s: (None if root(s) == held else col[root(s)]) for s in names}
    rows = []
    for i, kind in enumerate(types):
        row = [0] * len(groups)
        for m, c in enumerate(_set_coefs(kind, betas[i])):
            if (i, m) not in fixed:
                s = next(s for s in names if s != FREE and (i, m) in s)
                if group_of[s] is not None:
                    row[group_of[s]] += c
        rows.append(row)
    return rows, group_of


def _brute_layout(types, betas, names, fixed, inp, outp, k, forward, reverse):
    base = _reduced(types, betas, names, fixed, ())[0]
    base_rank, _ = _rank_null([[Fraction(x) for x in r] for r in base], len(names))
    elements = [("C", frozenset((a, b))) for a, b in combinations(names, 2)]
    elements += [("B", s) for s in names if s not in (inp, outp)]

    def ratio(G):
        red = _reduced(types, betas, names, fixed, G)
        if red is None:
            return None
        rows, group_of = red
        ncols = len(rows[0])
        rank, null = _rank_null([[Fraction(x) for x in r] for r in rows], ncols)
        if rank != base_rank or len(null) != 1:        # redundant, or not one freedom
            return None
        gi, go = group_of[inp], group_of[outp]
        if gi is None or go is None or null[0][gi] == 0 or null[0][go] == 0:
            return None
        return null[0][gi] / null[0][go]

    found = []
    ratio_cache: dict = {}
    for K in combinations(elements, k):
        gears = {}
        for size in range(1, k + 1):
            for G in combinations(K, size):
                key = frozenset(G)
                if key not in ratio_cache:
                    ratio_cache[key] = ratio(G)
                if ratio_cache[key] is not None:
                    gears[key] = ratio_cache[key]
        fwd = [g for g, r in gears.items() if r > 0]
        rev = [g for g, r in gears.items() if r < 0] if reverse else [None]
        for seq in permutations(fwd, forward):
            if not all(gears[a] > gears[b] and len(a - b) == 1 and len(b - a) == 1
                       for a, b in zip(seq, seq[1:])):
                continue
            for R in rev:
                chosen = list(seq) + ([R] if R is not None else [])
                if frozenset().union(*chosen) != frozenset(K):
                    continue
                if frozenset.intersection(*chosen):
                    continue
                found.append(((frozenset(names), fixed, inp, outp), frozenset(K),
                              tuple(chosen), tuple(gears[g] for g in chosen)))
    return found


def _ours(result_candidates):
    """Our labelled candidates in the brute force's form."""
    out = set()
    for c in result_candidates:
        lay = c.layout
        names = [s if s else FREE for s in lay.shafts]

        def code(e, names=names):
            return ("C", frozenset((names[e[1]], names[e[2]]))) if e[0] == "C" \
                else (e[0], names[e[1]])

        elems = [code(e) for e in c.elements]
        out.add(((frozenset(names), lay.housing, names[lay.input], names[lay.output]),
                 frozenset(elems), tuple(frozenset(elems[j] for j in g) for g in c.gears)))
    return out


@functools.cache
def _labelled(space):
    from gearsym.synth.run import screen_layout
    from gearsym.synth.space import layouts

    betas = DEFAULT_BETAS[:space.sets]
    return [c for lay in layouts(space) for c in screen_layout(lay, space, betas)]


def _graph(cand) -> nx.Graph:
    """The brute force's own typed graph of a candidate (sets, members, shafts, housing,
    elements, gears as an unordered set)."""
    (names, fixed, inp, outp), K, gears, _ = cand
    g = nx.Graph()
    g.add_node("H", t="housing")
    sets = {a for s in names if s != FREE for a, _ in s} | {a for a, _ in fixed}
    for a in sets:
        g.add_node(("P", a), t=TYPES[a])
        for m in range(3):
            g.add_node(("M", a, m), t=m)
            g.add_edge(("P", a), ("M", a, m))
    for s in names:
        g.add_node(("S", s), t="in" if s == inp else "out" if s == outp else "shaft")
        for a, m in ([] if s == FREE else s):
            g.add_edge(("S", s), ("M", a, m))
    for a, m in fixed:
        g.add_edge("H", ("M", a, m))
    for e in K:
        g.add_node(("E", e), t=e[0])
        for s in (e[1] if e[0] == "C" else [e[1]]):
            g.add_edge(("E", e), ("S", s))
        if e[0] == "B":
            g.add_edge(("E", e), "H")
    for G in gears:
        g.add_node(("G", G), t="gear")
        for e in G:
            g.add_edge(("G", G), ("E", e))
    return g


TYPES: dict[int, str] = {}


def _classes(items, same) -> int:
    reps: list = []
    for x in items:
        if not any(same(x, r) for r in reps):
            reps.append(x)
    return len(reps)


def _structural_classes(cands, types) -> int:
    TYPES.clear()
    TYPES.update(enumerate(types))
    buckets: dict[str, list] = {}
    for c in cands:
        g = _graph(c)
        buckets.setdefault(nx.weisfeiler_lehman_graph_hash(g, node_attr="t"), []).append(g)
    match = nx.algorithms.isomorphism.categorical_node_match("t", None)
    return sum(_classes(gs, lambda a, b: nx.is_isomorphic(a, b, node_match=match))
               for gs in buckets.values())


def _ratio_functions(cand, types) -> frozenset:
    """SymPy: each gear's ratio as a rational function of the set ratios b0, b1, ... (the
    null vector of the reduced set laws, exactly)."""
    (names, fixed, inp, outp), _, gears, _ = cand
    names = sorted(names, key=str)
    b = sp.symbols(f"b0:{len(types)}", positive=True)
    out = []
    for G in gears:
        rows, group_of = _reduced(types, b, names, fixed, G)
        M = sp.Matrix(rows)
        if M.rows == M.cols - 1:    # full row rank: the null vector is the signed minors
            v = [(-1) ** j * M[:, [c for c in range(M.cols) if c != j]].det()
                 for j in range(M.cols)]
        else:
            (v,) = M.nullspace()
        out.append(sp.cancel(v[group_of[inp]] / v[group_of[outp]]))
    return frozenset(out)


def _kinematic_classes(cands, types) -> int:
    """Classes of equal ratio-function sets up to a renaming of same-type set ratios: each
    candidate's orbit (its function set under every renaming) is its class's name."""
    b = sp.symbols(f"b0:{len(types)}", positive=True)
    perms = [p for p in permutations(range(len(types)))
             if all(types[p[i]] == types[i] for i in range(len(types)))]
    names = set()
    for c in cands:
        f = _ratio_functions(c, types)
        names.add(frozenset(
            frozenset(sp.cancel(x.xreplace(dict(zip(b, [b[j] for j in p])))) for x in f)
            for p in perms))
    return len(names)


SMALL = [
    Space((SIMPLE,), 2, 2),
    Space((DOUBLE,), 2, 2),
    Space((SIMPLE,), 3, 2),
    Space((SIMPLE,), 3, 3),
    Space((SIMPLE,), 4, 2, reverse=True),
    Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False),
]


def test_hand_count_one_simple_set():
    """One simple set, two elements, two forward gears, counted by hand.

    A gear of one element needs two free speeds: three member shafts, or two with the third
    member on the housing and a free input shaft. (a) Three shafts, input and output on two:
    the clutches (any two members) lock the set, ratio 1; the brake on the third member gives
    1 + b (sun in, carrier out, ring held), its inverse, (1 + b)/b (ring in, sun held) or its
    inverse, and -b or -1/b when the carrier is held (not forward): 4 I/O placements times 3
    clutches = 12. (b) Housing on one member, free input clutched to the two others, output on
    one of them: the direct clutch gives 1, the other 1 + b, 1/(1+b), (1+b)/b or b/(1+b)
    (ring on the housing: sun->carrier, carrier->sun; sun on it: ring->carrier, carrier->
    ring), the carrier held gives -b, -1/b: 4. So 16 labelled = 16 structures (one set: no
    symmetry), and 4 ratio sets {1, 1+b}, {1, 1/(1+b)}, {1, (1+b)/b}, {1, b/(1+b)}."""
    r = _run(Space((SIMPLE,), 2, 2))
    assert r.counts["valid"] == 16
    assert r.counts["structurally_unique"] == 16
    assert r.counts["kinematically_unique"] == 4
    # Why the other 140 of the 156 raw structures go, by hand: the 3 layouts of three member
    # shafts and a free input have 3 free speeds, so a gear would engage both elements:
    # 3 x C(8, 2) = 84 (6 clutches, 2 brakes); the 6 with a member on the housing and no free
    # input have 1 clutch, no structure. With the carrier on the housing and the free input,
    # the output on the sun or the ring, the only forward gear is the direct clutch (the
    # other input clutch gives -b or -1/b, the sun-ring clutch and the brake hold the output):
    # 2 layouts x C(4, 2) = 12. The remaining 72 - 12 - 16 = 44 have no valid gear list.
    assert r.discarded == {"gear_size": 84, "too_few_gears": 12, "no_gear_list": 44}
    b = DEFAULT_BETAS[0]
    got = sorted(tuple(sorted(c.ratios)) for c in r.survivors)
    want = sorted(tuple(sorted((1.0, x))) for x in (1 + b, 1 / (1 + b), (1 + b) / b,
                                                   b / (1 + b)))
    assert [x for t in got for x in t] == pytest.approx([x for t in want for x in t],
                                                        rel=1e-12)


@pytest.mark.parametrize("space", SMALL, ids=lambda s: f"{len(s.types)}x{s.types[-1]}-"
                         f"{s.elements}e{s.forward}f{'R' if s.reverse else ''}"
                         f"{'' if s.free_input else '-nofree'}")
def test_counts_equal_brute_force(space):
    """The labelled candidates are exactly the brute force's, with the same ratios; the
    structural classes equal networkx's isomorphism classes of the brute force's own graphs;
    the kinematic classes equal SymPy's classes of ratio functions."""
    brute = brute_force(space.types, space.elements, space.forward, space.reverse,
                        space.free_input, space.housing)
    labelled = _labelled(space)
    assert _ours(labelled) == {x[:3] for x in brute}
    ratios = {x[:3]: x[3] for x in brute}
    for c, key in zip(labelled, [next(iter(_ours([c]))) for c in labelled]):
        assert c.ratios == pytest.approx([float(x) for x in ratios[key]], rel=1e-9)
    r = _run(space)
    assert (r.counts["layouts"], r.counts["raw"]) == \
        RAW[(space.types, space.elements, space.forward, space.reverse, space.free_input,
             space.housing)]
    assert r.counts["valid"] == len(brute)
    assert r.counts["structurally_unique"] == _structural_classes(brute, space.types)
    if space.sets == 1 or len(brute) < 50:
        assert r.counts["kinematically_unique"] == _kinematic_classes(brute, space.types)


def test_kinematic_classes_two_sets():
    """Two simple sets: SymPy's classes of ratio functions over the structural
    representatives (one per networkx class) equal the kinematic count."""
    space = Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False)
    r = _run(space)
    brute = brute_force(space.types, space.elements, space.forward, space.reverse,
                        space.free_input, space.housing)
    by_key: dict = {}
    for x in brute:   # a representative per structure (our key only groups; networkx checks)
        (names, fixed, inp, outp), K, gears, _ = x
        by_key.setdefault(_graph_key(x), x)
    assert len(by_key) == r.counts["structurally_unique"]
    assert _kinematic_classes(list(by_key.values()), space.types) == \
        r.counts["kinematically_unique"]


def _graph_key(x) -> str:
    TYPES.clear()
    TYPES.update({0: SIMPLE, 1: SIMPLE})
    g = _graph(x)
    # The WL hash with the reps' isomorphism check below is networkx's, not gearsym's.
    return nx.weisfeiler_lehman_graph_hash(g, node_attr="t", iterations=4)


# ------------------------------------------------------------------ canonical form
_POOL_SPACE = Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False)
_POOL = _labelled(_POOL_SPACE)


def _relabel(c, rng: random.Random):
    """The same candidate written differently: sets renumbered, shafts, elements and gears
    reordered, clutch ends swapped."""
    lay = c.layout
    n = len(lay.types)
    p = list(range(n))
    rng.shuffle(p)
    types = [None] * n
    for i in range(n):
        types[p[i]] = lay.types[i]
    order = list(range(len(lay.shafts)))
    rng.shuffle(order)                             # new position j holds old shaft order[j]
    new_of = {old: j for j, old in enumerate(order)}
    shafts = tuple(frozenset((p[a], m) for a, m in lay.shafts[old]) for old in order)
    layout = Layout(tuple(types), shafts, frozenset((p[a], m) for a, m in lay.housing),
                    new_of[lay.input], new_of[lay.output])
    eorder = list(range(len(c.elements)))
    rng.shuffle(eorder)
    enew = {old: j for j, old in enumerate(eorder)}
    elements = []
    for old in eorder:
        kind, a, b = c.elements[old]
        if kind == "C":
            x, y = new_of[a], new_of[b]
            elements.append(("C", *((x, y) if rng.random() < 0.5 else (y, x))))
        else:
            elements.append(("B", new_of[a], -1))
    gears = [tuple(enew[k] for k in g) for g in c.gears]
    rng.shuffle(gears)
    return layout, tuple(elements), tuple(gears)


@settings(derandomize=True, max_examples=150, deadline=None)
@given(st.integers(0, len(_POOL) - 1), st.integers(0, 2**32))
def test_canonical_form_invariant_under_relabelling(i, seed):
    """The relabelled copy has the same key, and networkx finds it isomorphic (the
    relabelling is a relabelling)."""
    c = _POOL[i]
    layout, elements, gears = _relabel(c, random.Random(seed))
    assert structural_key(layout, elements, gears) == structural_key(c.layout, c.elements,
                                                                     c.gears)
    copy = SimpleNamespace(layout=layout, elements=elements, gears=gears)
    (ka,), (kb,) = _ours([c]), _ours([copy])
    TYPES.clear()
    TYPES.update({0: SIMPLE, 1: SIMPLE})
    match = nx.algorithms.isomorphism.categorical_node_match("t", None)
    assert nx.is_isomorphic(_graph((*ka, None)), _graph((*kb, None)), node_match=match)


@settings(derandomize=True, max_examples=150, deadline=None)
@given(st.integers(0, len(_POOL) - 1), st.integers(0, len(_POOL) - 1), st.integers(1, 40),
       st.booleans())
def test_canonical_form_equal_exactly_when_isomorphic(i, j, d, near):
    """Key equality against networkx's type-preserving isomorphism of the brute force's
    graphs: pairs drawn anywhere in the pool, or near each other (the enumeration puts the
    candidates of one layout together, so near pairs differ in an element or a gear)."""
    a, b = _POOL[i], _POOL[(i + d) % len(_POOL) if near else j]
    (ka,), (kb,) = _ours([a]), _ours([b])
    TYPES.clear()
    TYPES.update({0: SIMPLE, 1: SIMPLE})
    ga, gb = (_graph((*k, None)) for k in (ka, kb))
    match = nx.algorithms.isomorphism.categorical_node_match("t", None)
    assert (structural_key(a.layout, a.elements, a.gears)
            == structural_key(b.layout, b.elements, b.gears)) == \
        nx.is_isomorphic(ga, gb, node_match=match)


def test_relabelled_pool_has_duplicates():
    """The pool above holds both isomorphic and non-isomorphic pairs (the test is not
    vacuous): two sets swapped give another labelled candidate of the same class."""
    keys = [structural_key(c.layout, c.elements, c.gears) for c in _POOL]
    assert len(set(keys)) < len(keys) and len(set(keys)) > 1


# ------------------------------------------------------------------ files
def _ratios_json(path) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["ratios", str(path), "--format", "json"]) == 0
    return {g["gear"]: g["ratio"] for g in json.loads(buf.getvalue())["gears"]}


@pytest.mark.parametrize("space", SMALL[:2] + SMALL[4:5], ids=["simple", "double", "4e2fR"])
def test_every_survivor_file_agrees_with_gearsym_ratios(space, tmp_path):
    """Every survivor of the small spaces: `gearsym ratios FILE` (SymPy, every shift
    derived) gives the screen's ratios, gear by gear."""
    r = _run(space)
    assert r.survivors
    for i, c in enumerate(r.survivors):
        path = tmp_path / f"s{i}.toml"
        path.write_text(to_toml(c, f"s{i}"), encoding="utf-8")
        got = _ratios_json(path)
        assert list(got) == list(c.names)
        assert [got[n] for n in c.names] == pytest.approx(list(c.ratios), rel=1e-9)


def test_two_set_survivors_agree_with_gearsym(tmp_path):
    """Two simple sets: every survivor's gears and ratios as gearsym's SymPy kinematics derive
    them from the file; a spread of them through `gearsym ratios` (every shift derived)."""
    from gearsym.symbolic import kinematics
    from gearsym.symbolic.topology import load

    r = _run(Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False))
    for i, c in enumerate(r.survivors):
        path = tmp_path / f"s{i}.toml"
        path.write_text(to_toml(c, f"s{i}"), encoding="utf-8")
        top = load(str(path))
        field = kinematics.Field(top)
        values = top.defaults()
        got = [float(kinematics.gear(top, field, g).ratio.xreplace(values)) for g, _ in
               top.gears]
        assert got == pytest.approx(list(c.ratios), rel=1e-9)
        if i % 20 == 0:
            assert list(_ratios_json(path).values()) == pytest.approx(list(c.ratios),
                                                                      rel=1e-9)


def test_cli_writes_files_and_counts(tmp_path, capsys):
    """`gearsym synth --format json`: the counts, a file per survivor, reproducible."""
    args = ["synth", "--sets", "1", "--elements", "2", "--forward", "2", "--quiet",
            "--format", "json", "--verify-structure"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    second = json.loads(capsys.readouterr().out)
    assert first["counts"] == second["counts"]
    assert first["counts"]["kinematically_unique"] == 4 == len(first["survivors"])
    for s in first["survivors"]:
        text_a = (tmp_path / "a" / f"{s['name']}.toml").read_text()
        assert text_a == (tmp_path / "b" / f"{s['name']}.toml").read_text()
    assert (tmp_path / "a" / "survivors.csv").read_text().count("\n") == 1 + 8


@pytest.mark.parametrize("bad", [["--sets", "4"], ["--elements", "7"], ["--beta", "2"],
                                 ["--double-pinion", "2", "--sets", "1"],
                                 ["--verify-same", "0"], ["--max-subsets", "-1"]])
def test_bad_options_exit_2(bad, tmp_path, capsys):
    assert main(["synth", "--out", str(tmp_path), "--quiet", *bad]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gearsym: error:") and "Traceback" not in err


# ------------------------------------------------------------------ known gearboxes
def _simpson():
    """docs/topologies/simpson.toml in the synthesis' terms: set 0 the front set, set 1 the
    rear; shafts sun (both suns), front ring, output (front carrier, rear ring), rear carrier,
    and the free input; CF, CR, B2, BLR; gears 1 = CF+BLR, 2 = CF+B2, 3 = CF+CR, R = CR+BLR."""
    shafts = (frozenset({(0, 0), (1, 0)}), frozenset({(0, 1)}), frozenset({(0, 2), (1, 1)}),
              frozenset({(1, 2)}), frozenset())
    layout = Layout((SIMPLE, SIMPLE), shafts, frozenset(), 4, 2)
    elements = (("C", 1, 4), ("C", 0, 4), ("B", 0, -1), ("B", 3, -1))
    return layout, elements, ((0, 3), (0, 2), (0, 1), (1, 3))


def _dbt():
    """The built-in dbt: suns on one shaft, rings on another, carrier 1 the input, carrier 2
    the output; B1 on the ring (gear 1), B2 on the sun (gear 2)."""
    shafts = (frozenset({(0, 0), (1, 0)}), frozenset({(0, 1), (1, 1)}), frozenset({(0, 2)}),
              frozenset({(1, 2)}))
    layout = Layout((SIMPLE, SIMPLE), shafts, frozenset(), 2, 3)
    return layout, (("B", 1, -1), ("B", 0, -1)), ((0,), (1,))


def test_search_rediscovers_simpson():
    """The Simpson three-speed is a candidate of two sets, four elements, three forward gears
    and a reverse, with its own gear order; its screened ratios at its teeth (72/30 on both
    sets) equal gearsym's derivation of docs/topologies/simpson.toml."""
    from gearsym.synth.run import screen_layout
    from gearsym.synth.screen import ratios_of

    layout, elements, gears = _simpson()
    space = Space((SIMPLE, SIMPLE), 4, 3, reverse=True)
    key = structural_key(layout, elements, gears)
    found = [c for c in screen_layout(layout, space, DEFAULT_BETAS[:2])
             if structural_key(c.layout, c.elements, c.gears) == key]
    assert len(found) == 1
    c = found[0]
    order = [tuple(sorted(c.elements[k] for k in g)) for g in c.gears]
    assert order == [tuple(sorted(elements[k] for k in g)) for g in gears]
    mine = ratios_of(layout, elements, np.array(gears), [72 / 30, 72 / 30])
    theirs = _ratios_json(ROOT / "docs" / "topologies" / "simpson.toml")
    assert list(mine) == pytest.approx([theirs[g] for g in ("1", "2", "3", "R")], rel=1e-12)


def test_search_rediscovers_dbt():
    """The dbt is a candidate of two sets, two elements, two forward gears (no free input, no
    housing member); a survivor is kinematically the same; its screened ratios at beta1 = 2,
    beta2 = 4 equal `gearsym ratios dbt`."""
    from gearsym.synth.canonical import kinematic_key, sample_betas
    from gearsym.synth.run import KEY_SAMPLES
    from gearsym.synth.screen import ratios_of

    layout, elements, gears = _dbt()
    space = Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False)
    key = structural_key(layout, elements, gears)
    assert any(structural_key(c.layout, c.elements, c.gears) == key
               for c in _labelled(space))
    kkey = kinematic_key(layout, elements, gears, sample_betas(space.types, KEY_SAMPLES))
    assert sum(s.kkey == kkey for s in _run(space).survivors) == 1
    mine = ratios_of(layout, elements, np.array(gears), [2.0, 4.0])
    theirs = _ratios_json("dbt")
    assert list(mine) == pytest.approx([theirs["1"], theirs["2"]], rel=1e-12)


def test_synth_does_not_import_sympy(tmp_path):
    """The screen is numeric: `gearsym synth` runs without importing SymPy."""
    import subprocess
    import sys

    code = ("import sys\nfrom gearsym.cli import main\n"
            f"rc = main(['synth', '--sets', '1', '--elements', '2', '--forward', '2', "
            f"'--quiet', '--out', {str(tmp_path)!r}])\n"
            "assert rc == 0, rc\nassert not [m for m in sys.modules if m.startswith('sympy')]\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_simpson_class_is_a_survivor():
    """Two simple sets, four elements, three forward gears and a reverse: exactly one
    survivor is kinematically the Simpson three-speed (its ratio functions, up to renaming
    the set ratios)."""
    from gearsym.synth.canonical import kinematic_key, sample_betas
    from gearsym.synth.run import KEY_SAMPLES

    layout, elements, gears = _simpson()
    space = Space((SIMPLE, SIMPLE), 4, 3, reverse=True)
    kkey = kinematic_key(layout, elements, gears, sample_betas(space.types, KEY_SAMPLES))
    assert sum(s.kkey == kkey for s in _run(space).survivors) == 1


# ------------------------------------------------------------------ three sets
THREE = Space((SIMPLE,) * 3, 2, 2, free_input=False, housing=False)


def _layout_of(lay) -> tuple:
    """A layout of ours in the brute force's form."""
    names = [s if s else FREE for s in lay.shafts]
    return frozenset(names), lay.housing, names[lay.input], names[lay.output]


@functools.cache
def _three_orbits():
    from gearsym.synth.space import layout_orbits

    return list(layout_orbits(THREE))


def _images(lay, images):
    from gearsym.synth.space import renumbered

    return [_layout_of(renumbered(lay, p)) for p in images]


@pytest.mark.full
def test_three_set_layout_classes_cover_every_labelled_layout_once():
    """Three simple sets: the layouts screened (one per class of set renumberings) and their
    renumbered images are exactly the brute force's labelled layouts, each once."""
    images = [x for lay, ims in _three_orbits() for x in _images(lay, ims)]
    brute = [(frozenset(names), fixed, inp, outp)
             for names, fixed, inp, outp in _brute_layouts(3, False, False)]
    assert len(images) == len(brute) == len(set(brute))
    assert set(images) == set(brute)
    assert len(_three_orbits()) < len(brute) / 5          # the classes are mostly of six


def _three_sample(space, count, seed):
    """Our labelled candidates and the brute force's on a seeded sample of layout classes
    (every labelled layout of each class)."""
    from gearsym.synth.run import screen_layout

    rng = random.Random(seed)
    orbits = _three_orbits()
    betas = [Fraction(str(b)) for b in DEFAULT_BETAS[:3]]
    ours, brute = [], []
    for lay, images in rng.sample(orbits, count):
        ours += screen_layout(lay, space, DEFAULT_BETAS[:3], None, images)
        for names, fixed, inp, outp in _images(lay, images):
            brute += _brute_layout(space.types, betas, sorted(names, key=str), fixed, inp,
                                   outp, space.elements, space.forward, space.reverse)
    return ours, brute


@pytest.mark.parametrize("space,count", [(THREE, 25),
                                         (Space((SIMPLE,) * 3, 3, 3, free_input=False,
                                                housing=False), 2)])
def test_three_set_sample_equals_brute_force(space, count):
    """A seeded sample of three-set layout classes: the candidates of every labelled layout
    of each class (the screen's renumbered images, gear order at the renumbered nominal set
    ratios) are the brute force's, with the same ratios."""
    ours, brute = _three_sample(space, count, 3)
    assert brute                                          # the sample is not vacuous
    assert _ours(ours) == {x[:3] for x in brute}
    ratios = {x[:3]: x[3] for x in brute}
    for c in ours:
        assert c.ratios == pytest.approx([float(x) for x in ratios[next(iter(_ours([c])))]],
                                         rel=1e-9)


@pytest.mark.full
def test_three_set_big_sample_equals_brute_force():
    for space, count in ((THREE, 1500), (Space((SIMPLE,) * 3, 3, 3, free_input=False,
                                               housing=False), 60)):
        ours, brute = _three_sample(space, count, 5)
        assert _ours(ours) == {x[:3] for x in brute}


@functools.cache
def _three_pool():
    ours, _ = _three_sample(THREE, 25, 11)
    return ours


@settings(derandomize=True, max_examples=60, deadline=None)
@given(st.data())
def test_three_set_canonical_form_against_networkx(data):
    """Three sets: the key of a relabelled copy is the candidate's, and two candidates have
    the same key exactly when networkx finds the brute force's graphs isomorphic (pairs
    from the pool, which holds renumbered images of each layout, or a relabelled copy)."""
    pool = _three_pool()
    i = data.draw(st.integers(0, len(pool) - 1))
    a = pool[i]
    if data.draw(st.booleans()):
        layout, elements, gears = _relabel(a, random.Random(data.draw(st.integers(0, 2**32))))
        b = SimpleNamespace(layout=layout, elements=elements, gears=gears)
    else:
        b = pool[data.draw(st.integers(0, len(pool) - 1))]
    (ka,), (kb,) = _ours([a]), _ours([b])
    TYPES.clear()
    TYPES.update(dict.fromkeys(range(3), SIMPLE))
    match = nx.algorithms.isomorphism.categorical_node_match("t", None)
    assert (structural_key(a.layout, a.elements, a.gears)
            == structural_key(b.layout, b.elements, b.gears)) == \
        nx.is_isomorphic(_graph((*ka, None)), _graph((*kb, None)), node_match=match)


def test_three_set_pool_has_duplicates():
    keys = [structural_key(c.layout, c.elements, c.gears) for c in _three_pool()]
    assert 1 < len(set(keys)) < len(keys)


# ------------------------------------------------------------------ one-way brakes
def _speeds(types, betas, names, fixed, G, inp):
    """Each shaft's speed with the elements ``G`` locked, the input at 1 (exact); None when
    they do not leave one degree of freedom moving the input."""
    red = _reduced(types, betas, names, fixed, G)
    if red is None:
        return None
    rows, group_of = red
    rank, null = _rank_null([[Fraction(x) for x in r] for r in rows], len(rows[0]))
    if len(null) != 1 or group_of[inp] is None or null[0][group_of[inp]] == 0:
        return None
    v = null[0]
    return {s: (0 if group_of[s] is None else v[group_of[s]] / v[group_of[inp]])
            for s in names}


def _one_way_able(types, betas, cand, forward):
    """The brakes of a brute-force candidate that may be one-way (docs/synthesis.md): every
    gear engaging it forward and, released with the output held, turning its shaft
    backwards (its locking direction: slip = -w > 0 is what it stops); every other gear
    turning it forwards (freewheeling); released in some upshift."""
    (names, fixed, inp, outp), K, gears, _ = cand
    names = sorted(names, key=str)
    able = []
    for e in K:
        if e[0] != "B":
            continue
        engaged = [j for j, G in enumerate(gears) if e in G]
        if any(j >= forward for j in engaged) or \
                not any(j + 1 < forward and j + 1 not in engaged for j in engaged):
            continue
        ok = True
        for j, G in enumerate(gears):
            if j in engaged:
                w = _speeds(types, betas, names, fixed,
                            [x for x in G if x != e] + [("B", outp)], inp)
                ok = ok and w is not None and w[e[1]] < 0
            else:
                w = _speeds(types, betas, names, fixed, list(G), inp)
                ok = ok and w is not None and w[e[1]] > 0
        if ok:
            able.append(e)
    return able


def _brute_variants(brute, types, forward):
    """The brute force's candidates and their one-way variants (every non-empty subset of
    the brakes that may be one-way made kind F)."""
    betas = [Fraction(str(b)) for b in DEFAULT_BETAS[:len(types)]]
    out = []
    for cand in brute:
        lay, K, gears, ratios = cand
        able = _one_way_able(types, betas, cand, forward)
        for n in range(len(able) + 1):
            for chosen in combinations(able, n):
                swap = {e: ("F", e[1]) for e in chosen}
                out.append((lay, frozenset(swap.get(e, e) for e in K),
                            tuple(frozenset(swap.get(e, e) for e in G) for G in gears),
                            ratios))
    return out


ONE_WAY = [Space((SIMPLE,), 2, 2, one_way=True), Space((SIMPLE,), 3, 3, one_way=True),
           Space((SIMPLE,), 4, 2, reverse=True, one_way=True),
           Space((SIMPLE, SIMPLE), 2, 2, free_input=False, housing=False, one_way=True)]


@pytest.mark.parametrize("space", ONE_WAY, ids=["1s2e", "1s3e", "1s4eR", "2s2e"])
def test_one_way_counts_equal_brute_force(space):
    """With one-way variants: the labelled candidates (variants included) are the brute
    force's, the structural classes networkx's (a one-way brake typed apart)."""
    brute = brute_force(space.types, space.elements, space.forward, space.reverse,
                        space.free_input, space.housing)
    variants = _brute_variants(brute, space.types, space.forward)
    r = _run(space)
    assert r.counts["valid"] == len(variants)
    assert r.counts["one_way_variants"] == len(variants) - len(brute)
    assert r.counts["valid_structures"] == len({x[:2] for x in brute})
    assert _ours(_labelled(space)) == {x[:3] for x in variants}
    assert r.counts["structurally_unique"] == _structural_classes(variants, space.types)


def test_one_way_hand_count_one_set():
    """One simple set, two elements, two forward gears: a one-way brake can hold the reaction
    member of first gear when first gear is the held-member gear above the direct one: ring
    held (sun in, carrier out, 1 + b) or sun held (ring in, carrier out, (1 + b)/b); locked
    in second gear every member turns with the input (it freewheels), and with the carrier
    held the held member would turn backwards (-1/b, -b: it locks). Each with 3 clutches:
    6 variants, 2 more kinematic classes ({1 + b, 1} and {(1 + b)/b, 1}, first gear on a
    one-way brake)."""
    r = _run(ONE_WAY[0])
    assert r.counts["one_way_variants"] == 6
    assert r.counts["kinematically_unique"] == 4 + 2
    b = DEFAULT_BETAS[0]
    firsts = sorted(c.ratios[0] for c in r.survivors if any(e[0] == "F" for e in c.elements))
    assert firsts == pytest.approx(sorted([1 + b, (1 + b) / b]), rel=1e-12)


def test_one_way_files_give_the_screens_ratios(tmp_path):
    """Every survivor with a one-way brake (two sets): its file names them one-way-brake,
    an independent null-space solve of the file (tomllib, the format page's laws) gives the
    screen's ratios, and for a few `gearsym ratios` (every shift derived: the file loads)
    gives them too."""
    import tomllib

    r = _run(ONE_WAY[3])
    ow = [c for c in r.survivors if any(e[0] == "F" for e in c.elements)]
    assert ow
    for i, c in enumerate(ow):
        text = to_toml(c, f"ow{i}")
        kinds = [e["kind"] for e in tomllib.loads(text)["elements"].values()]
        assert kinds.count("one-way-brake") == sum(e[0] == "F" for e in c.elements)
        got = solve_file(text)
        assert [got[n] for n in c.names] == pytest.approx(list(c.ratios), rel=1e-9)
        if i % max(1, len(ow) // 3) == 0:
            path = tmp_path / f"ow{i}.toml"
            path.write_text(text, encoding="utf-8")
            theirs = _ratios_json(path)
            assert [theirs[n] for n in c.names] == pytest.approx(list(c.ratios), rel=1e-9)


def test_three_set_files_give_the_screens_ratios(tmp_path):
    """Three sets: the files of a sample of candidates, solved independently, give the
    screen's ratios; one through `gearsym ratios`."""
    pool = _three_pool()
    for i, c in enumerate(pool[::max(1, len(pool) // 25)]):
        text = to_toml(c, f"t{i}")
        got = solve_file(text)
        assert [got[n] for n in c.names] == pytest.approx(list(c.ratios), rel=1e-9)
    path = tmp_path / "t.toml"
    path.write_text(to_toml(pool[0], "t"), encoding="utf-8")
    assert list(_ratios_json(path).values()) == pytest.approx(list(pool[0].ratios), rel=1e-9)


def test_verify_same_confirms_sampled_merges(tmp_path, capsys):
    """`--verify-same`: gearsym same confirms the sampled structural merges and the exact
    ratio functions the kinematic ones (the numeric key decided no false merge)."""
    assert main(["synth", "--sets", "1", "--elements", "2", "--forward", "2", "--one-way",
                 "--quiet", "--format", "json", "--verify-same", "3",
                 "--out", str(tmp_path)]) == 0
    checks = json.loads(capsys.readouterr().out)["same_checks"]
    assert checks["kinematic"]["checked"] == 3 == checks["kinematic"]["confirmed"]
    assert checks["merges"]["kinematic"] == 22 - 6


def test_max_subsets_refuses_with_the_estimate(tmp_path, capsys):
    """A space over --max-subsets: exit 2, one paragraph with the estimate, nothing run."""
    assert main(["synth", "--sets", "2", "--elements", "3", "--forward", "3", "--quiet",
                 "--max-subsets", "1000", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("gearsym: error:") and "Traceback" not in err
    assert "gear subsets" in err and "--max-subsets" in err
