"""The one exception type the command line turns into exit status 2."""

from __future__ import annotations


class GearsymError(Exception):
    """Bad input: a file, key or value the user can fix. Never a bug in gearsym."""


def did_you_mean(name: str, known) -> str:
    """``" (did you mean 'x'?)"`` for the known name closest to ``name`` (difflib), or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""

