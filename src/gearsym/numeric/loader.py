"""The one model loader: a built-in name, a ``gearsym derive`` folder or module, or a topology
file, each to its generated NumPy module."""

from __future__ import annotations

import importlib
import importlib.util
import tempfile
from pathlib import Path
from types import ModuleType

from ..errors import GearsymError


def load_module(arch: str) -> ModuleType:
    """The generated module of a built-in name, a generated ``.py`` file, a folder that
    ``gearsym derive`` wrote (holding exactly one architecture module), or a topology file
    (derived on the fly)."""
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
    return _import(path)


def _import(path: Path) -> ModuleType:
    if not path.is_file():
        raise GearsymError(f"{path}: no such generated module (a file written by "
                           "`gearsym derive`).")
    spec = importlib.util.spec_from_file_location(f"gearsym_user_{path.stem}", path)
    if spec is None or spec.loader is None:
        raise GearsymError(f"{path}: not an importable generated module.")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name in ("NAME", "PARAMETERS", "SHIFTS", "GEARS", "ratios", "final_drive"):
        if not hasattr(module, name):
            raise GearsymError(f"{path}: not a gearsym-generated architecture module "
                               f"(no '{name}'); create it with `gearsym derive`.")
    return module


def derive_module(top_path: str) -> ModuleType:
    """Generate the module of a user's topology file into a temporary folder and load it."""
    from .. import codegen
    from ..symbolic.topology import load

    top = load(top_path)
    text = codegen.render_numpy(top, f"`gearsym derive {Path(top_path).name} --out DIR`")
    tmp = Path(tempfile.mkdtemp(prefix="gearsym-"))
    path = tmp / f"{codegen.module_name(top.name)}.py"
    path.write_text(text, encoding="utf-8")
    return _import(path)
