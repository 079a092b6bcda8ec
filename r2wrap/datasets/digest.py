"""Checksums: of the files (``SHA256SUMS``) and of the arrays a dataset holds (its content digest)."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CHECKSUM_FILE", "content_digest", "file_sha256", "read_checksums", "write_checksums"]

#: The checksum file beside the shipped datasets, in ``sha256sum`` format (``sha256sum -c SHA256SUMS``).
CHECKSUM_FILE = "SHA256SUMS"


def file_sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _update(h: Any, name: str, value: Any) -> None:
    if isinstance(value, Mapping):  # Dict observations: each key's array, keys in sorted order
        for key in sorted(value):
            _update(h, f"{name}/{key}", value[key])
        return
    arr = np.ascontiguousarray(np.asarray(value))
    h.update(f"{name}:{arr.dtype.str}:{arr.shape};".encode())
    h.update(arr.tobytes())


def content_digest(episodes: Iterable[Any]) -> str:
    """A SHA-256 over every episode's arrays (dtype, shape and values), independent of HDF5 layout.

    Two datasets with the same digest hold the same observations, actions, rewards, terminations,
    truncations and infos, in the same order, even if their files differ byte-wise (h5py version,
    chunking, timestamps). Dict observations are digested key by key (``observations/<key>``, keys
    sorted); an array observation gives the digest it always gave.

    Example:
        >>> from types import SimpleNamespace
        >>> ep = SimpleNamespace(observations=np.zeros((2, 3)), actions=np.zeros((1, 1)), rewards=np.zeros(1),
        ...     terminations=np.ones(1, bool), truncations=np.zeros(1, bool), infos={})
        >>> content_digest([ep])[:12]
        'be44fc02accb'
    """
    h = hashlib.sha256()
    for ep in episodes:
        for name in ("observations", "actions", "rewards", "terminations", "truncations"):
            _update(h, name, getattr(ep, name))
        infos = getattr(ep, "infos", None) or {}
        for key in sorted(infos):
            _update(h, f"infos/{key}", infos[key])
    return h.hexdigest()


def read_checksums(root: Path) -> dict[str, str]:
    """``relative path -> sha256`` from ``root/SHA256SUMS`` (empty when there is none)."""
    path = root / CHECKSUM_FILE
    if not path.is_file():
        return {}
    out = {}
    for line in path.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            digest, _, name = line.partition("  ")
            out[name.strip()] = digest.strip()
    return out


def write_checksums(root: Path, dataset_ids: Iterable[str]) -> Path:
    """Write ``root/SHA256SUMS`` for every file of the given datasets (sorted, ``sha256sum`` format)."""
    lines = []
    for ds_id in dataset_ids:
        for f in sorted((root / ds_id).rglob("*")):
            if f.is_file():
                lines.append(f"{file_sha256(f)}  {f.relative_to(root).as_posix()}")
    path = root / CHECKSUM_FILE
    path.write_text("\n".join(sorted(lines, key=lambda s: s.split("  ", 1)[1])) + "\n")
    return path
