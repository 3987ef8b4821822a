"""Fixtures of the training tests: one synthetic cache for the session."""

from __future__ import annotations

from pathlib import Path

import pytest

from train_fixtures import make_cache


@pytest.fixture(scope="session")
def synthetic_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The six-image cache of `train_fixtures.CACHE_SPEC`."""
    return make_cache(tmp_path_factory.mktemp("synthetic-cache"))
