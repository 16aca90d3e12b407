"""Closed forms for people: the C-form with a shared denominator, names as the paper sets them,
long sums broken over lines (``gearsym coeffs``/``equations``).

Names go through SymPy's ``LatexPrinter(symbol_names=...)``, never string replacement:
``I_out`` -> ``I_\\mathrm{out}``, ``beta1`` -> ``\\beta_1``, ``c_m`` -> ``c_\\mathrm{m}``,
``w_in`` -> ``\\omega_\\mathrm{in}``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import sympy as sp
from sympy.printing.latex import LatexPrinter

from .model import ShiftModel, T_m, T_o, X, Y, w_in, w_out

DELTA = sp.Symbol("Delta", real=True)
GREEK = frozenset({
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega"})
_GREEK_WORD = re.compile("|".join(sorted(GREEK, key=len, reverse=True)))
_NAME = re.compile(r"([A-Za-z]+?)(\d*)(?:_(\w+))?\Z")
TEXT_WIDTH = 96     # characters of a text line
LATEX_WIDTH = 46    # typeset characters per LaTeX line (fits an 11pt article's text width)


def latex_name(name: str) -> str:
    """A parameter name as the paper typesets it: ``beta1`` -> ``\\beta_1``, ``I_out`` ->
    ``I_\\mathrm{out}``, ``T_B1`` -> ``T_\\mathrm{B1}``, ``w_in`` -> ``\\omega_\\mathrm{in}``."""
    m = _NAME.match(name)
    if not m:
        return rf"\mathit{{{name}}}"
    base, digits, sub = m.groups()
    if base == "w" and sub:
        base = "omega"
    head = f"\\{base}" if base in GREEK else base
    parts = [digits] if digits else []
    if sub:
        parts.append(sub if sub.isdigit() else rf"\mathrm{{{sub}}}")
    return head + (f"_{{{''.join(parts)}}}" if parts and len(''.join(parts)) > 1
                   else f"_{''.join(parts)}" if parts else "")


def symbol_names(sm: ShiftModel) -> dict[sp.Symbol, str]:
    """LaTeX for every symbol a shift's closed forms may contain."""
    syms = list(sm.topology.symbols.values()) + [w_in, w_out, T_m, T_o, sm.T_A, sm.T_B]
    names = {s: latex_name(s.name) for s in syms}
    names.update({X: "X", Y: "Y", DELTA: r"\Delta"})
    return names


def to_latex(expr: sp.Expr, names: dict[sp.Symbol, str]) -> str:
    return LatexPrinter({"symbol_names": names}).doprint(expr)


def _terms(expr: sp.Expr) -> tuple[sp.Expr, list[sp.Expr]]:
    """``expr`` as ``factor * (t1 + t2 + ...)``, the sum its longest Add factor (or itself)."""
    if expr.is_Add:
        return sp.Integer(1), list(expr.as_ordered_terms())
    if expr.is_Mul:
        adds = [f for f in expr.args if f.is_Add]
        if adds:
            longest = max(adds, key=lambda f: len(str(f)))
            return expr / longest, list(longest.as_ordered_terms())
    return expr, []


def _visual(expr: sp.Expr) -> int:
    """About how many characters wide ``expr`` typesets (``beta1**2`` ~ 3)."""
    text = str(expr).replace("**", "").replace("*", "").replace("_", "")
    return len(_GREEK_WORD.sub("x", text))


def _chunks(terms: list[sp.Expr], width: int, size=lambda t: len(str(t))) -> list[list]:
    lines: list[list[sp.Expr]] = [[]]
    used = 0
    for term in terms:
        size_ = size(term) + 3
        if lines[-1] and used + size_ > width:
            lines.append([])
            used = 0
        lines[-1].append(term)
        used += size_
    return lines


def _signed(term: sp.Expr, show, first: bool) -> str:
    negative = term.could_extract_minus_sign()
    body = show(-term if negative else term)
    if first:
        return f"-{body}" if negative else body
    return f" - {body}" if negative else f" + {body}"


def latex_lines(expr: sp.Expr, names: dict[sp.Symbol, str], over: sp.Expr | None = None,
                width: int = LATEX_WIDTH) -> list[str]:
    """``expr`` (divided by ``over``) as LaTeX lines, a long sum split at its top-level signs.

    Lines after the first start with ``&\\quad`` for an ``align`` environment."""
    show = lambda e: to_latex(e, names)  # noqa: E731
    factor, terms = _terms(expr)
    whole = expr if over is None else expr / over
    if not terms or _visual(whole) <= width:
        return [show(whole)]
    lead = factor if over is None else factor / over
    lead_tex = "" if lead == 1 else "-" if lead == -1 else show(lead)
    bracket = factor != 1 or over is not None
    rows = []
    for i, chunk in enumerate(_chunks(terms, width - _visual(lead) // 2, _visual)):
        rows.append("".join(_signed(t, show, i == 0 and j == 0)
                            for j, t in enumerate(chunk)).strip())
    if bracket:
        rows[0] = rf"{lead_tex}\Bigl({rows[0]}"
        rows[-1] = rf"{rows[-1]}\Bigr)"
    return [rows[0]] + [rf"&\quad {r}" for r in rows[1:]]


def text_lines(expr: sp.Expr, width: int = TEXT_WIDTH) -> list[str]:
    """``str(expr)``, a long sum split at top-level signs into lines of ``width``."""
    factor, terms = _terms(expr)
    if not terms or len(str(expr)) <= width - 16:
        return [str(expr)]
    rows = ["".join(_signed(t, str, i == 0 and j == 0) for j, t in enumerate(chunk)).strip()
            for i, chunk in enumerate(_chunks(terms, width - 16 - len(str(factor))))]
    if factor != 1:
        rows[0] = f"{factor}*({rows[0]}" if factor != -1 else f"-({rows[0]}"
        rows[-1] += ")"
    return rows


def common_denominator(coefficients: dict[str, sp.Expr]) -> sp.Expr | None:
    """The denominator all non-zero coefficients share, if they share one (and it is not 1)."""
    dens = {sp.fraction(c)[1] for c in coefficients.values() if c != 0}
    if len(dens) == 1:
        (den,) = dens
        if den != 1:
            return den
    return None


#: The C-form's slots for the two element torques: names no element's torque can have
#: (an element's torque is ``T_<element>``, and ``off``/``on`` are no elements' names in
#: the paper's or any built-in's topology; an element named so still reads apart, since the
#: element's own name is printed beside the slot).
SLOT_A, SLOT_B = "T_off", "T_on"


@dataclass(frozen=True)
class Meaning:
    """What the C-form's X, Y and its slots T_off (off-going), T_on (on-coming) stand for in
    one shift."""

    X: sp.Expr
    Y: sp.Expr
    damped_intermediate: tuple[str, ...]
    T_A: str
    T_B: str
    paper_T_A: str
    paper_T_B: str


def paper_names(gear_a: str, gear_b: str) -> tuple[str, str]:
    """The paper's names of the off-going and on-coming torques (Eq:DBTcom1-2): T_1 is the
    element of gear 1 and T_2 of gear 2, in either direction. Between two other numbered
    gears the lower gear's element plays T_1's role and the higher's T_2's (shown as
    ``(T_1)``); between gears not both numbered (e.g. R) the paper has no name (``-``)."""
    if (gear_a, gear_b) in (("1", "2"), ("2", "1")):
        return f"T_{gear_a}", f"T_{gear_b}"
    if gear_a.isdigit() and gear_b.isdigit() and int(gear_a) != int(gear_b):
        low = int(gear_a) < int(gear_b)
        return ("(T_1)", "(T_2)") if low else ("(T_2)", "(T_1)")
    return "-", "-"


def meaning(sm: ShiftModel) -> Meaning:
    """X and Y of this shift (with a damped intermediate shaft they gain its terms) and the
    elements the slots T_off, T_on belong to, with the paper's names (:func:`paper_names`)."""
    x, y = sm.xy()
    top = sm.topology
    damped = tuple(s.name for s in top.shafts
                   if s is not top.input and s is not top.output and s.damping != 0)
    pa, pb = paper_names(sm.gear_a, sm.gear_b)
    return Meaning(x, y, damped, str(sm.T_A), str(sm.T_B), pa, pb)


def _paper(name: str) -> str:
    """``the paper's T_1``, ``in the role of the paper's T_1`` or nothing."""
    if name == "-":
        return ""
    if name.startswith("("):
        return f", in the role of the paper's {name.strip('()')}"
    return f", the paper's {name}"


def describe_text(sm: ShiftModel) -> list[str]:
    """The C-form's header lines for the text output."""
    top = sm.topology
    mn = meaning(sm)
    lines = [
        f"{top.name}, shift {sm.name}: {sm.element_a} off-going, {sm.element_b} on-coming"
        + (f", {', '.join(sm.common)} locked" if sm.common else ""),
        f"  {SLOT_A} = {mn.T_A} ({sm.element_a}{_paper(mn.paper_T_A)}), "
        f"{SLOT_B} = {mn.T_B} ({sm.element_b}{_paper(mn.paper_T_B)})",
        f"  {top.input.inertia}*w_in'  = C1*X + C2*Y + C3*{SLOT_A} + C4*{SLOT_B}",
        f"  {top.output.inertia}*w_out' = C5*X + C6*Y + C7*{SLOT_A} + C8*{SLOT_B}",
        f"  X = {mn.X}",
        f"  Y = {mn.Y}",
    ]
    if mn.damped_intermediate:
        lines.append(f"  (X and Y include the damping of {', '.join(mn.damped_intermediate)}, "
                     "an intermediate shaft)")
    return lines


def coefficients_text(sm: ShiftModel, value=None) -> str:
    """C1..C8 as text, the shared denominator printed once as ``Delta``; ``value(expr)`` adds
    each number."""
    C = sm.coefficients
    out = describe_text(sm)
    den = common_denominator(C)
    cont = "      "
    if den is not None:
        out.append("with the common denominator")
        rows = text_lines(den)
        out.append(f"  Delta = {rows[0]}")
        out += [f"{cont}{r}" for r in rows[1:]]
        if value is not None and not den.is_number:
            out.append(f"    = {value(den):.6g}")
    for k, v in C.items():
        if den is not None and v != 0:
            num = sp.fraction(v)[0]
            rows = text_lines(num)
            rows = ([f"({rows[0]})/Delta"] if len(rows) == 1
                    else [f"({rows[0]}"] + rows[1:-1] + [f"{rows[-1]})/Delta"])
        else:
            rows = text_lines(v)
        out.append(f"{k} = {rows[0]}")
        out += [f"{cont}{r}" for r in rows[1:]]
        if value is not None and not v.is_number:  # "C1 = 1" needs no "= 1" below it
            out.append(f"    = {value(v):.6g}")
    return "\n".join(out)


def coefficients_latex(sm: ShiftModel, note: str = "") -> str:
    """C1..C8 in an amsmath ``align`` (shared denominator as ``\\Delta``), with what X, Y,
    T_off and T_on are; ``note`` (e.g. the substitutions made) goes in a comment line."""
    names = symbol_names(sm)
    top = sm.topology
    mn = meaning(sm)
    C = sm.coefficients
    den = common_denominator(C)
    tex = lambda e: to_latex(e, names)  # noqa: E731
    rows: list[tuple[str, list[str]]] = []
    i_in, i_out = tex(top.input.inertia), tex(top.output.inertia)
    rows.append((rf"{i_in}\,\dot{{\omega}}_\mathrm{{in}}",
                 [r"C_1 X + C_2 Y + C_3 T_\mathrm{off} + C_4 T_\mathrm{on}"]))
    rows.append((rf"{i_out}\,\dot{{\omega}}_\mathrm{{out}}",
                 [r"C_5 X + C_6 Y + C_7 T_\mathrm{off} + C_8 T_\mathrm{on}"]))
    rows.append(("X", latex_lines(mn.X, names)))
    rows.append(("Y", latex_lines(mn.Y, names)))
    if den is not None:
        rows.append((r"\Delta", latex_lines(den, names)))
    for k, v in C.items():
        if den is not None and v != 0:
            body = latex_lines(sp.fraction(v)[0], names, over=DELTA)
        else:
            body = latex_lines(v, names)
        rows.append((f"C_{{{k[1:]}}}", body))
    lines = [f"% {top.name}, shift {sm.name}: T_off = {tex(sm.T_A)} ({sm.element_a} off-going"
             f"{_paper(mn.paper_T_A)}), T_on = {tex(sm.T_B)} ({sm.element_b} on-coming"
             f"{_paper(mn.paper_T_B)})"]
    if mn.damped_intermediate:
        lines.append(f"% X and Y include the damping of {', '.join(mn.damped_intermediate)}")
    if note:
        lines.append(f"% {note}")
    lines.append(r"{\allowdisplaybreaks  % a long align may cross a page (amsmath)")
    lines.append(r"\begin{align}")
    for n, (lhs, body) in enumerate(rows):
        end = "" if n == len(rows) - 1 else r" \\"
        if len(body) == 1:
            lines.append(f"  {lhs} &= {body[0]}{end}")
            continue
        lines.append(f"  {lhs} &= {body[0]} \\nonumber \\\\")
        for b in body[1:-1]:
            lines.append(f"  {b} \\nonumber \\\\")
        lines.append(f"  {body[-1]}{end}")
    lines.append(r"\end{align}}")
    return "\n".join(lines)


def coefficients_json(sm: ShiftModel, value) -> dict:
    """C1..C8 (each full form, LaTeX and value), the shared denominator, X and Y."""
    names = symbol_names(sm)
    mn = meaning(sm)
    den = common_denominator(sm.coefficients)
    return {
        "coefficients": {k: {"expr": str(v), "latex": to_latex(v, names), "value": value(v)}
                         for k, v in sm.coefficients.items()},
        "common_denominator": None if den is None else {
            "expr": str(den), "latex": to_latex(den, names), "value": value(den),
            "numerators": {k: str(sp.fraction(v)[0]) for k, v in sm.coefficients.items()}},
        "X": {"expr": str(mn.X), "latex": to_latex(mn.X, names)},
        "Y": {"expr": str(mn.Y), "latex": to_latex(mn.Y, names)},
        "damped_intermediate_shafts": list(mn.damped_intermediate),
        "T_A": {"symbol": mn.T_A, "element": sm.element_a, "paper": mn.paper_T_A,
                "slot": SLOT_A},
        "T_B": {"symbol": mn.T_B, "element": sm.element_b, "paper": mn.paper_T_B,
                "slot": SLOT_B},
    }
