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
