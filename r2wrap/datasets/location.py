"""Where datasets are found: ``MINARI_DATASETS_PATH``, the repository's ``datasets/minari``, Minari's default.

An installed r2wrap finds the shipped datasets in ``datasets/minari/`` of the source tree its
package lives in (a clone installed with ``pip install -e .``). A wheel does not carry them: set
``R2WRAP_DATASETS_PATH`` (or ``MINARI_DATASETS_PATH``) to a clone's ``datasets/minari``, or rebuild
them with ``r2wrap datasets build`` (byte-for-byte the same files).

Why ``datasets/minari`` and not ``datasets``: Minari's layout puts the data in a folder named after
the id's namespace, ``r2wrap/``; in a folder that holds it, ``import r2wrap`` finds that folder (a
namespace package) before the editable install's finder, so Python started in ``datasets/`` would
see no r2wrap package.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["REPO_DATASETS", "dataset_dir", "list_dataset_ids", "search_roots"]

_ROOT = Path(__file__).resolve().parents[2]  # the repository for a clone; site-packages for a wheel
#: The shipped datasets' Minari root, found relative to this file (``r2wrap/datasets/location.py``).
REPO_DATASETS = _ROOT / "datasets" / "minari"
# Only a source tree counts: in site-packages, "datasets" is another package's (Hugging Face's).
_IS_REPO = (_ROOT / "pyproject.toml").is_file()


def search_roots() -> list[Path]:
    """The folders searched for a dataset, in order (only those that exist).

    1. ``MINARI_DATASETS_PATH`` when set (where ``r2wrap datasets build`` writes by default),
    2. ``R2WRAP_DATASETS_PATH`` when set,
    3. the repository's ``datasets/minari`` (the shipped ones),
    4. Minari's default ``~/.minari/datasets`` when ``MINARI_DATASETS_PATH`` is not set.
    """
    roots: list[Path] = []
    minari_path = os.environ.get("MINARI_DATASETS_PATH")
    if minari_path:
        roots.append(Path(minari_path))
    if os.environ.get("R2WRAP_DATASETS_PATH"):
        roots.append(Path(os.environ["R2WRAP_DATASETS_PATH"]))
    if _IS_REPO:
        roots.append(REPO_DATASETS)
    if not minari_path:
        roots.append(Path.home() / ".minari" / "datasets")
    unique: list[Path] = []
    for root in roots:
        if root.is_dir() and root.resolve() not in [r.resolve() for r in unique]:
            unique.append(root)
    return unique


def dataset_dir(dataset_id: str) -> Path | None:
    """The folder of ``dataset_id`` (holding ``data/``) in the first root that has it, else None."""
    for root in search_roots():
        path = root / dataset_id
        if (path / "data" / "metadata.json").is_file():
            return path
    return None


def list_dataset_ids() -> dict[str, Path]:
    """Every r2wrap dataset found, id -> folder (the first root wins for an id found twice)."""
    found: dict[str, Path] = {}
    for root in search_roots():
        base = root / "r2wrap"
        if not base.is_dir():
            continue
        for meta in sorted(base.glob("*/*/data/metadata.json")):
            folder = meta.parent.parent
            found.setdefault(folder.relative_to(root).as_posix(), folder)
    return dict(sorted(found.items()))
