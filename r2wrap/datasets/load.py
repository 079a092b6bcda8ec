"""``load(id)``: open an r2wrap dataset wherever it lies, refusing a damaged or altered one."""

from __future__ import annotations

import difflib
import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap._deps import require
from r2wrap._validate import check_flag
from r2wrap.datasets.digest import content_digest, file_sha256, read_checksums
from r2wrap.datasets.location import dataset_dir, in_clone, list_dataset_ids, search_locations
from r2wrap.errors import CorruptDatasetError, InvalidParameterError

__all__ = [
    "CorruptDatasetError",
    "build_command",
    "check_content",
    "iter_episodes",
    "load",
    "not_found_error",
    "open_checked",
]


def build_command(dataset_id: str) -> str | None:
    """The ``r2wrap datasets build`` line that writes ``dataset_id``, or None when no expert records it.

    Example:
        >>> build_command("r2wrap/metaworld-reach-v3/expert-v1")
        'r2wrap datasets build metaworld/reach-v3 --expert-version 1'
        >>> build_command("r2wrap/metaworld-reach-v3/expert-v7") is None  # reach-v3 has experts 0 and 1
        True
    """
    from r2wrap.datasets.ids import dataset_version, parse_dataset_id
    from r2wrap.tasks import EXPERT_VERSIONS

    try:
        task, noise = parse_dataset_id(dataset_id)
        version = dataset_version(dataset_id)
    except InvalidParameterError:
        return None
    if version != 0 and version not in EXPERT_VERSIONS.get(task, {}):
        return None
    return "r2wrap datasets build " + " ".join(
        [task, *([f"--noise {noise:g}"] if noise else []), *([f"--expert-version {version}"] if version else [])]
    )


def not_found_error(dataset_id: str) -> InvalidParameterError:
    """The error for a dataset found nowhere: every place looked in, and how to get it.

    Note:
        A shipped id says ``pip install "r2wrap[datasets]"`` and the build command; an id an expert
        can record (``r2wrap/metaworld-push-v3/expert-v0``) says the build command; any other id is
        unknown, with the closest known ids (``difflib``) and the valid ones.

    Example:
        >>> print(str(not_found_error("r2wrap/metaworld-reach-v3/expert-v9")).split("; valid")[0])
        unknown dataset 'r2wrap/metaworld-reach-v3/expert-v9'; closest: r2wrap/metaworld-reach-v3/expert-v1
        >>> print(str(not_found_error("r2wrap/metaworld-push-v3/expert-v0")).split(". ")[-1].split(" (")[0])
        Build it with `r2wrap datasets build metaworld/push-v3`
    """
    from r2wrap.datasets.ids import SHIPPED

    found = list(list_dataset_ids())
    known = found + [i for i in SHIPPED if i not in found]
    looked = f"looked in: {'; '.join(loc.describe() for loc in search_locations())}"
    build = build_command(dataset_id)
    if dataset_id in SHIPPED:
        clone = " (in a clone: python datasets/build_all.py)" if in_clone() else ""
        return InvalidParameterError(
            f"dataset {dataset_id!r} ships with r2wrap but is not installed ({looked}). Install it with "
            f'pip install "r2wrap[datasets]", or rebuild it with `{build}`{clone}'
        )
    if build is not None:
        return InvalidParameterError(
            f"dataset {dataset_id!r} was not found ({looked}). Build it with `{build}` "
            "(it writes to $MINARI_DATASETS_PATH, else ~/.minari/datasets)"
        )
    close = difflib.get_close_matches(dataset_id, known, n=1, cutoff=0.8)
    head = f"closest: {close[0]}; " if close else ""
    return InvalidParameterError(
        f"unknown dataset {dataset_id!r}; {head}valid: {', '.join(known)} ({looked}; "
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


def load(dataset_id: str, *, verify: bool = True) -> Any:
    """Load an r2wrap dataset as a ``minari.MinariDataset``, checking its arrays against its digest.

    Note:
        Searched, in order (the first that has the id wins): ``$MINARI_DATASETS_PATH`` (when set),
        ``$R2WRAP_DATASETS_PATH`` (when set), the source tree's ``datasets/minari`` (only when r2wrap
        is imported from a clone, so an editable install needs no setting), the installed
        ``r2wrap-datasets`` package (``pip install "r2wrap[datasets]"``, found through
        ``importlib.resources``), and Minari's default ``~/.minari/datasets`` (when
        ``MINARI_DATASETS_PATH`` is unset). :func:`r2wrap.datasets.location.search_locations` lists
        them; an id found nowhere raises an error naming each place and how to get the dataset.

        With ``verify=True`` (the default) every episode is read once and the content digest of its
        arrays is compared with the ``content_sha256`` that the build stored in the metadata (about
        0.1 s for a 100-episode Meta-World dataset): flipped bytes that leave the HDF5 file readable
        would otherwise load as wrong observations without a word. A dataset without
        ``content_sha256`` (built by another tool) is not checked. ``r2wrap datasets verify`` runs
        this check and more (file checksums, spaces, success claims).

    Example:
        >>> ds = load("r2wrap/metaworld-reach-v3/expert-v0")
        >>> ds.total_episodes, ds.storage.metadata["success_reward"]
        (100, 100.0)

    Args:
        dataset_id: an r2wrap dataset id (``r2wrap datasets list`` shows those found).
        verify: check the arrays against the metadata's content digest (False: trust the file).

    Raises:
        InvalidParameterError: an id found nowhere (the message names every place looked in and how
            to install or build it; for an id no expert records, the closest known id and the valid
            ones), or a ``verify`` that is not a bool.
        CorruptDatasetError: the files are there but unreadable, or their arrays differ from the
            digest (the message names the file and both digests).
    """
    check_flag("verify", verify)
    folder = dataset_dir(str(dataset_id))
    if folder is None:
        raise not_found_error(str(dataset_id))
    dataset = open_checked(folder)
    if verify:
        check_content(dataset, list(iter_episodes(dataset)))
    return dataset


def _is_whole(dataset: Any, episodes: Sequence[Any]) -> bool:
    # The digest covers every episode in order; a filtered or sampled dataset has another one.
    indices = getattr(dataset, "episode_indices", None)
    total = getattr(getattr(dataset, "storage", None), "total_episodes", len(episodes))
    if len(episodes) != total:
        return False
    return indices is None or np.array_equal(np.asarray(indices), np.arange(total))


def _checksum_note(data: Path, dataset_id: str | None) -> str:
    # Say whether the file bytes or the metadata changed, where a SHA256SUMS beside the root says.
    if not dataset_id:
        return ""
    root = data.parents[len(Path(dataset_id).parts)]
    sums = read_checksums(root)
    notes = []
    for name in ("main_data.hdf5", "metadata.json"):
        want = sums.get(f"{dataset_id}/data/{name}")
        if want is not None and (data / name).is_file():
            same = file_sha256(data / name) == want
            notes.append(f"{name} {'matches' if same else 'differs from'} {root / 'SHA256SUMS'}")
    return f"; {', '.join(notes)}" if notes else ""


def check_content(dataset: Any, episodes: Sequence[Any]) -> None:
    """Raise unless ``episodes`` (all of ``dataset``'s, in order) match its ``content_sha256``.

    Note:
        Nothing is checked when the metadata has no ``content_sha256`` or when ``episodes`` is not
        the whole dataset (after ``filter_episodes``, say): the digest covers every episode.

    Example:
        >>> ds = load("r2wrap/metaworld-reach-v3/expert-v0", verify=False)
        >>> check_content(ds, list(iter_episodes(ds)))  # intact: no error

    Args:
        dataset: a ``minari.MinariDataset``.
        episodes: its episodes, as read (``list(iter_episodes(dataset))``).

    Raises:
        CorruptDatasetError: the arrays differ from the digest; the message names ``main_data.hdf5``,
            the digest found and the one ``metadata.json`` records.
    """
    storage = getattr(dataset, "storage", None)
    meta = getattr(storage, "metadata", None) or {}
    want = meta.get("content_sha256")
    if want is None or not _is_whole(dataset, episodes):
        return
    got = content_digest(episodes)
    if got == want:
        return
    data = Path(storage.data_path)  # type: ignore[union-attr]
    raise CorruptDatasetError(
        f"{data / 'main_data.hdf5'} holds other arrays than {data / 'metadata.json'} records: the content "
        f"sha256 of its {len(episodes)} episodes (observations, actions, rewards, terminations, truncations, "
        f"infos) is {got[:16]}..., content_sha256 says {want[:16]}...{_checksum_note(data, meta.get('dataset_id'))}. "
        "Rebuild it (`r2wrap datasets build TASK --force`) or restore it from the repository; "
        "load(..., verify=False) opens it unchecked"
    )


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
