"""Session-wide test settings."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _model_cache(tmp_path_factory):
    """Derived topology modules go to a folder of this session (subprocesses inherit it),
    never to the user's cache."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GEARSYM_CACHE_DIR", str(tmp_path_factory.mktemp("model-cache")))
        yield


@pytest.fixture(autouse=True)
def _same_working_folder():
    """Every test ends in the folder it started in: fmpy's loader changes into the FMU's
    binaries folder and stays there when loading fails, and the next test in the same
    worker would read relative paths (docs/topologies/...) from there."""
    import os

    here = os.getcwd()
    yield
    if os.getcwd() != here:
        os.chdir(here)
