"""The one exception type the command line turns into exit status 2."""

from __future__ import annotations


class GearsymError(Exception):
    """Bad input: a file, key or value the user can fix. Never a bug in gearsym."""

