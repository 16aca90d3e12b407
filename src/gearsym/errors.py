"""The one exception type the command line turns into exit status 2."""

from __future__ import annotations


class GearsymError(Exception):
    """Bad input: a file, key or value the user can fix. Never a bug in gearsym."""


def did_you_mean(name: str, known) -> str:
    """``" (did you mean 'x'?)"`` for the known name closest to ``name`` (difflib), or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""



def printable(text: object, keep: str = "") -> str:
    """``text`` with every character that is not printable (C0 and C1 controls, ESC, CR,
    bidirectional overrides and other format characters, line and paragraph separators,
    lone surrogates from a non-UTF-8 file name) written as a Python escape (``\\x1b``,
    ``\\u202e``), except those in ``keep``; a name can neither move the cursor, recolour the
    terminal, reorder the line nor start a forged one."""
    out = []
    for ch in str(text):
        if ch.isprintable() or ch in keep:
            out.append(ch)
        elif ord(ch) < 0x100:
            out.append(f"\\x{ord(ch):02x}")
        elif ord(ch) < 0x10000:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(f"\\U{ord(ch):08x}")
    return "".join(out)


class PrintableStream:
    """A text stream that escapes (:func:`printable`) what is written to it, keeping line
    breaks, tabs and the CR of a CR LF (csv's line end) written in the same call."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        parts = str(text).split("\r\n")
        self._stream.write("\r\n".join(printable(p, "\n\t") for p in parts))
        return len(text)

    def flush(self) -> None:
        self._stream.flush()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)
