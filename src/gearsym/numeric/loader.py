"""The one model loader: a built-in name, a ``gearsym derive`` folder or module, or a topology
file, each to its generated NumPy module.

A topology file is derived (SymPy, then the NumPy template) once per content: the module text
is cached in :func:`cache_dir` under a key that hashes the file's bytes and name, the gearsym,
SymPy and Jinja2 versions and the sources the text comes from (``symbolic/``, ``codegen/`` and
its templates, ``generated/``). An entry is written atomically and ends with the SHA-256 of its
text, so a truncated or damaged entry is derived again rather than imported. Every module is
registered in ``sys.modules`` under a name made from its content: loading the same content twice
returns the same module.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType

from ..errors import GearsymError

#: Environment variable that overrides the cache folder.
CACHE_ENV = "GEARSYM_CACHE_DIR"
_ENTRY = "topology-"  # prefix of a cache entry's file name (and nothing else in the folder)
_PARTIAL = ".partial-"  # prefix of an entry being written
_TRAILER = "# gearsym cache entry, sha256 of the text above: "
_REQUIRED = ("NAME", "PARAMETERS", "SHIFTS", "GEARS", "ratios", "final_drive")


def load_module(arch: str) -> ModuleType:
    """The generated module of a built-in name, a generated ``.py`` file, a folder that
    ``gearsym derive`` wrote (holding exactly one architecture module), or a topology file
    (derived once per content, see :func:`derive_module`)."""
    from ..generated import ARCHITECTURES

    if arch in ARCHITECTURES:
        return importlib.import_module(f"gearsym.generated.{ARCHITECTURES[arch]}")
    path = Path(arch)
    if not path.is_dir() and path.suffix != ".py":
        return derive_module(arch)
    if path.is_dir():
        candidates = sorted(p for p in path.glob("*.py") if p.name != "__init__.py")
        if len(candidates) != 1:
            raise GearsymError(f"{path}: expected one generated architecture module (.py) "
                               f"from `gearsym derive`, found {len(candidates)}.")
        path = candidates[0]
    if not path.is_file():
        raise GearsymError(f"{path}: no such generated module (a file written by "
                           "`gearsym derive`).")
    data = _read(path)
    name = f"gearsym_user_{_identifier(path.stem)}_{hashlib.sha256(data).hexdigest()[:16]}"
    return sys.modules.get(name) or _import(name, path, path)


def derive_module(top_path: str) -> ModuleType:
    """The generated module of a user's topology file: from this process's modules, else from
    the cache, else derived by SymPy (once) and cached."""
    path = Path(top_path)
    if not path.is_file():  # the parser's message: neither a built-in nor a file
        from ..symbolic.topology import resolve

        resolve(top_path)
    key = cache_key(_read(path), path.name)
    name = f"gearsym_topology_{key[:24]}"
    if name in sys.modules:
        return sys.modules[name]
    entry = cache_dir() / f"{_ENTRY}{key}.py"
    if _valid(entry):
        try:
            return _import(name, entry, path)
        except Exception:  # an entry that no longer imports is derived again
            sys.modules.pop(name, None)
    _store(entry, _derive_text(top_path))
    return _import(name, entry, path)


# ------------------------------------------------------------------ the cache
def cache_dir() -> Path:
    """The cache folder: ``$GEARSYM_CACHE_DIR``, else ``$XDG_CACHE_HOME/gearsym``, else
    ``~/.cache/gearsym``."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "gearsym"


@dataclass(frozen=True)
class CacheInfo:
    """What the cache holds: its folder, the number of derived modules, their size in bytes."""

    folder: Path
    entries: int
    size: int


def cache_info() -> CacheInfo:
    """The cache folder, its number of entries and their total size (bytecode included)."""
    files = _owned(cache_dir())
    return CacheInfo(cache_dir(), sum(p.name.startswith(_ENTRY) and p.suffix == ".py"
                                      for p in files),
                     sum(p.stat().st_size for p in files))


def clear_cache() -> int:
    """Remove every cache entry (and its bytecode); returns the number of files removed.
    Only files the loader wrote are touched, whatever the folder holds besides."""
    removed = 0
    for p in _owned(cache_dir()):
        try:
            p.unlink()
            removed += 1
        except FileNotFoundError:
            pass
    pycache = cache_dir() / "__pycache__"
    if pycache.is_dir() and not any(pycache.iterdir()):
        pycache.rmdir()
    return removed


def cache_key(data: bytes, file_name: str) -> str:
    """SHA-256 of everything a cached module's text depends on: the topology file's bytes, its
    name (quoted in the module's header), the versions and the deriving sources."""
    h = hashlib.sha256()
    for part in (b"gearsym model cache 1", file_name.encode(), data, _fingerprint().encode()):
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()


@cache
def _fingerprint() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from .. import __version__, generated

    h = hashlib.sha256(__version__.encode())
    for dist in ("sympy", "jinja2"):
        try:
            h.update(f"{dist} {version(dist)}".encode())
        except PackageNotFoundError:
            h.update(f"{dist} ?".encode())
    package = Path(__file__).resolve().parents[1]  # by path: importing codegen loads SymPy
    for root in (package / "symbolic", package / "codegen", Path(generated.__file__).parent):
        for p in sorted(root.rglob("*")):
            if p.suffix in (".py", ".j2", ".c", ".h") and "__pycache__" not in p.parts:
                h.update(f"{root.name}/{p.relative_to(root).as_posix()}".encode())
                h.update(hashlib.sha256(p.read_bytes()).digest())
    return h.hexdigest()


def _owned(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    files = [p for p in folder.iterdir() if p.is_file()
             and p.name.startswith((_ENTRY, _PARTIAL))]
    pycache = folder / "__pycache__"
    if pycache.is_dir():
        files += [p for p in pycache.iterdir() if p.name.startswith(_ENTRY)]
    return files


def _valid(entry: Path) -> bool:
    """Whether ``entry`` exists and its text matches the digest on its last line."""
    try:
        text = entry.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    body, sep, digest = text.rstrip("\n").rpartition("\n" + _TRAILER)
    return bool(sep) and hashlib.sha256((body + "\n").encode()).hexdigest() == digest


def _store(entry: Path, text: str) -> None:
    """Write ``text`` with its digest to ``entry`` atomically (a partial file, then a rename)."""
    text += "" if text.endswith("\n") else "\n"
    text += f"{_TRAILER}{hashlib.sha256(text.encode()).hexdigest()}\n"
    partial = entry.with_name(f"{_PARTIAL}{os.getpid()}-{entry.name}")
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        partial.write_text(text, encoding="utf-8")
        os.replace(partial, entry)
    except OSError as exc:
        try:
            partial.unlink(missing_ok=True)
        except OSError:
            pass
        raise GearsymError(f"cannot write the model cache {entry.parent} ({exc.strerror}); "
                           f"set {CACHE_ENV} to a writable folder.") from None


def _derive_text(top_path: str) -> str:
    """The NumPy module text of a topology file (the SymPy derivation)."""
    from .. import codegen
    from ..symbolic.topology import load

    top = load(top_path)
    return codegen.render_numpy(top, f"`gearsym derive {Path(top_path).name} --out DIR`")


# ------------------------------------------------------------------ import
def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise GearsymError(f"{path}: cannot read ({exc.strerror or exc}).") from None


def _identifier(stem: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in stem)


def _import(name: str, path: Path, shown: Path) -> ModuleType:
    """Import ``path`` as module ``name`` (registered in ``sys.modules``); ``shown`` is the
    file the user named, for messages."""
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise GearsymError(f"{shown}: not an importable generated module.")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
        for attr in _REQUIRED:
            if not hasattr(module, attr):
                raise GearsymError(f"{shown}: not a gearsym-generated architecture module "
                                   f"(no '{attr}'); create it with `gearsym derive`.")
    except BaseException:
        del sys.modules[name]
        raise
    return module
