"""Shared pytest fixtures. Keep this small: each test file owns its own helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# `make test` runs pytest with --nbval on tests/, notebooks/ and solutions/ at once. Notebooks under
# tests/ are fixtures (the grader's hostile submissions loop forever, delete files, ...): never
# execute them as nbval tests. The glob's * also matches "/", so this covers every depth.
collect_ignore_glob = ["*.ipynb"]


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of optional real assets: ``COURSEKIT_DATA_DIR``, else ``../shared/data``; skips if absent."""
    env = os.environ.get("COURSEKIT_DATA_DIR")
    folder = Path(env) if env else REPO.parent / "shared" / "data"
    if not folder.is_dir():
        where = f"COURSEKIT_DATA_DIR={env}" if env else str(folder)
        pytest.skip(f"optional course data not found at {where} (set COURSEKIT_DATA_DIR to enable)")
    return folder
