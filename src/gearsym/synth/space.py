"""The search space of ``gearsym synth`` (docs/synthesis.md, "Search space").

A *layout* joins the members of the planetary sets into shafts, may put one shaft on the
housing, may add one free input shaft (a shaft that carries no set member, joined to the rest
by clutches only, as the Simpson three-speed's input is), and places the input and the output.
An *element* is a clutch between two shafts or a brake holding one shaft to the housing. A
*structure* is a layout with a set of elements; a *candidate* is a structure with its gears.

Everything here is combinatorics on labelled objects: sets are numbered ``0 .. n-1`` and a
member is ``(set, m)`` with ``m`` 0 for the sun, 1 the ring, 2 the carrier. Symmetry (the
numbering of the sets) is removed in :mod:`gearsym.synth.canonical`, and before the screen
by :func:`layout_orbits` (one layout per class of set renumberings, with its class's size).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import permutations

MEMBERS = ("sun", "ring", "carrier")
SIMPLE, DOUBLE = "simple", "double-pinion"

Member = tuple[int, int]


@dataclass(frozen=True)
class Space:
    """The options that bound the search (``gearsym synth --help``)."""

    types: tuple[str, ...]            # one per planetary set: SIMPLE or DOUBLE
    elements: int                     # shift elements per structure
    forward: int                      # forward gears wanted
    reverse: bool = False             # one reverse gear wanted too
    free_input: bool = True           # allow an input shaft that carries no set member
    housing: bool = True              # allow one shaft permanently on the housing
    one_way: bool = False             # also every variant with one-way brakes

    @property
    def sets(self) -> int:
        return len(self.types)


@dataclass(frozen=True)
class Layout:
    """Shafts as sets of members; ``housing`` the members fixed to the case.

    ``shafts[input]`` may be empty (the free input shaft); every other shaft carries at least
    one member. Shaft indices are positions in ``shafts``.
    """

    types: tuple[str, ...]
    shafts: tuple[frozenset[Member], ...]
    housing: frozenset[Member]
    input: int
    output: int

    def shaft_of(self, member: Member) -> int | None:
        """The index of the shaft carrying ``member``, None when it is on the housing."""
        for i, s in enumerate(self.shafts):
            if member in s:
                return i
        return None


# An element: ("C", a, b) a clutch between shafts a < b, ("B", a, -1) a brake on shaft a, or
# ("F", a, -1) a one-way brake on shaft a (only in the variants of ``Space.one_way``).
Element = tuple[str, int, int]


def member_partitions(n: int) -> Iterator[list[list[Member]]]:
    """Every partition of the 3n members into blocks holding at most one member of each set
    (two members of one set on one shaft would lock the set for good: it would be no set)."""
    members = [(i, m) for i in range(n) for m in range(3)]

    def place(k: int, blocks: list[list[Member]]) -> Iterator[list[list[Member]]]:
        if k == len(members):
            yield [list(b) for b in blocks]
            return
        mem = members[k]
        for b in blocks:
            if all(x[0] != mem[0] for x in b):
                b.append(mem)
                yield from place(k + 1, blocks)
                b.pop()
        blocks.append([mem])
        yield from place(k + 1, blocks)
        blocks.pop()

    yield from place(0, [])


def layouts(space: Space) -> Iterator[Layout]:
    """Every labelled layout of the space, in a fixed order (the counts are reproducible)."""
    for blocks in member_partitions(space.sets):
        choices: list[int | None] = [None]
        if space.housing:
            choices += list(range(len(blocks)))
        for h in choices:
            shafts = [frozenset(b) for i, b in enumerate(blocks) if i != h]
            housing = frozenset(blocks[h]) if h is not None else frozenset()
            member_shafts = len(shafts)
            extra = [False, True] if space.free_input else [False]
            for free in extra:
                all_shafts = tuple(shafts + [frozenset()]) if free else tuple(shafts)
                inputs = [member_shafts] if free else range(member_shafts)
                for i in inputs:
                    for o in range(member_shafts):  # the output carries a member
                        if o != i:
                            yield Layout(space.types, all_shafts, housing, i, o)


def possible_elements(layout: Layout) -> list[Element]:
    """Clutches between any two shafts (at most one per pair) and brakes on every shaft but
    the input and the output (a brake there would hold the motor or the wheels)."""
    s = len(layout.shafts)
    out: list[Element] = [("C", a, b) for a in range(s) for b in range(a + 1, s)]
    out += [("B", a, -1) for a in range(s) if a not in (layout.input, layout.output)]
    return out


def type_automorphisms(types: Sequence[str]) -> list[tuple[int, ...]]:
    """The renumberings ``p`` of the sets (set ``i`` becomes ``p[i]``) that keep every set's
    type: the symmetries of the labelled space."""
    return [p for p in permutations(range(len(types)))
            if all(types[p[i]] == types[i] for i in range(len(types)))]


def _layout_code(layout: Layout, perm: Sequence[int]) -> tuple:
    def shaft(i: int) -> tuple:
        return tuple(sorted((perm[a], m) for a, m in layout.shafts[i]))

    roles = (shaft(layout.input), shaft(layout.output))
    return (tuple(sorted(shaft(i) for i in range(len(layout.shafts)))), roles,
            tuple(sorted((perm[a], m) for a, m in layout.housing)))


def renumbered(layout: Layout, perm: Sequence[int]) -> Layout:
    """The layout with set ``i`` renumbered ``perm[i]`` (a type automorphism): the shafts keep
    their positions, so its elements and gears are those of ``layout``."""
    return Layout(layout.types,
                  tuple(frozenset((perm[a], m) for a, m in s) for s in layout.shafts),
                  frozenset((perm[a], m) for a, m in layout.housing),
                  layout.input, layout.output)


def layout_orbits(space: Space) -> Iterator[tuple[Layout, list[tuple[int, ...]]]]:
    """One layout per class of the labelled layouts under the renumberings of same-type sets
    (the least-coded one), with one renumbering per labelled layout of its class (the
    identity first): the class is ``[renumbered(layout, p) for p in images]``."""
    perms = type_automorphisms(space.types)
    for lay in layouts(space):
        images: dict[tuple, tuple[int, ...]] = {}
        for p in perms:
            images.setdefault(_layout_code(lay, p), p)
        if _layout_code(lay, perms[0]) == min(images):     # perms[0] is the identity
            yield lay, list(images.values())
