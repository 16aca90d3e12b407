"""The synthesis pipeline: enumerate, screen, remove duplicates, count every stage
(docs/synthesis.md). Numeric only: no SymPy is imported here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from math import comb

import numpy as np

from .canonical import kinematic_key, sample_betas, structural_key
from .screen import free_dof, gear_table
from .space import Element, Layout, Space, layouts, possible_elements

DEFAULT_BETAS = (2.13, 2.87, 3.41)   # nominal ring/sun ratios of sets 1, 2, 3
RATIO_GAP = 1e-6                     # consecutive forward ratios differ by more (relative)
RATIO_LIMITS = (1e-6, 1e6)           # |ratio| outside: numerically a held input or output
KEY_SAMPLES = 3                      # generic points of the kinematic key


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
    """``C1``, ``C2``, ... for clutches and ``B1``, ... for brakes, by position."""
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
                  why: list[str] | None = None) -> list[Candidate]:
    """Every candidate on one layout (labelled; duplicates are removed later). When the
    layout can have none, the reason (a key of ``WHY``) is appended to ``why``."""
    elements = possible_elements(layout)
    size = free_dof(layout, betas) - 1          # elements a gear engages (none redundant)
    if size < 1 or size >= space.elements or len(elements) < space.elements:
        if why is not None:
            why.append(GEAR_SIZE)
        return []
    subsets, ratio = gear_table(layout, elements, size, betas)
    lo, hi = RATIO_LIMITS
    good = np.isfinite(ratio) & (np.abs(ratio) > lo) & (np.abs(ratio) < hi)
    masks_all = [sum(1 << int(x) for x in row) for row in subsets]
    fwd = [i for i in np.flatnonzero(good & (ratio > 0))]
    rev = [i for i in np.flatnonzero(good & (ratio < 0))]
    if len(fwd) < space.forward or (space.reverse and not rev):
        if why is not None:
            why.append(TOO_FEW_GEARS)
        return []
    fmasks = [masks_all[i] for i in fwd]
    fratios = [float(ratio[i]) for i in fwd]
    rmasks = [masks_all[i] for i in rev]
    out = []
    for chain in chains(fmasks, fratios, size, space, rmasks, len(elements)):
        gear_masks = [fmasks[i] for i in chain[:space.forward]]
        gear_ratios = [fratios[i] for i in chain[:space.forward]]
        names = [str(j + 1) for j in range(space.forward)]
        if space.reverse:
            gear_masks.append(rmasks[chain[-1]])
            gear_ratios.append(float(ratio[rev[chain[-1]]]))
            names.append("R")
        union = 0
        for m in gear_masks:
            union |= m
        used = [b for b in range(len(elements)) if union >> b & 1]
        pos = {b: j for j, b in enumerate(used)}
        gears = tuple(tuple(pos[b] for b in used if m >> b & 1) for m in gear_masks)
        out.append(Candidate(layout, tuple(elements[b] for b in used), gears, tuple(names),
                             tuple(gear_ratios), tuple(betas)))
    return out


def run(space: Space, betas: Sequence[float] | None = None,
        progress: Callable[[int, int, int], None] | None = None,
        verify: Callable[[Candidate, Candidate], bool] | None = None) -> Result:
    """Enumerate the space and count every stage (docs/synthesis.md, "Stages").

    ``verify(a, b)`` (optional) is asked for every pair merged as structurally equal, with
    ``a`` the kept representative; it must return True (``--verify-structure`` passes the
    networkx isomorphism)."""
    betas = tuple(betas if betas is not None else DEFAULT_BETAS[:space.sets])
    if len(betas) != space.sets:
        raise ValueError("one nominal ring/sun ratio per set")
    result = Result(space, betas)
    all_layouts = list(layouts(space))
    raw = 0
    valid = 0
    structures: set[tuple] = set()
    labelled_structures: set[tuple] = set()
    unique: dict[tuple, Candidate] = {}
    discarded = dict.fromkeys(WHY, 0)
    for n, lay in enumerate(all_layouts):
        elements = possible_elements(lay)
        here = comb(len(elements), space.elements)
        raw += here
        why: list[str] = []
        for c in screen_layout(lay, space, betas, why):
            valid += 1
            labelled_structures.add((n, c.elements))
            c.skey = structural_key(c.layout, c.elements, c.gears)
            kept = unique.get(c.skey)
            if kept is None:
                unique[c.skey] = c
                structures.add(structural_key(c.layout, c.elements))
            elif verify is not None and not verify(kept, c):
                raise AssertionError("structural key merged two non-isomorphic candidates")
        if why:
            discarded[why[0]] += here
        if progress is not None:
            progress(n + 1, len(all_layouts), valid)
    samples = sample_betas(space.types, KEY_SAMPLES)
    kinematic: dict[tuple, Candidate] = {}
    for key in sorted(unique):
        c = unique[key]
        c.kkey = kinematic_key(c.layout, c.elements, c.gears, samples)
        kinematic.setdefault(c.kkey, c)
    result.counts = {
        "layouts": len(all_layouts),
        "raw": raw,
        "valid": valid,
        "valid_structures": len(labelled_structures),
        "structurally_unique": len(unique),
        "structurally_unique_structures": len(structures),
        "kinematically_unique": len(kinematic),
    }
    discarded[NO_GEAR_LIST] = raw - discarded[GEAR_SIZE] - discarded[TOO_FEW_GEARS] \
        - len(labelled_structures)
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
