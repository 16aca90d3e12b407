"""Safe expressions: topology text to SymPy through a whitelist over Python's ``ast``.

Nothing from a file ever reaches ``eval``, ``sympify`` or ``parse_expr``. Only numbers,
declared parameter names, ``+ - * /``, ``**`` (integer exponents) and parentheses are
accepted; numbers are read exactly (``0.05`` becomes ``1/20``) so derivations stay rational
and reproducible. Every expression is bounded before anything expands it: numbers of at most
``MAX_DIGITS`` digits, total degree at most ``MAX_DEGREE`` and at most ``MAX_TERMS`` terms
once brought over a common denominator, so a small file cannot make the derivation hang.
"""

from __future__ import annotations

import ast
import keyword
import re
from collections.abc import Mapping
from math import comb

import sympy as sp

from ..errors import GearsymError

MAX_NAME = 64  # characters of a name: it becomes a file name and C and Python identifiers
IDENTIFIER = re.compile(rf"[A-Za-z][A-Za-z0-9_]{{0,{MAX_NAME - 1}}}\Z")
_NAME = re.compile(r"(?<![\w.])[A-Za-z_]\w*")  # a name token, not a digit run's tail
MAX_LENGTH = 500
MAX_DIGITS = 40  # decimal digits of a number's numerator or denominator
MAX_EXPONENT = 16
MAX_DEGREE = 16  # total degree of an expression's numerator and denominator together
MAX_TERMS = 256  # terms of its numerator or denominator, once expanded
_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)


def exact_number(value: int | float, context: str) -> sp.Rational:
    """An exact rational from a TOML or command-line number (a float as its shortest repr),
    of at most ``MAX_DIGITS`` digits; ``context`` names file and key for the error. SymPy
    raises ``TypeError`` for inf and nan."""
    if isinstance(value, bool):
        raise GearsymError(f"{context}: expected a number, got the boolean {value!r}.")
    if isinstance(value, int):
        if abs(value) >= 10**MAX_DIGITS:
            raise GearsymError(f"{context}: {_digits(value)}")
        return sp.Integer(value)
    return bounded_number(sp.Rational(repr(value)), context, value)


def _digits(shown: object) -> str:
    text = repr(shown)
    if len(text) > 60:
        text = f"{text[:20]}... ({len(text)} characters)"
    return (f"{text} has more than {MAX_DIGITS} digits (numerator or denominator); "
            "give it in units that keep it smaller.")


def bounded_number(number: sp.Rational, context: str, shown: object) -> sp.Rational:
    """``number``, if its numerator and denominator have at most ``MAX_DIGITS`` digits."""
    if max(abs(number.p), number.q) >= 10**MAX_DIGITS:
        raise GearsymError(f"{context}: {_digits(shown)}")
    return number


def size(e: sp.Expr) -> tuple[int, int, int, int]:
    """Upper bounds on (degree of the numerator, of the denominator, terms of the
    numerator, of the denominator) of ``e`` over a common denominator, expanded; found
    from the unexpanded tree, so they cost nothing however large they are."""
    if not (e.is_Add or e.is_Mul or e.is_Pow):
        return (1 if e.is_Symbol else 0), 0, 1, 1
    if e.is_Pow:  # integer exponents only (see parse_expression)
        dn, dd, tn, td = size(e.base)
        n = int(e.exp)
        if n < 0:
            dn, dd, tn, td, n = dd, dn, td, tn, -n
        return n * dn, n * dd, comb(tn + n - 1, n), comb(td + n - 1, n)
    parts = [size(a) for a in e.args]
    dd = sum(p[1] for p in parts)
    td = 1
    for p in parts:
        td *= p[3]
    if e.is_Mul:
        tn = 1
        for p in parts:
            tn *= p[2]
        return sum(p[0] for p in parts), dd, tn, td
    # a/b + c/d = (a d + c b) / (b d): each numerator times the other denominators
    return (max(p[0] + dd - p[1] for p in parts), dd,
            sum(p[2] * td // p[3] for p in parts), td)


def parse_expression(
    text: object, symbols: Mapping[str, sp.Symbol], context: str
) -> sp.Expr:
    """Parse ``text`` (a TOML string or number) into a SymPy expression.

    ``symbols`` maps the declared parameter names to their SymPy symbols; ``context``
    names the file and key for the error message.
    """
    if isinstance(text, bool):
        raise GearsymError(f"{context}: expected an expression, got the boolean {text!r}.")
    if isinstance(text, (int, float)):
        return exact_number(text, context)
    if not isinstance(text, str):
        raise GearsymError(f"{context}: expected an expression string, got {text!r}.")
    if len(text) > MAX_LENGTH:
        raise GearsymError(f"{context}: expression longer than {MAX_LENGTH} characters.")
    odd = next((c for c in text if not (" " <= c <= "~" or c in "\t\n")), None)
    if odd is not None:  # Python folds fullwidth and other letters (NFKC): names are ASCII
        raise GearsymError(f"{context}: {text!r} holds the character {odd!r} "
                           f"(U+{ord(odd):04X}); an expression is ASCII: numbers, parameter "
                           "names (ASCII identifiers), + - * / ** and parentheses.")
    # A declared parameter may be a Python keyword (``lambda``): hand ast an alias for it.
    # An alias starts with "_", which no declared name does; one typed in the text stays
    # undeclared.
    typed = set(_NAME.findall(text))
    aliases = {f"_kw_{n}": symbols[n] for n in symbols
               if keyword.iskeyword(n) and f"_kw_{n}" not in typed}
    code = _NAME.sub(lambda m: f"_kw_{m[0]}" if f"_kw_{m[0]}" in aliases else m[0], text)
    try:
        tree = ast.parse(code.strip(), mode="eval")
    except (SyntaxError, RecursionError):  # RecursionError: parentheses nested too deep
        raise GearsymError(f"{context}: {text!r} is not a valid expression.") from None
    where = f"{context}: {text!r}"

    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return exact_number(node.value, f"{where}: a number in it")
        if isinstance(node, ast.Name):
            if node.id in aliases:
                return aliases[node.id]
            if node.id not in symbols:
                known = ", ".join(sorted(symbols)) or "none"
                raise GearsymError(
                    f"{where} uses '{node.id}', which is not declared in [parameters] "
                    f"(declared: {known})."
                )
            return symbols[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            operand = build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp) and isinstance(node.op, _BINOPS):
            return bounded(binop(node.op, build(node.left), build(node.right)))
        raise GearsymError(
            f"{where} is not allowed; expressions may contain only numbers, "
            "declared parameter names, + - * / ** and parentheses."
        )

    def binop(op: ast.operator, left: sp.Expr, right: sp.Expr) -> sp.Expr:
        if isinstance(op, ast.Add):
            return left + right
        if isinstance(op, ast.Sub):
            return left - right
        if isinstance(op, ast.Mult):
            return left * right
        if isinstance(op, ast.Div):
            if right == 0:
                raise GearsymError(f"{where} divides by zero.")
            return left / right
        if not (right.is_Integer and abs(right) <= MAX_EXPONENT):
            raise GearsymError(f"{where}: an exponent must be an integer between "
                               f"-{MAX_EXPONENT} and {MAX_EXPONENT}.")
        if left == 0 and right < 0:
            raise GearsymError(f"{where} divides by zero.")
        return left**right  # both bounded: at most MAX_EXPONENT * MAX_DIGITS digits

    def bounded(e: sp.Expr) -> sp.Expr:
        for number in e.atoms(sp.Rational):
            bounded_number(number, f"{where}: a number in it", number)
        deg_num, deg_den, terms_num, terms_den = size(e)
        if deg_num + deg_den > MAX_DEGREE:
            raise GearsymError(f"{where}: its degree is above {MAX_DEGREE}.")
        if max(terms_num, terms_den) > MAX_TERMS:
            raise GearsymError(f"{where}: expanded, it would have more than {MAX_TERMS} "
                               "terms.")
        return e

    return bounded(build(tree.body))
