"""Every file that ``map``, ``sweep``, ``trajectory`` and ``reproduce`` write under ``--out``
(docs/input-limits.md, "Output folders").

A file is written as a new temporary in the output folder (created exclusively: ``O_EXCL``,
so never through a name someone planted) and renamed over its name once it is complete, so
an existing name is never opened for writing: a symbolic link planted under an output name
is refused, never written through, and a run that is interrupted (Ctrl-C, an error) leaves
the old file or none under the name, never a part of one. A name is one plain file name
inside the folder; a path that would resolve outside the folder the user gave is refused.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from .errors import GearsymError

_BAD_NAME_CHARS = frozenset("/\\\0")


def target(folder: Path, name: str) -> Path:
    """``folder / name`` once it is known to stay in ``folder``: ``name`` is one plain file
    name, and what is there now is not a symbolic link or a folder (a link is refused rather
    than followed or silently replaced)."""
    if (not name or name in (".", "..") or _BAD_NAME_CHARS & set(name)
            or not name.isprintable()):
        raise GearsymError(f"{folder}: {name!r} is not a plain file name.")
    path = folder / name
    if path.is_symlink():
        raise GearsymError(f"--out {str(folder)!r}: {name} is a symbolic link (to "
                           f"{os.readlink(path)!r}); gearsym never writes through a link, "
                           "which could point outside the folder: remove it or choose "
                           "another --out.")
    if path.is_dir():
        raise GearsymError(f"--out {str(folder)!r}: {name} is a folder; gearsym writes a "
                           "file under that name: remove it or choose another --out.")
    try:
        real_folder = folder.resolve(strict=True)
    except OSError as exc:
        raise GearsymError(f"--out {str(folder)!r}: cannot use the folder "
                           f"({exc.strerror or exc}).") from None
    if path.resolve().parent != real_folder:  # pragma: no cover - guarded above
        raise GearsymError(f"--out {str(folder)!r}: {name} resolves outside the folder.")
    return path


@contextmanager
def new_file(folder: Path, name: str, binary: bool = False,
             suffix: str = "") -> Iterator[tuple[IO, str]]:
    """A new temporary file in ``folder`` (open, and its path), renamed to ``name`` when the
    block ends normally and removed when it does not (whatever the exception, Ctrl-C
    included)."""
    path = target(folder, name)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=f"{suffix}.tmp", dir=folder)
    except OSError as exc:
        raise GearsymError(f"--out {str(folder)!r}: cannot write {name} "
                           f"({exc.strerror or exc}).") from None
    done = False
    try:
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)  # mkstemp makes it 0600; outputs are ordinary files
        with (os.fdopen(fd, "wb") if binary else
              os.fdopen(fd, "w", encoding="utf-8", newline="")) as f:
            yield f, tmp
        target(folder, name)  # still not a link or a folder (the rename would replace it)
        os.replace(tmp, path)
        done = True
    except OSError as exc:
        raise GearsymError(f"--out {str(folder)!r}: cannot write {name} "
                           f"({exc.strerror or exc}).") from None
    finally:
        if not done:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` (a file name in its folder) as a new file."""
    with new_file(path.parent, path.name) as (f, _):
        f.write(text)
    return path


def write_with(path: Path, writer: Callable[[IO], None]) -> Path:
    """Write the text that ``writer(file)`` writes to ``path`` as a new file."""
    with new_file(path.parent, path.name) as (f, _):
        writer(f)
    return path


def save_figure(fig, path: Path, **kwargs) -> Path:
    """``fig.savefig`` into a new file renamed to ``path`` (format from its suffix)."""
    with new_file(path.parent, path.name, binary=True) as (f, _):
        fig.savefig(f, format=path.suffix.lstrip("."), **kwargs)
    return path
