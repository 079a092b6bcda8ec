"""Every public name (each package's ``__all__``) has an entry on the API pages of the docs."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
API = ROOT / "docs" / "api"
PACKAGES = (
    "r2wrap",
    "r2wrap.sb3",
    "r2wrap.torchrl",
    "r2wrap.datasets",
    "r2wrap.tasks",
    "r2wrap.experts",
    "r2wrap.baselines",
    "r2wrap.bench",
    "r2wrap.testing",
    "r2wrap.training",
)
DIRECTIVE = re.compile(r"^\s*\.\. (?:auto|py:)(?:class|function|exception|data|method|attribute)::\s+([\w.]+)")
MODULE = re.compile(r"^\s*\.\. (?:py:module|currentmodule|py:currentmodule)::\s+([\w.]+)")


def api_entries() -> dict[str, Path]:
    """``full name -> page`` for every object directive of docs/api/ (a bare name is in the current module)."""
    out: dict[str, Path] = {}
    for page in sorted(API.glob("*.md")):
        module = ""
        for line in page.read_text("utf-8").splitlines():
            if match := MODULE.match(line):
                module = match[1]
            elif match := DIRECTIVE.match(line):
                name = match[1]
                out[name if name.startswith("r2wrap") or not module else f"{module}.{name}"] = page
    return out


def _import(name: str) -> object:
    module, _, attr = name.rpartition(".")
    try:
        return importlib.import_module(name)
    except ImportError:
        return getattr(importlib.import_module(module), attr)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_has_an_api_entry(package: str) -> None:
    module = importlib.import_module(package)
    entries = api_entries()
    missing = [name for name in module.__all__ if f"{package}.{name}" not in entries]
    assert not missing, f"{package}.__all__ names without an entry in docs/api/*.md: {missing}"


def test_every_api_entry_names_an_object() -> None:
    stale = []
    for name in api_entries():
        try:
            _import(name)
        except (ImportError, AttributeError):
            stale.append(name)
    assert not stale, f"docs/api/*.md documents names that do not exist: {stale}"


def test_each_package_has_its_page() -> None:
    pages = {page.stem for page in API.glob("*.md")}
    assert {"index", "core"} | {p.split(".")[-1] for p in PACKAGES[1:]} <= pages


@pytest.mark.slow
def test_built_inventory_lists_every_public_name(tmp_path: Path) -> None:
    """The site builds with no warning (nitpicky), and its objects.inv holds every public name."""
    build_main = pytest.importorskip("sphinx.cmd.build").build_main
    from sphinx.util.inventory import InventoryFile

    out = tmp_path / "html"
    assert build_main(["-W", "--keep-going", "-n", "-q", "-b", "html", str(ROOT / "docs"), str(out)]) == 0
    with (out / "objects.inv").open("rb") as f:
        inventory = InventoryFile.load(f, "", lambda base, uri: uri)
    by_kind = getattr(inventory, "data", inventory)  # Sphinx 9 gives a plain mapping
    names = {name for kind, items in by_kind.items() if kind.startswith("py:") for name in items}
    missing = [
        f"{package}.{name}"
        for package in PACKAGES
        for name in importlib.import_module(package).__all__
        if f"{package}.{name}" not in names
    ]
    assert not missing, f"public names missing from the built API: {missing}"
