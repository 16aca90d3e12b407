"""One engine analysis per topology per test session, shared by the test modules.

``gearsym.analyze`` of the eight-speed file takes seconds; several modules compare against
the same analysis, so they take it from here instead of each deriving it again.
"""

from __future__ import annotations

import functools
from pathlib import Path

import gearsym

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs" / "topologies"


def analysis(arch: str | Path) -> gearsym.Analysis:
    """The engine's analysis of ``arch`` (a built-in name or a path), computed once.

    Paths relative to the repository root are accepted whatever the working directory.
    """
    if str(arch) in gearsym.BUILTINS:
        return _analysis(str(arch))
    path = Path(arch)
    if not path.is_absolute():
        path = ROOT / path
    return _analysis(str(path.resolve()))


@functools.cache
def _analysis(arch: str) -> gearsym.Analysis:
    return gearsym.analyze(gearsym.load(arch))
