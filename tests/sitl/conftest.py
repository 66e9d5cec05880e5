"""Fixtures: a ``chasecam sitl`` process per test, or one per module for read-only tests."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sitl_harness import Sitl, start_sitl


@pytest.fixture
def sitl(tmp_path: Path) -> Iterator[Sitl]:
    """A fresh SITL with default parameters."""
    yield from start_sitl(tmp_path)


@pytest.fixture(scope="module")
def shared_sitl(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Sitl]:
    """One SITL shared by a module's read-only tests."""
    yield from start_sitl(tmp_path_factory.mktemp("sitl"))
