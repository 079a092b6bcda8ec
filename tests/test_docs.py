"""The README's Python blocks run as written (as Minari's tests/test_docs.py does)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mktestdocs import check_md_file

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", [ROOT / "README.md"], ids=lambda p: p.name)
def test_readme_python_blocks(path: Path, r2_minari_path: Path) -> None:
    check_md_file(fpath=path, memory=True)
