"""Session fixtures shared by several test files."""

from __future__ import annotations

from pathlib import Path

import pytest

from report_outputs import make_reports


@pytest.fixture(scope="session")
def reports(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Output folders of reproduce, a reduced compare, a small sweep and simulate (~30 s)."""
    return make_reports(tmp_path_factory.mktemp("reports"))
