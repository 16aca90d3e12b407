"""The synthesis pipeline: enumerate, screen, remove duplicates, count every stage
(docs/synthesis.md). Numeric only: no SymPy is imported here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from itertools import combinations
from math import comb

import numpy as np

from .canonical import kinematic_keys, sample_betas, structural_key
from .screen import free_dof, gear_table, one_way_brakes, ratios_of
from .space import Element, Layout, Space, layout_orbits, possible_elements, renumbered

DEFAULT_BETAS = (2.13, 2.87, 3.41)   # nominal ring/sun ratios of sets 1, 2, 3
RATIO_GAP = 1e-6                     # consecutive forward ratios differ by more (relative)
RATIO_LIMITS = (1e-6, 1e6)           # |ratio| outside: numerically a held input or output
KEY_SAMPLES = 3                      # generic points of the kinematic key
SUBSETS_PER_SECOND = 5e4             # the screen's rate on one core (bench/bench_synth.py)


@dataclass
class Candidate:
    """A structure (a layout and its elements) with its gears: forward gears in order of
    decreasing ratio at the nominal set ratios, then the reverse gear if any."""

    layout: Layout
    elements: tuple[Element, ...]
    gears: tuple[tuple[int, ...], ...]      # indices into ``elements``
    names: tuple[str, ...]                  # "1", "2", ..., "R"
    ratios: tuple[float, ...]               # at the nominal set ratios
    betas: tuple[float, ...]
    skey: tuple = ()
    kkey: tuple = ()

    def to_dict(self) -> dict:
        return {"gears": [{"gear": n, "engaged": [element_name(self, k) for k in g],
                           "ratio": r} for n, g, r in zip(self.names, self.gears, self.ratios)],
                "set_ratios": list(self.betas)}


def element_name(c: Candidate, k: int) -> str:
    """``C1``, ``C2``, ... for clutches, ``B1``, ... for brakes and ``F1``, ... for one-way
    brakes, by position."""
    kind = c.elements[k][0]
    return f"{kind}{sum(1 for e in c.elements[:k + 1] if e[0] == kind)}"


@dataclass
class Result:
    space: Space
    betas: tuple[float, ...]
    counts: dict[str, int] = field(default_factory=dict)
    discarded: dict[str, int] = field(default_factory=dict)   # raw structures, by reason
    survivors: list[Candidate] = field(default_factory=list)
    discarded_by_targets: dict[str, int] = field(default_factory=dict)  # by fit.WHY key
    merges: dict[str, int] = field(default_factory=dict)       # structural, kinematic
    structural_merges: list[tuple[Candidate, Candidate]] = field(default_factory=list)
    kinematic_merges: list[tuple[Candidate, Candidate]] = field(default_factory=list)


def _popcount(x: int) -> int:
    return bin(x).count("1")


def chains(masks: Sequence[int], ratios: Sequence[float], size: int, space: Space,
           reverse_masks: Sequence[int] = (), n_elements: int = 64) -> list[tuple[int, ...]]:
    """Gear lists over element bitmasks: ``space.forward`` forward gears (positions in
    ``masks``, ratios strictly decreasing, consecutive ones a single transition), then one
    reverse gear (a position in ``reverse_masks``) if wanted; the gears together engage
    exactly ``space.elements`` elements, none of them in every gear."""
    order = sorted(range(len(masks)), key=lambda i: -ratios[i])
    index = {masks[i]: i for i in order}
    k = space.elements
    out: list[tuple[int, ...]] = []

    cache: dict[int, list[int]] = {}

    def neighbours(i: int) -> list[int]:
        """The gears one transition from gear ``i`` with a lower ratio."""
        if i in cache:
            return cache[i]
        mask, res = masks[i], []
        for b in range(n_elements):
            if mask >> b & 1:
                rest = mask & ~(1 << b)
                for c in range(n_elements):
                    if c != b and not mask >> c & 1:
                        j = index.get(rest | 1 << c)
                        if j is not None and ratios[j] * (1 + RATIO_GAP) < ratios[i]:
                            res.append(j)
        cache[i] = res
        return res

    def finish(seq: list[int], union: int) -> None:
        inter = -1
        for i in seq:
            inter &= masks[i]
        if space.reverse:
            for r, rm in enumerate(reverse_masks):
                u = union | rm
                if _popcount(u) == k and inter & rm == 0:
                    out.append((*seq, r))
        elif _popcount(union) == k and inter == 0:
            out.append(tuple(seq))

    def grow(seq: list[int], union: int) -> None:
        if len(seq) == space.forward:
            finish(seq, union)
            return
        last = seq[-1]
        for j in neighbours(last):
            u = union | masks[j]
            if _popcount(u) <= k:
                seq.append(j)
                grow(seq, u)
                seq.pop()

    for i in order:
        grow([i], masks[i])
    return out


GEAR_SIZE, TOO_FEW_GEARS, NO_GEAR_LIST = "gear_size", "too_few_gears", "no_gear_list"
WHY = {GEAR_SIZE: "a gear of the layout would engage no element, or every element (its free "
                  "degrees of freedom less one is not between 1 and elements - 1)",
       TOO_FEW_GEARS: "the layout has fewer forward gears than wanted (or no reverse gear "
                      "when one is wanted) among all its possible elements",
       NO_GEAR_LIST: "no list of gears of the structure meets the rules (order, single "
                     "transitions, every element used, none in every gear)"}


def screen_layout(layout: Layout, space: Space, betas: Sequence[float],
                  why: list[str] | None = None,
                  images: Sequence[Sequence[int]] = ()) -> list[Candidate]:
    """Every candidate on one layout (labelled; duplicates are removed later). When the
    layout can have none, the reason (a key of ``WHY``) is appended to ``why``.

    With ``images`` (renumberings of the sets, :func:`~gearsym.synth.space.layout_orbits`),
    the candidates of every ``renumbered(layout, p)``, one reason per image without any:
    the subsets are screened once (which ones are gears is generic) and only the gears'
    ratios again at each image's set ratios (set ``i`` of ``layout`` gets ``betas[p[i]]``)."""
    images = list(images) or [tuple(range(len(layout.types)))]
    elements = possible_elements(layout)
    size = free_dof(layout, betas) - 1          # elements a gear engages (none redundant)
    if size < 1 or size >= space.elements or len(elements) < space.elements:
        if why is not None:
            why += [GEAR_SIZE] * len(images)
        return []
    subsets, ratio = gear_table(layout, elements, size, [betas[i] for i in images[0]])
    gear_rows = np.flatnonzero(np.isfinite(ratio))
    others = np.full((len(images) - 1, len(subsets)), np.nan)
    if len(images) > 1 and len(gear_rows):
        others[:, gear_rows] = ratios_of(layout, elements, subsets[gear_rows],
                                         np.array([[betas[i] for i in p] for p in images[1:]]))
    out: list[Candidate] = []
    for j, p in enumerate(images):
        if j:
            ratio = others[j - 1]
        found = _gear_lists(layout, space, elements, subsets, ratio)
        if isinstance(found, str):
            if why is not None:
                why.append(found)
            continue
        lay = renumbered(layout, p) if j else layout
        for es, gs, names, rs in found:
            out.append(Candidate(lay, es, gs, names, rs, tuple(betas)))
            if space.one_way:
                out += one_way_variants(out[-1], space.forward)
    return out


def friction(elements: Sequence[Element]) -> tuple[Element, ...]:
    """The elements with every one-way brake a friction brake (the structure it varies)."""
    return tuple(("B", a, b) if kind == "F" else (kind, a, b) for kind, a, b in elements)


def one_way_variants(c: Candidate, forward: int) -> list[Candidate]:
    """The candidate with each non-empty subset of its brakes that may be one-way
    (:func:`~gearsym.synth.screen.one_way_brakes`) made one-way brakes (kind ``F``)."""
    able = one_way_brakes(c.layout, c.elements, c.gears, forward, c.betas)
    out = []
    for n in range(1, len(able) + 1):
        for chosen in combinations(able, n):
            es = tuple(("F", a, b) if k in chosen else (kind, a, b)
                       for k, (kind, a, b) in enumerate(c.elements))
            out.append(Candidate(c.layout, es, c.gears, c.names, c.ratios, c.betas))
    return out


def _gear_lists(layout: Layout, space: Space, elements: Sequence[Element],
                subsets: np.ndarray, ratio: np.ndarray) -> list[tuple] | str:
    """The gear lists of one layout from its gear table: (elements used, gears, names,
    ratios) each, or the reason there are none to look for."""
    lo, hi = RATIO_LIMITS
    good = np.isfinite(ratio) & (np.abs(ratio) > lo) & (np.abs(ratio) < hi)
    fwd = [i for i in np.flatnonzero(good & (ratio > 0))]
    rev = [i for i in np.flatnonzero(good & (ratio < 0))]
    if len(fwd) < space.forward or (space.reverse and not rev):
        return TOO_FEW_GEARS
    index = [tuple(row) for row in subsets.tolist()]

    def mask(i: int) -> int:
        return sum(1 << x for x in index[i])

    fmasks = [mask(i) for i in fwd]
    fratios = [float(ratio[i]) for i in fwd]
    rmasks = [mask(i) for i in rev]
    out = []
    for chain in chains(fmasks, fratios, 0, space, rmasks, len(elements)):
        rows = [fwd[i] for i in chain[:space.forward]]
        gear_ratios = [fratios[i] for i in chain[:space.forward]]
        names = [str(j + 1) for j in range(space.forward)]
        if space.reverse:
            rows.append(rev[chain[-1]])
            gear_ratios.append(float(ratio[rev[chain[-1]]]))
            names.append("R")
        used = sorted({b for r in rows for b in index[r]})
        pos = {b: j for j, b in enumerate(used)}
        gears = tuple(tuple(pos[b] for b in index[r]) for r in rows)
        out.append((tuple(elements[b] for b in used), gears, tuple(names), tuple(gear_ratios)))
    return out


@dataclass(frozen=True)
class Plan:
    """The layouts to screen (one per class of set renumberings, with the renumberings of
    its class) and the gear subsets the screen will solve: the size of a run, known before
    it (``--max-subsets``)."""

    orbits: tuple[tuple[Layout, tuple[tuple[int, ...], ...]], ...]
    subsets: int            # gear subsets solved by a batched SVD (one per layout class)
    labelled_layouts: int


def plan(space: Space, betas: Sequence[float] | None = None) -> Plan:
    """The layouts of ``space`` and the count of gear subsets their screen solves."""
    betas = tuple(betas if betas is not None else DEFAULT_BETAS[:space.sets])
    orbits = tuple((lay, tuple(images)) for lay, images in layout_orbits(space))
    subsets = 0
    for lay, _ in orbits:
        size = free_dof(lay, betas) - 1
        if 1 <= size < space.elements:
            subsets += comb(len(possible_elements(lay)), size)
    return Plan(orbits, subsets, sum(len(images) for _, images in orbits))


def _reservoir(sample: list, seen: int, item, size: int, rng: np.random.Generator) -> None:
    """Keep a uniform sample of ``size`` items of a stream (``seen`` before this one)."""
    if len(sample) < size:
        sample.append(item)
    else:
        j = int(rng.integers(seen + 1))
        if j < size:
            sample[j] = item


def run(space: Space, betas: Sequence[float] | None = None,
        progress: Callable[[int, int, int], None] | None = None,
        verify: Callable[[Candidate, Candidate], bool] | None = None,
        layouts_plan: Plan | None = None, merge_sample: int = 0) -> Result:
    """Enumerate the space and count every stage (docs/synthesis.md, "Stages").

    ``verify(a, b)`` (optional) is asked for every pair merged as structurally equal, with
    ``a`` the kept representative; it must return True (``--verify-structure`` passes the
    networkx isomorphism). With ``merge_sample``, a uniform sample (fixed seed) of that many
    structural and as many kinematic merges, ``(kept, merged)``, is kept in the result for
    ``--verify-same``."""
    betas = tuple(betas if betas is not None else DEFAULT_BETAS[:space.sets])
    if len(betas) != space.sets:
        raise ValueError("one nominal ring/sun ratio per set")
    result = Result(space, betas)
    orbits = (layouts_plan or plan(space, betas)).orbits
    rng = np.random.default_rng(17)
    merges = 0
    raw = 0
    valid = 0
    labelled_structures = 0
    labelled = 0
    one_way = 0
    structures: set[tuple] = set()
    unique: dict[tuple, Candidate] = {}
    discarded = dict.fromkeys(WHY, 0)
    for n, (lay, images) in enumerate(orbits):
        here = comb(len(possible_elements(lay)), space.elements)
        raw += len(images) * here
        why: list[str] = []
        cands = screen_layout(lay, space, betas, why, images)
        valid += len(cands)
        one_way += sum(any(e[0] == "F" for e in c.elements) for c in cands)
        labelled_structures += len({(c.layout, friction(c.elements)) for c in cands})
        for c in cands:
            c.skey = structural_key(c.layout, c.elements, c.gears)
            kept = unique.get(c.skey)
            if kept is None:
                unique[c.skey] = c
                structures.add(structural_key(c.layout, c.elements))
            else:
                if verify is not None and not verify(kept, c):
                    raise AssertionError("structural key merged two non-isomorphic "
                                         "candidates")
                if merge_sample:
                    _reservoir(result.structural_merges, merges, (kept, c), merge_sample, rng)
                merges += 1
        for reason in why:
            discarded[reason] += here
        labelled += len(images)
        if progress is not None:
            progress(n + 1, len(orbits), valid)
    structural_merges, merges = merges, 0
    samples = sample_betas(space.types, KEY_SAMPLES)
    kinematic: dict[tuple, Candidate] = {}
    by_layout: dict[int, list[Candidate]] = {}
    for c in unique.values():
        by_layout.setdefault(id(c.layout), []).append(c)
    for cands in by_layout.values():
        keys = kinematic_keys(cands[0].layout, [(c.elements, c.gears) for c in cands], samples)
        for c, k in zip(cands, keys):
            c.kkey = k
    for key in sorted(unique):
        c = unique[key]
        kept = kinematic.setdefault(c.kkey, c)
        if kept is not c:
            if merge_sample:
                _reservoir(result.kinematic_merges, merges, (kept, c), merge_sample, rng)
            merges += 1
    result.counts = {
        "layouts": labelled,
        "layout_orbits": len(orbits),
        "raw": raw,
        "valid": valid,
        "valid_structures": labelled_structures,
        "structurally_unique": len(unique),
        "structurally_unique_structures": len(structures),
        "kinematically_unique": len(kinematic),
    }
    result.merges = {"structural": structural_merges, "kinematic": merges}
    if space.one_way:
        result.counts["one_way_variants"] = one_way
    discarded[NO_GEAR_LIST] = raw - discarded[GEAR_SIZE] - discarded[TOO_FEW_GEARS] \
        - labelled_structures
    result.discarded = discarded
    result.survivors = [kinematic[k] for k in sorted(kinematic, key=lambda k: kinematic[k].skey)]
    return result


def apply_targets(result: Result, targets) -> list[dict]:
    """Fit every survivor's set ratios to ``targets`` (a :class:`gearsym.synth.fit.Targets`;
    docs/synthesis.md, "Ratio targets"): those that meet them stay, with the fitted set
    ratios and their ratios there; the others go, each with its reason. Adds the count
    ``meeting_targets`` and the reasons' counts ``discarded_by_targets``; returns the
    rejected (per candidate: its gears' engaged elements, the reason, the violations and
    the ratios at its best fit)."""
    from .fit import WHY as FIT_WHY
    from .fit import fit

    kept, rejected = [], []
    reasons = dict.fromkeys(FIT_WHY, 0)
    for c in result.survivors:
        f = fit(c.layout, c.elements, c.gears, result.space.forward, result.space.reverse,
                targets)
        if f.met:
            c.betas, c.ratios = f.betas, f.ratios
            kept.append(c)
        else:
            reasons[f.reason] += 1
            rejected.append({**c.to_dict(), "reason": f.reason, "why": FIT_WHY[f.reason],
                             "violation": f.violation, "best_set_ratios": list(f.betas),
                             "best_ratios": list(f.ratios)})
    result.survivors = kept
    result.counts["meeting_targets"] = len(kept)
    result.discarded_by_targets = reasons
    return rejected
