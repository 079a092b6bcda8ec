"""Where datasets are found: the environment's folders, a clone's source tree, the installed data, Minari's default.

The shipped datasets install with pip as the companion distribution ``r2wrap-datasets``
(``pip install "r2wrap[datasets]"``), an import package ``r2wrap_datasets`` holding the Minari root
``minari/`` and its ``SHA256SUMS``; r2wrap finds it through ``importlib.resources``, wherever pip put it.
A clone (``pip install -e .``) also finds the source tree's ``datasets/minari`` without it.

Searched, in order (the first folder holding a dataset's ``data/metadata.json`` wins):

1. ``$MINARI_DATASETS_PATH`` when set (where ``r2wrap datasets build`` writes by default),
2. ``$R2WRAP_DATASETS_PATH`` when set,
3. the source tree's ``datasets/minari``, only when r2wrap is imported from a clone (so a rebuild
   there is what a developer loads, not an older installed copy),
4. the installed ``r2wrap-datasets`` package,
5. Minari's default ``~/.minari/datasets`` when ``MINARI_DATASETS_PATH`` is not set (Minari reads
   that variable in its place).

Why ``datasets/minari`` and not ``datasets``: Minari's layout puts the data in a folder named after
the id's namespace, ``r2wrap/``; in a folder that holds it, ``import r2wrap`` finds that folder (a
namespace package) before the editable install's finder, so Python started in ``datasets/`` would
see no r2wrap package.
"""

from __future__ import annotations

import importlib.resources
import importlib.util
import os
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DATA_DISTRIBUTION",
    "DATA_PACKAGE",
    "REPO_DATASETS",
    "Location",
    "dataset_dir",
    "in_clone",
    "installed_root",
    "list_dataset_ids",
    "search_locations",
    "search_roots",
]

#: The distribution that carries the shipped datasets (``pip install "r2wrap[datasets]"``) and its import name.
DATA_DISTRIBUTION = "r2wrap-datasets"
DATA_PACKAGE = "r2wrap_datasets"
#: The folder inside :data:`DATA_PACKAGE` that is a Minari root (``SHA256SUMS``, ``r2wrap/...``).
DATA_FOLDER = "minari"

_CLONE = Path(__file__).resolve().parents[2]  # the repository for a clone; site-packages for a wheel
#: The shipped datasets' Minari root in a clone's source tree, found relative to this file.
REPO_DATASETS = _CLONE / "datasets" / "minari"


def in_clone() -> bool:
    """Whether r2wrap is imported from a clone's source tree (an editable install or ``PYTHONPATH``)."""
    # A clone has r2wrap's pyproject.toml beside the package and the checksums of the shipped data;
    # site-packages has neither (its "datasets" folder, if any, is Hugging Face's package).
    return (_CLONE / "pyproject.toml").is_file() and (REPO_DATASETS / "SHA256SUMS").is_file()


def installed_root() -> Path | None:
    """The Minari root inside the installed ``r2wrap-datasets`` package, or None when it is not installed.

    Example:
        >>> root = installed_root()
        >>> root is None or (root / "SHA256SUMS").is_file()
        True
    """
    try:
        if importlib.util.find_spec(DATA_PACKAGE) is None:
            return None
        root = importlib.resources.files(DATA_PACKAGE).joinpath(DATA_FOLDER)
    except (ImportError, ValueError):  # a broken install or a package without a location
        return None
    # Minari opens files by path: only a package unpacked on disk (any pip install) can serve.
    path = Path(str(root))
    return path if path.is_dir() else None


@dataclass(frozen=True)
class Location:
    """One place in the search order: what it is, its folder (None when unset) and whether it is searched.

    Attributes:
        name: where it comes from (``$MINARI_DATASETS_PATH``, ``source tree``, ``r2wrap-datasets``, ...).
        path: the folder, or None when there is none (a variable not set, a package not installed).
        state: why it is not searched ("not set", "not installed", "does not exist", ...), "" when it is.
    """

    name: str
    path: Path | None
    state: str = ""

    @property
    def searched(self) -> bool:
        """Whether datasets are looked for here (the folder exists and nothing rules it out)."""
        return self.path is not None and not self.state

    def describe(self) -> str:
        """One line for messages: ``name: path`` and, when not searched, why."""
        where = f"{self.name}: {self.path}" if self.path is not None else self.name
        return f"{where} ({self.state})" if self.state else where


def _folder(name: str, path: Path) -> Location:
    return Location(name, path, "" if path.is_dir() else "does not exist")


def search_locations() -> list[Location]:
    """Every place in the search order, searched or not, in order (see the module's docstring).

    Example:
        >>> [loc.name for loc in search_locations()][:2]
        ['$MINARI_DATASETS_PATH', '$R2WRAP_DATASETS_PATH']
    """
    out = []
    for var in ("MINARI_DATASETS_PATH", "R2WRAP_DATASETS_PATH"):
        value = os.environ.get(var)
        out.append(_folder(f"${var}", Path(value)) if value else Location(f"${var}", None, "not set"))
    if in_clone():
        out.append(_folder("source tree", REPO_DATASETS))
    installed = installed_root()
    out.append(
        Location(DATA_DISTRIBUTION, installed)
        if installed is not None
        else Location(DATA_DISTRIBUTION, None, 'not installed: pip install "r2wrap[datasets]"')
    )
    default = Path.home() / ".minari" / "datasets"
    if os.environ.get("MINARI_DATASETS_PATH"):
        out.append(Location("~/.minari/datasets", default, "skipped: $MINARI_DATASETS_PATH takes its place"))
    else:
        out.append(_folder("~/.minari/datasets", default))
    return out


def search_roots() -> list[Path]:
    """The folders searched for a dataset, in order: those of :func:`search_locations` that exist, once each."""
    unique: list[Path] = []
    for loc in search_locations():
        if loc.searched and loc.path is not None and loc.path.resolve() not in [r.resolve() for r in unique]:
            unique.append(loc.path)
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
