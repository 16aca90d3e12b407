"""The built-in architectures: topology files shipped in ``builtin/`` (no SymPy needed to
name them)."""

from __future__ import annotations

BUILTINS = ("dct", "dct-owc", "dbt", "dbt-owc")
