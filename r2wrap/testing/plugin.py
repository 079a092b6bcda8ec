"""The r2wrap pytest plugin (registered through the ``pytest11`` entry point).

Fixtures:
    r2_minari_path: a temporary ``MINARI_DATASETS_PATH`` for the test, restored afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest


@pytest.fixture
def r2_minari_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Point ``MINARI_DATASETS_PATH`` at a fresh temporary folder for one test."""
    path = tmp_path / "minari-datasets"
    path.mkdir()
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(path))
    yield path
