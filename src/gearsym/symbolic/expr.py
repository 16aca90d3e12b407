"""Safe expressions: topology text to SymPy through a whitelist over Python's ``ast``.

Nothing from a file ever reaches ``eval``, ``sympify`` or ``parse_expr``. Only numbers,
declared parameter names, ``+ - * /``, ``**`` and parentheses are accepted; numbers are
read exactly (``0.05`` becomes ``1/20``) so derivations stay rational and reproducible.
"""

from __future__ import annotations

import ast
import keyword
import re
from collections.abc import Mapping

import sympy as sp

from ..errors import GearsymError

IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_NAME = re.compile(r"(?<![\w.])[A-Za-z_]\w*")  # a name token, not a digit run's tail
MAX_LENGTH = 500
MAX_DIGITS = 60  # largest number a power may build, in decimal digits
MAX_EXPONENT = 16
_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow)


def exact_number(value: int | float | str) -> sp.Rational:
    """An exact rational from a TOML number or numeric literal text."""
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, int):
        return sp.Integer(value)
    return sp.Rational(repr(value) if isinstance(value, float) else value)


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
        return exact_number(text)
    if not isinstance(text, str):
        raise GearsymError(f"{context}: expected an expression string, got {text!r}.")
    if len(text) > MAX_LENGTH:
        raise GearsymError(f"{context}: expression longer than {MAX_LENGTH} characters.")
    # A declared parameter may be a Python keyword (``lambda``): hand ast an alias for it.
    # An alias starts with "_", which no declared name does; one typed in the text stays
    # undeclared.
    typed = set(_NAME.findall(text))
    aliases = {f"_kw_{n}": symbols[n] for n in symbols
               if keyword.iskeyword(n) and f"_kw_{n}" not in typed}
    code = _NAME.sub(lambda m: f"_kw_{m[0]}" if f"_kw_{m[0]}" in aliases else m[0], text)
    try:
        tree = ast.parse(code.strip(), mode="eval")
    except SyntaxError:
        raise GearsymError(f"{context}: {text!r} is not a valid expression.") from None

    def build(node: ast.AST) -> sp.Expr:
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return exact_number(node.value)
        if isinstance(node, ast.Name):
            if node.id in aliases:
                return aliases[node.id]
            if node.id not in symbols:
                known = ", ".join(sorted(symbols)) or "none"
                raise GearsymError(
                    f"{context}: {text!r} uses '{node.id}', which is not declared in "
                    f"[parameters] (declared: {known})."
                )
            return symbols[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            operand = build(node.operand)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp) and isinstance(node.op, _BINOPS):
            left, right = build(node.left), build(node.right)
            if isinstance(node.op, ast.Add):
                return left + right
            if isinstance(node.op, ast.Sub):
                return left - right
            if isinstance(node.op, ast.Mult):
                return left * right
            if isinstance(node.op, ast.Div):
                if right == 0:
                    raise GearsymError(f"{context}: {text!r} divides by zero.")
                return left / right
            if not (right.is_Rational and abs(right) <= 16):
                raise GearsymError(
                    f"{context}: {text!r}: an exponent must be a number between -16 and 16."
                )
            if left == 0 and right < 0:
                raise GearsymError(f"{context}: {text!r} divides by zero.")
            if left.is_number and left != 0 and abs(sp.log(abs(left), 10) * right) > MAX_DIGITS:
                raise GearsymError(f"{context}: {text!r}: a number in it is too large.")
            result = left**right
            if any(abs(p.exp) > MAX_EXPONENT for p in result.atoms(sp.Pow)):
                raise GearsymError(
                    f"{context}: {text!r}: powers above {MAX_EXPONENT} are not allowed.")
            return result
        raise GearsymError(
            f"{context}: {text!r} is not allowed; expressions may contain only numbers, "
            "declared parameter names, + - * / ** and parentheses."
        )

    return build(tree.body)
