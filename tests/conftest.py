"""Shared fixtures: small generated inputs and official-layout checkpoints."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).parent))

from official_reference import official_layout, random_state

# Palettes a test saves, and the viewer's default palette folder, go to a folder of this run, not the user's.
os.environ["XDG_DATA_HOME"] = tempfile.mkdtemp(prefix="t4t-ar-data-")


@pytest.fixture(scope="session")
def official_tiny_dual_state() -> dict[str, torch.Tensor]:
    """Random weights in the official dual-head layout."""
    return random_state(official_layout("tiny_dual"), seed=1)


@pytest.fixture(scope="session")
def official_tiny_single_state() -> dict[str, torch.Tensor]:
    """Random weights in the official single-head (Trans10K-v2) layout."""
    return random_state(official_layout("tiny_single"), seed=2)


@pytest.fixture
def image() -> torch.Tensor:
    """A normalised 1x3x96x128 input (sides multiples of 32, not square)."""
    return torch.randn(1, 3, 96, 128, generator=torch.Generator().manual_seed(3))


BROWSER_MODULES = ("test_viewer_browser.py", "test_viewer_accessibility.py", "test_export_mp4.py")
"""Modules that drive chromium: under pytest-xdist they share one worker, so that two browsers never compete."""


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under `-n N --dist loadgroup` (scripts/test), a module's tests stay on one worker, so its module-scoped
    fixtures are built once, and the browser modules all go to the same one."""
    for item in items:
        module = item.path.name
        item.add_marker(pytest.mark.xdist_group("browser" if module in BROWSER_MODULES else str(item.path)))
