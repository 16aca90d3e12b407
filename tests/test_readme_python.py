"""README's Python blocks run as a user runs them (issue 20.2): each block pasted into a script
of its own and run with ``python FILE``, and piped into ``python -`` (stdin). The block that
starts Dask's worker processes runs the same way, guarded by ``if __name__ == "__main__":``
as README shows."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
BLOCKS = re.findall(r"^```python\n(.*?)^```", README, flags=re.M | re.S)


def _run(code: str, tmp_path: Path, how: str) -> subprocess.CompletedProcess:
    if how == "script":
        script = tmp_path / "readme_block.py"
        script.write_text(code, encoding="utf-8")
        return subprocess.run([sys.executable, str(script)], cwd=tmp_path,
                              capture_output=True, text=True, timeout=900)
    return subprocess.run([sys.executable, "-"], input=code, cwd=tmp_path,
                          capture_output=True, text=True, timeout=900)


def test_readme_has_the_python_blocks_it_had():
    assert len(BLOCKS) >= 4
    assert any("gearsym.sweep(" in b and "workers=" in b and '__name__ == "__main__"' in b
               for b in BLOCKS)
    # the unguarded sweep is the in-process one
    for b in BLOCKS:
        if "gearsym.sweep(" in b and '__name__ == "__main__"' not in b:
            assert "workers=" not in b and "scheduler=" not in b


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_each_readme_python_block_runs_as_a_script(index, tmp_path):
    code = BLOCKS[index]
    if "workers=" in code:
        pytest.importorskip("distributed")
    r = _run(code, tmp_path, "script")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "Nanny failed" not in r.stderr


@pytest.mark.parametrize("index", [i for i, b in enumerate(BLOCKS) if "workers=" in b])
def test_readme_dask_sweep_runs_from_stdin(index, tmp_path):
    """Piped into ``python -``: Dask's spawned workers would import ``<stdin>`` as the main
    module (no such file) and fail to start; gearsym hides that phantom path while they
    start. The designs are those the in-process sweep ranks."""
    pytest.importorskip("distributed")
    code = BLOCKS[index]
    r = _run(code, tmp_path, "stdin")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "Nanny failed" not in r.stderr
    here = _run(code.replace("workers=2", "workers=None"), tmp_path, "script")
    assert here.returncode == 0, here.stderr[-3000:]
    assert r.stdout == here.stdout  # the best design, the same either way
