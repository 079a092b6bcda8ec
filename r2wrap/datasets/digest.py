"""Checksums: of the files (``SHA256SUMS``) and of the arrays a dataset holds (its content digest)."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CHECKSUM_FILE", "content_digest", "episode_differences", "file_sha256", "read_checksums", "write_checksums"]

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


#: How far a float info may move between two builds of the same episodes. Meta-World's logged dense
#: reward goes through numpy's SIMD kernels, whose last bits depend on the CPU (with numpy 2.4.6, a CPU
#: without AVX-512 rebuilds the shipped reach datasets with ``infos/env_reward`` different in its last bits).
FLOAT_INFO_TOLERANCE = 1e-12


def episode_differences(got: Iterable[Any], want: Iterable[Any]) -> list[str]:
    """What differs between two datasets' episodes (empty: the same episodes).

    Observations, actions, rewards, terminations, truncations and non-float infos must be equal bit for
    bit (dtype included); float infos, which are logged and never trained on, within
    :data:`FLOAT_INFO_TOLERANCE`. Unlike :func:`content_digest`, this holds across CPUs.

    Example:
        >>> from types import SimpleNamespace
        >>> def ep(r): return SimpleNamespace(observations=np.zeros((2, 3)), actions=np.zeros((1, 1)),
        ...     rewards=np.zeros(1), terminations=np.ones(1, bool), truncations=np.zeros(1, bool),
        ...     infos={"env_reward": np.array([r])})
        >>> episode_differences([ep(1.0)], [ep(1.0 + 1e-15)])
        []
        >>> episode_differences([ep(1.0)], [ep(1.1)])
        ['episode 0: infos/env_reward']
    """
    got, want = list(got), list(want)
    if len(got) != len(want):
        return [f"{len(got)} episodes, {len(want)} wanted"]
    out = []
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        for name in ("observations", "actions", "rewards", "terminations", "truncations"):
            x, y = np.asarray(getattr(g, name)), np.asarray(getattr(w, name))
            if x.dtype != y.dtype or not np.array_equal(x, y):
                out.append(f"episode {i}: {name}")
        g_infos, w_infos = getattr(g, "infos", None) or {}, getattr(w, "infos", None) or {}
        if sorted(g_infos) != sorted(w_infos):
            out.append(f"episode {i}: info keys {sorted(g_infos)}, {sorted(w_infos)} wanted")
            continue
        for key in sorted(w_infos):
            x, y = np.asarray(g_infos[key]), np.asarray(w_infos[key])
            if x.dtype.kind == "f" and y.dtype.kind == "f":
                same = x.shape == y.shape and np.allclose(
                    x, y, rtol=FLOAT_INFO_TOLERANCE, atol=FLOAT_INFO_TOLERANCE, equal_nan=True
                )
            else:
                same = x.dtype == y.dtype and np.array_equal(x, y)
            if not same:
                out.append(f"episode {i}: infos/{key}")
    return out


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
