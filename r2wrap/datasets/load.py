"""``load(id)``: open an r2wrap dataset wherever it lies, with a clear error for a damaged file."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from r2wrap._deps import require
from r2wrap.datasets.location import dataset_dir, list_dataset_ids, search_roots
from r2wrap.errors import InvalidParameterError, R2Error

__all__ = ["CorruptDatasetError", "iter_episodes", "load", "open_checked"]


class CorruptDatasetError(R2Error):
    """A dataset file is missing, truncated or not what it claims to be; the message names the file."""


def _unknown(dataset_id: str) -> InvalidParameterError:
    from r2wrap.datasets.ids import SHIPPED

    found = list(list_dataset_ids())
    valid = found + [i for i in SHIPPED if i not in found]
    roots = ", ".join(str(r) for r in search_roots()) or "(none exist)"
    return InvalidParameterError(
        f"unknown dataset {dataset_id!r}; valid: {', '.join(valid)} (searched {roots}; "
        "build one with `r2wrap datasets build TASK`)"
    )


def open_checked(folder: Path) -> Any:
    """Open the Minari dataset in ``folder`` (holding ``data/``) and check its episode count.

    Raises:
        CorruptDatasetError: unreadable metadata or HDF5 file (naming it), or an episode count that
            disagrees with the metadata.
    """
    minari = require("minari")
    h5py = require("h5py")
    data = folder / "data"
    meta_path, h5_path = data / "metadata.json", data / "main_data.hdf5"
    try:
        json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        raise CorruptDatasetError(f"{meta_path} is missing or not valid JSON ({exc})") from None
    if not h5_path.is_file():
        raise CorruptDatasetError(f"{h5_path} is missing")
    try:
        with h5py.File(h5_path, "r") as f:
            n_groups = len(f.keys())
        dataset = minari.MinariDataset(str(data))
    except Exception as exc:  # h5py raises OSError, KeyError, ValueError...; Minari asserts
        raise CorruptDatasetError(f"{h5_path} cannot be read: it is truncated or corrupted ({exc})") from None
    if n_groups != dataset.total_episodes:
        raise CorruptDatasetError(f"{h5_path} holds {n_groups} episodes but {meta_path} says {dataset.total_episodes}")
    return dataset


def load(dataset_id: str) -> Any:
    """Load an r2wrap dataset as a ``minari.MinariDataset``.

    Note:
        Searched, in order: ``MINARI_DATASETS_PATH`` (when set), ``R2WRAP_DATASETS_PATH`` (when
        set), the repository's ``datasets/minari`` folder (the shipped datasets; found relative to
        the installed package, so an editable install or a source checkout needs no setting), and
        Minari's default ``~/.minari/datasets`` (when ``MINARI_DATASETS_PATH`` is unset). A wheel does
        not carry it: point ``R2WRAP_DATASETS_PATH`` at a clone's ``datasets/minari`` or rebuild
        them with ``r2wrap datasets build``.

    Example:
        >>> ds = load("r2wrap/metaworld-reach-v3/expert-v0")
        >>> ds.total_episodes, ds.storage.metadata["success_reward"]
        (100, 100.0)

    Raises:
        InvalidParameterError: an id found nowhere; the message lists the valid ones.
        CorruptDatasetError: the files are there but unreadable (the message names the file).
    """
    folder = dataset_dir(str(dataset_id))
    if folder is None:
        raise _unknown(str(dataset_id))
    return open_checked(folder)


def _file_of(dataset: Any) -> str:
    try:
        return str(Path(dataset.storage.data_path) / "main_data.hdf5")
    except AttributeError:
        return repr(dataset)


def iter_episodes(dataset: Any) -> Iterator[Any]:
    """Iterate a dataset's episodes; a read error becomes :class:`CorruptDatasetError` naming the file."""
    it = iter(dataset.iterate_episodes())
    while True:
        try:
            episode = next(it)
        except StopIteration:
            return
        except Exception as exc:  # a damaged chunk surfaces only when it is read
            raise CorruptDatasetError(
                f"{_file_of(dataset)} cannot be read: it is truncated or corrupted ({type(exc).__name__}: {exc})"
            ) from None
        yield episode
