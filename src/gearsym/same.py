"""``gearsym same A B``: whether two topology files are the same gearbox (issue 17, item 6;
docs/synthesis.md, "Same gearbox").

**Structurally**: the typed graphs of the two files (a node per planetary set typed simple or
double-pinion, per member typed sun, ring or carrier, per shaft typed by its role, the
housing, per fixed mesh, per element typed by its kind, per gear) are isomorphic, the
isomorphism (networkx VF2) being the mapping of shafts, sets, elements and gears. A friction
clutch's two sides are not told apart (swapping ``a`` and ``b`` flips the sign of its torque
and slip, not the gearbox); a one-way element's and a mesh's sides are.

**Dynamically** (what the no-jerk limits depend on): under a mapping of gears, elements and
parameters, every gear has the same ratio and every single-transition shift the same reduced
equations -- mass matrix M, damping matrix D, element matrix B (each element's column up to
the sign of its orientation) and the C-form's C1..C8 (paper, eq. ``eq:cform``; C3, C7 and
C4, C8 up to the same signs) -- each difference cancelled to zero exactly in SymPy. Candidate
mappings are the structural isomorphisms, then those of the *reduced* graphs, in which an
element engaged in every gear is fused away (a brake held in every gear puts its shaft on the
housing; a clutch engaged in every gear joins its shafts for good): a sun on the housing and
the same sun held by a brake engaged in every gear are the same gearbox dynamically.

This path imports SymPy (the derivation); the numeric path never imports this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .errors import GearsymError
from .symbolic.model import COEFFICIENTS, Analysis, analyze
from .symbolic.topology import HOUSING, Topology, load

MAX_MAPPINGS = 256          # isomorphisms tried per level (a symmetric gearbox has several)
_MEMBERS = ("sun", "ring", "carrier")
_HOUSING_NODE = ("housing",)


@dataclass
class _View:
    """A topology with its permanent elements (``fused``) fused away, or none fused."""

    top: Topology
    fused: tuple[str, ...]
    cls: dict[str | None, str | None] = field(default_factory=dict)   # shaft -> class label

    def node(self, shaft: str | None) -> tuple:
        c = self.cls.get(shaft, shaft) if shaft is not HOUSING else HOUSING
        return _HOUSING_NODE if c is HOUSING else ("shaft", c)


def permanent_elements(top: Topology) -> tuple[str, ...]:
    """The friction elements engaged in every gear of ``top`` (one-way elements excluded:
    their engagement depends on the direction of the slip)."""
    if not top.gears:
        return ()
    common = set(top.gears[0][1])
    for _, engaged in top.gears[1:]:
        common &= set(engaged)
    return tuple(e.name for e in top.elements if e.name in common and not e.one_way)


def _view(top: Topology, reduce: bool) -> _View:
    fused = permanent_elements(top) if reduce else ()
    parent: dict = {s.name: s.name for s in top.shafts}
    parent[HOUSING] = HOUSING

    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x

    for name in fused:
        e = top.element(name)
        ra, rb = find(e.a), find(e.b)
        if ra != rb:
            if rb is HOUSING:
                ra, rb = rb, ra
            parent[rb] = ra                   # the housing stays a root
    groups: dict = {}
    for s in top.shafts:
        groups.setdefault(find(s.name), []).append(s.name)
    cls: dict = {}
    for root, names in groups.items():
        label = HOUSING if root is HOUSING else "+".join(sorted(names))
        for n in names:
            cls[n] = label
    return _View(top, fused, cls)


def typed_graph(view: _View):
    """The typed graph of a (possibly reduced) topology: node attribute ``t``, edge
    attribute ``side`` (``a``/``b`` where the two sides differ, else empty)."""
    import networkx as nx

    top = view.top
    g = nx.Graph()
    g.add_node(_HOUSING_NODE, t="housing")
    roles: dict = {}
    for s in top.shafts:
        node = view.node(s.name)
        if node == _HOUSING_NODE:
            continue
        roles.setdefault(node, set())
        if s.role:
            roles[node].add(s.role)
    for node, r in roles.items():
        g.add_node(node, t="shaft:" + "+".join(sorted(r)))
    for p in top.planetary:
        g.add_node(("set", p.name), t=f"set:{p.type}")
        for m in _MEMBERS:
            g.add_node(("member", p.name, m), t=m)
            g.add_edge(("set", p.name), ("member", p.name, m), side="")
            g.add_edge(("member", p.name, m), view.node(getattr(p, m)), side="")
    for m in top.meshes:
        g.add_node(("mesh", m.index), t="mesh")
        g.add_edge(("mesh", m.index), view.node(m.a), side="a")
        g.add_edge(("mesh", m.index), view.node(m.b), side="b")
    for e in top.elements:
        if e.name in view.fused:
            continue
        node = ("element", e.name)
        g.add_node(node, t=e.kind)
        directed = e.one_way
        g.add_edge(node, view.node(e.a), side="a" if directed else "")
        g.add_edge(node, view.node(e.b), side="b" if directed else "")
    for gname, engaged in top.gears:
        g.add_node(("gear", gname), t="gear")
        for e in engaged:
            if e not in view.fused:
                g.add_edge(("gear", gname), ("element", e), side="")
    return g


def _isomorphisms(va: _View, vb: _View):
    from networkx.algorithms.isomorphism import GraphMatcher

    ga, gb = typed_graph(va), typed_graph(vb)
    gm = GraphMatcher(ga, gb, node_match=lambda x, y: x["t"] == y["t"],
                      edge_match=lambda x, y: x["side"] == y["side"])
    for n, iso in enumerate(gm.isomorphisms_iter()):
        if n >= MAX_MAPPINGS:
            return
        yield iso


@dataclass
class Mapping:
    """One mapping of file A onto file B."""

    shafts: dict[str, str]
    sets: dict[str, str]
    elements: dict[str, str]
    gears: dict[str, str]
    reversed: list[str]                  # A's clutches whose a and b sides are B's b and a
    fused: dict[str, list[str]]          # elements engaged in every gear, fused away
    parameters: dict[str, str] = field(default_factory=dict)    # A's -> B's (or a number)
    parameters_b: dict[str, str] = field(default_factory=dict)  # B's set to A's numbers

    def to_dict(self) -> dict:
        return {"shafts": self.shafts, "sets": self.sets, "elements": self.elements,
                "gears": self.gears, "reversed": self.reversed, "fused": self.fused,
                "parameters": self.parameters, "parameters_b": self.parameters_b}


def _label(view: _View, node: tuple) -> str:
    return "housing" if node == _HOUSING_NODE else node[1]


def _mapping(va: _View, vb: _View, iso: dict) -> Mapping:
    ta, tb = va.top, vb.top
    shafts, sets, elements, gears = {}, {}, {}, {}
    for x, y in iso.items():
        if x[0] == "shaft" or x == _HOUSING_NODE:
            shafts[_label(va, x)] = _label(vb, y)
        elif x[0] == "set":
            sets[x[1]] = y[1]
        elif x[0] == "element":
            elements[x[1]] = y[1]
        elif x[0] == "gear":
            gears[x[1]] = y[1]
    reversed_ = []
    for name, other in elements.items():
        e, f = ta.element(name), tb.element(other)
        if e.kind.endswith("clutch") and iso[va.node(e.a)] != vb.node(f.a):
            reversed_.append(name)
    shafts = {k: v for k, v in shafts.items() if not (k == "housing" and v == "housing")}
    return Mapping(shafts, sets, elements, gears, sorted(reversed_),
                   {"a": list(va.fused), "b": list(vb.fused)})


def _parameter_map(va: _View, vb: _View, iso: dict, m: Mapping
                   ) -> tuple[dict[sp.Symbol, sp.Expr], dict[sp.Symbol, sp.Expr]]:
    """Parameters of A onto those of B, and B's parameters set to numbers. Each pair of
    corresponding expressions (set ratios, shaft inertias and dampings of unfused shafts, mesh
    ratios, the final drive) that are two bare symbols maps A's onto B's; a bare symbol facing
    a number (a set given by its teeth, a massless shaft) is set to that number. The rest map
    by name. Conflicting pairs keep the first; the dynamic check then fails on the
    expressions themselves."""
    ta, tb = va.top, vb.top
    pairs = [(ta.final_drive, tb.final_drive)]
    for p in ta.planetary:
        q = next(x for x in tb.planetary if x.name == m.sets[p.name])
        pairs.append((p.ratio, q.ratio))
    for s in ta.shafts:
        node = va.node(s.name)
        if node == _HOUSING_NODE or "+" in node[1]:
            continue
        other = iso[node]
        if other != _HOUSING_NODE and "+" not in other[1]:
            t = tb.shaft(other[1])
            pairs += [(s.inertia, t.inertia), (s.damping, t.damping)]
    for mesh in ta.meshes:
        other = iso[("mesh", mesh.index)][1]
        pairs.append((mesh.ratio, next(x for x in tb.meshes if x.index == other).ratio))
    sa: dict = {}
    sb: dict = {}
    used = set()
    for x, y in pairs:
        x_sym, y_sym = isinstance(x, sp.Symbol), isinstance(y, sp.Symbol)
        if x_sym and y_sym and x not in sa and y not in used:
            sa[x] = y
            used.add(y)
        elif x_sym and y.is_number and x not in sa:
            sa[x] = y
        elif y_sym and x.is_number and y not in sb and y not in used:
            sb[y] = x
            used.add(y)
    for name, sym in ta.symbols.items():
        if sym not in sa and name in tb.symbols and tb.symbols[name] not in used:
            sa[sym] = tb.symbols[name]
            used.add(tb.symbols[name])
    return sa, sb


def _is_zero(e: sp.Expr) -> bool:
    """Whether a rational expression is identically zero: the numerator of its sum over one
    denominator, expanded (polynomial products only, no gcd), is the zero polynomial."""
    numer, _ = sp.fraction(sp.together(e))
    return sp.expand(numer) == 0


def _dynamic(aa: Analysis, ab: Analysis, m: Mapping, subs: dict, subs_b: dict
             ) -> str | None:
    """None when A's ratios and reduced equations equal B's under ``m``, ``subs`` (on A's
    parameters) and ``subs_b`` (B's parameters set to numbers), else the first difference,
    in words."""
    ta, tb = aa.topology, ab.topology

    def s(e: sp.Expr) -> sp.Expr:
        return sp.sympify(e).xreplace(subs)

    def _zero(e: sp.Expr) -> bool:
        return _is_zero(sp.sympify(e).xreplace(subs_b))

    if not _zero(s(ta.final_drive) - tb.final_drive):
        return "the final drives differ"
    ratios_b = {g.name: g.ratio for g in ab.gears}
    for g in aa.gears:
        if not _zero(s(g.ratio) - ratios_b[m.gears[g.name]]):
            return (f"gear {g.name} (B's {m.gears[g.name]}) has ratio {g.ratio}, B's "
                    f"{ratios_b[m.gears[g.name]]}")
    if len(aa.shifts) != len(ab.shifts):
        return "the files have different numbers of single-transition shifts"
    for name, sa in aa.shifts.items():
        a, b = name.split(":")
        other = f"{m.gears[a]}:{m.gears[b]}"
        sb = ab.shifts.get(other)
        if sb is None:
            return f"shift {name} has no counterpart {other} in B"
        if m.elements.get(sa.element_a) != sb.element_a \
                or m.elements.get(sa.element_b) != sb.element_b:
            return f"shift {name}: its elements do not map onto {other}'s"
        sign_a = -1 if sa.element_a in m.reversed else 1
        sign_b = -1 if sa.element_b in m.reversed else 1
        signs = {"C3": sign_a, "C7": sign_a, "C4": sign_b, "C8": sign_b}
        for label, x, y in (("mass matrix", sa.mass_matrix, sb.mass_matrix),
                            ("damping matrix", sa.damping_matrix, sb.damping_matrix)):
            if not all(_zero(s(x[i, j]) - y[i, j]) for i in range(2) for j in range(2)):
                return f"shift {name}: the {label} differs from {other}'s"
        for j, sign in enumerate((sign_a, sign_b)):
            if not all(_zero(sign * s(sa.element_matrix[i, j]) - sb.element_matrix[i, j])
                       for i in range(2)):
                return f"shift {name}: the element matrix differs from {other}'s"
        for c in COEFFICIENTS:
            if not _zero(signs.get(c, 1) * s(sa.coefficients[c]) - sb.coefficients[c]):
                return f"shift {name}: {c} differs from {other}'s"
    return None


def same(arch_a: str, arch_b: str) -> dict:
    """Whether the topologies ``arch_a`` and ``arch_b`` (files or built-in names) are the
    same gearbox: ``{"same": dynamic answer, "structure": structural answer, "mapping": the
    mapping of the dynamic answer (else of the structural one, else empty), "why": ...}``."""
    try:
        import networkx  # noqa: F401
    except ImportError:
        raise GearsymError("`gearsym same` needs networkx; install the synth extra: "
                           "pip install 'gearsym[synth]'.") from None
    ta, tb = load(arch_a), load(arch_b)
    analyses: list[Analysis] = []

    def derived() -> tuple[Analysis, Analysis]:
        if not analyses:
            analyses.extend((analyze(ta), analyze(tb)))
        return analyses[0], analyses[1]

    structure = False
    structural_mapping: Mapping | None = None
    why = "the typed graphs of sets, members, shafts, elements and gears are not isomorphic"
    if permanent_elements(ta) or permanent_elements(tb):
        why += ", even with the elements engaged in every gear fused away"
    for reduce in (False, True):
        va, vb = _view(ta, reduce), _view(tb, reduce)
        if reduce and not (va.fused or vb.fused):
            break
        for iso in _isomorphisms(va, vb):
            m = _mapping(va, vb, iso)
            if not reduce:
                structure = True
                structural_mapping = structural_mapping or m
            subs, subs_b = _parameter_map(va, vb, iso, m)
            m.parameters = {str(k): str(v) for k, v in subs.items()}
            m.parameters_b = {str(k): str(v) for k, v in subs_b.items()}
            reason = _dynamic(*derived(), m, subs, subs_b)
            if reason is None:
                return {"same": True, "structure": structure, "mapping": m.to_dict()}
            why = reason
    mapping = structural_mapping.to_dict() if structural_mapping else {}
    return {"same": False, "structure": structure, "mapping": mapping, "why": why}


__all__ = ["same", "permanent_elements", "typed_graph", "MAX_MAPPINGS"]
