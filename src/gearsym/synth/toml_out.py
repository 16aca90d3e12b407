"""A survivor as a topology file (docs/topology-format.md) that every command reads."""

from __future__ import annotations

from .run import Candidate, element_name
from .space import MEMBERS

INERTIA_IN, INERTIA_OUT, INERTIA_SHAFT = 0.3, 0.05, 0.01   # kg m^2, defaults to edit
DAMPING_IN, DAMPING_OUT = 0.02, 0.04                       # N m s/rad


def shaft_names(c: Candidate) -> list[str]:
    """``input``, ``output``, and for the others their members (``sun1_ring2``: the sun of
    P1 and the ring of P2)."""
    lay = c.layout
    names = []
    for i, members in enumerate(lay.shafts):
        if i == lay.input:
            names.append("input")
        elif i == lay.output:
            names.append("output")
        else:
            names.append("_".join(f"{MEMBERS[m]}{a + 1}" for a, m in sorted(members)))
    return names


def to_toml(c: Candidate, name: str, note: str = "") -> str:
    """The text of the topology file of candidate ``c`` (set ratios at their nominal values,
    every shaft with inertia so each shift's reduced mass matrix is positive definite)."""
    lay = c.layout
    names = shaft_names(c)
    lines = [f"# Written by gearsym synth{': ' + note if note else ''}.",
             f'name = "{name}"',
             f'title = "Synthesized: {len(lay.types)} planetary set(s), '
             f'{len(c.elements)} shift elements"',
             'final_drive = "i_fd"', "", "[parameters]",
             f"I_m = {INERTIA_IN}", f"I_out = {INERTIA_OUT}",
             f"c_m = {DAMPING_IN}", f"c_o = {DAMPING_OUT}", "i_fd = 1"]
    lines += [f"I_{n} = {INERTIA_SHAFT}" for i, n in enumerate(names)
              if i not in (lay.input, lay.output)]
    lines += [f"beta{i + 1} = {b!r}" for i, b in enumerate(c.betas)]
    lines += ["", "[shafts]"]
    for i, n in enumerate(names):
        members = ", ".join(f"{MEMBERS[m]} of P{a + 1}" for a, m in sorted(lay.shafts[i]))
        comment = f"   # {members}" if members else "   # carries no set member"
        if i == lay.input:
            lines.append('input = { inertia = "I_m", damping = "c_m", role = "input" }'
                         + comment)
        elif i == lay.output:
            lines.append('output = { inertia = "I_out", damping = "c_o", role = "output" }'
                         + comment)
        else:
            lines.append(f'{n} = {{ inertia = "I_{n}" }}' + comment)
    for a, kind in enumerate(lay.types):
        lines += ["", "[[planetary]]", f'name = "P{a + 1}"', f'type = "{kind}"']
        for m, member in enumerate(MEMBERS):
            s = lay.shaft_of((a, m))
            lines.append(f'{member} = "{"housing" if s is None else names[s]}"')
        lines.append(f'ratio = "beta{a + 1}"')
    lines += ["", "[elements]"]
    for k, (kind, x, y) in enumerate(c.elements):
        if kind == "C":
            lines.append(f'{element_name(c, k)} = {{ kind = "clutch", a = "{names[x]}", '
                         f'b = "{names[y]}" }}')
        else:
            brake = "one-way-brake" if kind == "F" else "brake"
            lines.append(f'{element_name(c, k)} = {{ kind = "{brake}", shaft = "{names[x]}" }}')
    lines += ["", "[gears]"]
    for gname, gear, r in zip(c.names, c.gears, c.ratios):
        engaged = ", ".join(f'"{element_name(c, k)}"' for k in gear)
        lines.append(f'{gname} = [{engaged}]   # ratio {r:.6g}')
    return "\n".join(lines) + "\n"
