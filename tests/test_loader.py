"""The one model loader (issue 9 item 2) and the numeric path without SymPy (item 3).

A topology file is derived once per content: the tests count calls of the derivation, look at
the cache folder and the temporary folder, and compare the loaded constants with a fresh
derivation of the same file.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from gearsym import cli
from gearsym.errors import GearsymError
from gearsym.numeric import adapters, loader
from gearsym.numeric.setup import setup

ROOT = Path(__file__).resolve().parent.parent
SIMPSON = ROOT / "docs" / "topologies" / "simpson.toml"


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder and temporary folder of this test, a counted derivation, and no
    derived module left registered from an earlier test."""
    folder = tmp_path / "cache"
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setenv(loader.CACHE_ENV, str(folder))
    monkeypatch.setenv("TMPDIR", str(temp))
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    for name in [m for m in sys.modules if m.startswith(("gearsym_topology_", "gearsym_user_"))]:
        monkeypatch.delitem(sys.modules, name)
    calls = []
    derive = loader._derive_text

    def counted(path):
        calls.append(path)
        return derive(path)

    monkeypatch.setattr(loader, "_derive_text", counted)
    return folder, temp, calls


def _forget(module) -> None:
    del sys.modules[module.__name__]


def _entries(folder: Path) -> list[Path]:
    return sorted(folder.glob("topology-*.py"))


def test_derived_once_per_content(cache, tmp_path):
    folder, temp, calls = cache
    top = tmp_path / "simpson.toml"
    shutil.copy(SIMPSON, top)
    first = loader.load_module(str(top))
    assert loader.load_module(str(top)) is first  # registered: the same module
    assert first.__name__ in sys.modules and len(calls) == 1
    _forget(first)  # as a new process would: from the cache folder, not derived
    again = loader.load_module(str(top))
    assert len(calls) == 1 and again is not first
    assert again.SHIFTS == first.SHIFTS and again.PARAMETERS == first.PARAMETERS
    assert len(_entries(folder)) == 1
    assert list(temp.iterdir()) == []
    assert not list(folder.glob(".partial-*"))


def test_cached_module_is_the_derivation(cache, tmp_path):
    """The cached module's ratios equal those of `gearsym derive`'s module of the same file,
    and of the closed forms (SymPy) at the defaults."""
    import gearsym

    folder, _, _ = cache
    cached = loader.load_module(str(SIMPSON))
    cli.main(["derive", str(SIMPSON), "--out", str(tmp_path / "out")])
    derived = loader.load_module(str(tmp_path / "out"))
    assert derived is not cached
    p = cached.PARAMETERS
    for gear, expr in gearsym.ratios(str(SIMPSON)).items():
        exact = gearsym.evaluate(expr, str(SIMPSON))
        assert math.isclose(float(adapters.call(cached.ratios, p)[gear]), exact, rel_tol=1e-12)
        assert math.isclose(float(adapters.call(derived.ratios, p)[gear]), exact, rel_tol=1e-12)


def test_changed_file_is_derived_again(cache, tmp_path):
    folder, _, calls = cache
    top = tmp_path / "simpson.toml"
    text = SIMPSON.read_text(encoding="utf-8")
    top.write_text(text, encoding="utf-8")
    first = loader.load_module(str(top))
    changed = text.replace("i_fd = 4.1", "i_fd = 3.7", 1)
    assert changed != text and first.PARAMETERS["i_fd"] == 4.1
    top.write_text(changed, encoding="utf-8")
    second = loader.load_module(str(top))
    assert len(calls) == 2 and second is not first
    assert second.PARAMETERS["i_fd"] == 3.7 and first.PARAMETERS["i_fd"] == 4.1
    assert len(_entries(folder)) == 2


@pytest.mark.parametrize("damage", ["garbage", "truncated", "bad digest"])
def test_corrupt_entry_is_derived_again(cache, damage):
    folder, _, calls = cache
    module = loader.load_module(str(SIMPSON))
    (entry,) = _entries(folder)
    text = entry.read_text(encoding="utf-8")
    entry.write_text({"garbage": "this is not python (\n",
                      "truncated": text[: len(text) // 2],
                      "bad digest": text.replace("PARAMETERS", "PARAMETERZ", 1)}[damage],
                     encoding="utf-8")
    _forget(module)
    again = loader.load_module(str(SIMPSON))
    assert len(calls) == 2
    assert again.PARAMETERS == module.PARAMETERS
    assert entry.read_text(encoding="utf-8") == text


def test_clear_empties_the_cache(cache, capsys):
    folder, _, _ = cache
    loader.load_module(str(SIMPSON))
    (folder / "unrelated.txt").write_text("not ours", encoding="utf-8")
    info = loader.cache_info()
    entry = _entries(folder)[0]
    assert info.folder == folder and info.entries == 1 and info.size == entry.stat().st_size
    assert cli.main(["cache"]) == 0
    out = capsys.readouterr().out
    assert str(folder) in out and "1 derived" in out
    assert cli.main(["cache", "clear"]) == 0
    assert _entries(folder) == [] and loader.cache_info().entries == 0
    assert (folder / "unrelated.txt").exists()  # only the loader's files are removed
    assert loader.clear_cache() == 0


def test_cache_folder_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv(loader.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert loader.cache_dir() == tmp_path / "xdg" / "gearsym"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert loader.cache_dir() == tmp_path / "home" / ".cache" / "gearsym"
    monkeypatch.setenv(loader.CACHE_ENV, str(tmp_path / "mine"))
    assert loader.cache_dir() == tmp_path / "mine"


def test_unwritable_cache_is_a_clean_error(cache, tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("", encoding="utf-8")
    monkeypatch.setenv(loader.CACHE_ENV, str(blocker / "cache"))
    with pytest.raises(GearsymError, match="GEARSYM_CACHE_DIR"):
        loader.load_module(str(SIMPSON))


def test_missing_file_is_named(cache, tmp_path):
    with pytest.raises(GearsymError, match="neither a built-in architecture"):
        loader.load_module(str(tmp_path / "no_such.toml"))
    assert not (tmp_path / "cache").exists()


def test_setup_of_a_topology_file(cache):
    """numeric.setup on a file: the shift's ratios are the closed forms' (SymPy) values."""
    import gearsym

    s = setup(str(SIMPSON), "up", 50.0, accel=1.0)
    assert s.shift.arch == "simpson" and s.shift.name == "1:2"
    exact = {g: gearsym.evaluate(r, str(SIMPSON)) for g, r in gearsym.ratios(str(SIMPSON)).items()}
    assert s.shift.consts["r_A"] == pytest.approx(exact["1"], rel=1e-12)
    assert s.shift.consts["r_B"] == pytest.approx(exact["2"], rel=1e-12)
    assert s.shift.consts["F"] == 4.1


# ------------------------------------------------------------------ no SymPy (item 3)
NO_SYMPY = """
import sys
{body}
loaded = sorted(m for m in sys.modules if m.split(".")[0] == "sympy"
                or m.startswith(("gearsym.symbolic", "gearsym.codegen")))
assert not loaded, loaded
print("ok")
"""


def _run(body: str, env_cache: Path) -> subprocess.CompletedProcess:
    import os

    env = {**os.environ, loader.CACHE_ENV: str(env_cache)}
    return subprocess.run([sys.executable, "-c", NO_SYMPY.format(body=body)], env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("body", [
    "import gearsym\nassert gearsym.BUILTINS",
    "from gearsym import cli\nassert cli.main(['check', 'dct', '--shift', 'up', '--speed', "
    "'65', '--accel', '1.0', '--format', 'json']) == 0",
    "from gearsym import cli\nassert cli.main(['check', 'dbt-owc', '--shift', 'down', "
    "'--speed', '40', '--dtd', '80']) == 0",
    "from gearsym.numeric.setup import setup\nsetup('dct-owc', 'up', 65.0, accel=1.0)",
], ids=["import", "check dct", "check dbt-owc", "setup"])
def test_numeric_path_without_sympy(body, tmp_path):
    r = _run(body, tmp_path)
    assert r.returncode == 0 and r.stdout.endswith("ok\n"), r.stderr


def test_cached_topology_file_without_sympy(cache):
    folder, _, _ = cache
    loader.load_module(str(SIMPSON))
    r = _run(f"from gearsym import cli\nassert cli.main(['check', {str(SIMPSON)!r}, '--shift', "
             "'1:2', '--speed', '50', '--accel', '1.0']) == 0", folder)
    assert r.returncode == 0 and r.stdout.endswith("ok\n"), r.stderr


def test_deriving_commands_still_derive():
    import gearsym

    assert "sympy" in type(gearsym.ratios("dbt")["1"]).__module__
    with pytest.raises(AttributeError):
        gearsym.no_such_name  # noqa: B018
