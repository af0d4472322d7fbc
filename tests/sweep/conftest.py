"""Fixtures of the sweep tests: small sweep files written into tmp folders."""

from __future__ import annotations

from pathlib import Path

import pytest
from sweep_helpers import SMALL


@pytest.fixture
def small_spec(tmp_path: Path) -> Path:
    """A 12-scenario sweep (3 p x 2 d x 2 random t) with both controllers, 3 s runs."""
    path = tmp_path / "small.toml"
    path.write_text(SMALL.replace('chunk_size = 3', 'chunk_size = 3\nsamples = 2\nseed = 5'))
    return path
