"""Shared fixtures: the ``../shared`` folder (or ``$VINKIT_SHARED``), skipped with a reason if absent."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinkit.datasets.shared import shared_dir as _shared_dir


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    path = _shared_dir()
    if path is None:
        pytest.skip("shared data folder not found (set VINKIT_SHARED or place ../shared next to the repo)")
    return path


@pytest.fixture(scope="session")
def euroc_start(shared_dir: Path) -> Path:
    path = shared_dir / "data" / "euroc_v101_start"
    if not path.is_dir():
        pytest.skip(f"{path} is absent")
    return path
