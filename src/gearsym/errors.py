"""The one exception type the command line turns into exit status 2."""

from __future__ import annotations


class GearsymError(Exception):
    """Bad input: a file, key or value the user can fix. Never a bug in gearsym."""


def where(file: str | None, key: str | None = None, value: object = None) -> str:
    """Format the 'file, key, value' part of an error message."""
    parts = []
    if file:
        parts.append(f"in {file}")
    if key:
        parts.append(f"at key '{key}'")
    if value is not None:
        parts.append(f"(value {value!r})")
    return " ".join(parts)
