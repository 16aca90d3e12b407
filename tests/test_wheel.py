"""The wheel carries everything the installed command needs, generated/ included.

Builds the wheel of a copy of the project (so no build/ or egg-info lands in the working
tree), installs it into a fresh virtual environment (its dependencies come from the package
index), and runs the installed ``gearsym`` away from the source tree.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT = 600

pytestmark = pytest.mark.slow

COPY_IGNORE = shutil.ignore_patterns(".venv", ".git", "build", "dist", "*.egg-info",
                                     "__pycache__", ".pytest_cache", ".ruff_cache",
                                     ".hypothesis", "results")


def _run(args: list, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    return subprocess.run([str(a) for a in args], capture_output=True, text=True,
                          timeout=TIMEOUT, env=env, **kw)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    shutil.copytree(ROOT, src, ignore=COPY_IGNORE)
    dist = tmp / "dist"
    r = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", dist, src])
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("gearsym-*.whl")
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=True, clear=True).create(env_dir)
    py = env_dir / "bin" / "python"
    r = _run([py, "-m", "pip", "install", "--quiet", wheel])
    assert r.returncode == 0, r.stdout + r.stderr
    return {"wheel": wheel, "python": py, "bin": env_dir / "bin", "cwd": tmp}


def test_wheel_contains_the_generated_package(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for stem in ("dct", "dct_owc", "dbt", "dbt_owc"):
        assert f"gearsym/generated/{stem}.py" in names
        assert f"gearsym/generated/c/{stem}.c" in names
        assert f"gearsym/generated/c/{stem}.h" in names
    for rel in ("gearsym/generated/__init__.py", "gearsym/generated/cform.py",
                "gearsym/generated/vehicle.py", "gearsym/builtin/dbt.toml",
                "gearsym/vehicles/paper.toml", "gearsym/codegen/templates/arch.c.j2"):
        assert rel in names
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)


def test_installed_check_dct_owc_scenario_1(installed):
    r = _run([installed["bin"] / "gearsym", "check", "dct-owc", "--shift", "up", "--speed",
              "65", "--accel", "1.0", "--format", "json"], cwd=installed["cwd"])
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    data = json.loads(r.stdout)
    assert data["feasible"] is False
    assert data["theorem"] == "1"
    assert data["architecture"] == "dct-owc" and data["shift"] == "1:2"
    assert data["required_power_W"] > data["power_limit_W"]


def test_installed_package_is_the_wheel_not_the_source_tree(installed):
    script = ("import importlib.resources as r, gearsym, gearsym.generated as g; "
              "print(gearsym.__file__); print(g.__file__); "
              "print(r.files('gearsym.generated').joinpath('c', 'dbt.c'))")
    r = _run([installed["python"], "-c", script], cwd=installed["cwd"])
    assert r.returncode == 0, r.stderr
    pkg, generated, dbt_c = (Path(line) for line in r.stdout.split())
    site = installed["python"].parent.parent
    for path in (pkg, generated, dbt_c):
        assert site in path.parents, path
        assert ROOT not in path.parents, path
    assert generated.parent.parent == pkg.parent  # gearsym/generated/__init__.py
    assert dbt_c.is_file()
    assert dbt_c.read_bytes() == (ROOT / "generated" / "c" / "dbt.c").read_bytes()
    assert dbt_c.parts[-4:] == ("gearsym", "generated", "c", "dbt.c")
