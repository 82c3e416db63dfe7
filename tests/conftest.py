"""Shared fixtures. Real sample logs are read from ../shared/data (never copied here)."""

from __future__ import annotations

from pathlib import Path

import pytest

#: The real sample logs recorded by other tools (see its SOURCES.md).
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of ../shared/data; skips the test with a clear reason when it is absent."""
    if not (SHARED_DATA / "SOURCES.md").is_file():
        pytest.skip(f"real sample logs not found at {SHARED_DATA} (../shared/data is absent)")
    return SHARED_DATA
