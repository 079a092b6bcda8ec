"""The documentation's figures: every image a page shows exists, and the figure script draws them all."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)\s]+)\)")


def _pages() -> list[Path]:
    return sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)


def test_every_image_a_page_shows_exists() -> None:
    missing = [
        f"{page.relative_to(ROOT)}: {target}"
        for page in _pages()
        for target in IMAGE.findall(page.read_text("utf-8"))
        if not target.startswith(("http://", "https://")) and not (page.parent / target).resolve().exists()
    ]
    assert not missing, f"images that do not exist: {missing}"


def test_figure_script_draws_every_committed_figure(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    spec = importlib.util.spec_from_file_location("make_figures", DOCS / "_scripts" / "make_figures.py")
    assert spec is not None and spec.loader is not None
    make_figures = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_figures)
    assert make_figures.main(["--out", str(tmp_path)]) == 0
    drawn = {p.name for p in tmp_path.glob("*.png")}
    shown = {Path(t).name for page in _pages() for t in IMAGE.findall(page.read_text("utf-8")) if "_static/" in t}
    assert drawn == {f"{name}.png" for name in make_figures.FIGURES}
    assert shown <= drawn, f"figures shown but not drawn by the script: {shown - drawn}"
    committed = {p.name for p in (DOCS / "_static").glob("*.png")}
    assert drawn <= committed, f"run python docs/_scripts/make_figures.py: {drawn - committed} not in docs/_static"
