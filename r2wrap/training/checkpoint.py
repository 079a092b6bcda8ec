"""Crash-safe checkpoint folders: written aside, renamed into place, then pointed at.

A checkpoint is a folder ``checkpoints/step-<N>/`` whose files the caller writes; ``meta.json``
is written last, so a folder without it is incomplete. The sequence is:

1. write everything into ``checkpoints/.tmp-step-<N>-<pid>/`` and fsync it;
2. rename it to ``checkpoints/step-<N>/`` (one ``rename``, atomic on POSIX);
3. atomically replace ``checkpoints/LATEST`` (a one-line file naming it);
4. only then delete the older checkpoint folders.

A kill at any point leaves ``LATEST`` naming a complete checkpoint (the old or the new one); a
``.tmp-*`` folder left behind is removed by the next :func:`latest_checkpoint`.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from r2wrap._atomic import atomic_write_text
from r2wrap.errors import InvalidParameterError, R2Error

__all__ = ["CheckpointWriteError", "latest_checkpoint", "read_meta", "write_checkpoint"]

LATEST = "LATEST"
META = "meta.json"


class CheckpointWriteError(R2Error, OSError):
    """A checkpoint could not be written (full disk, permissions); the previous one is intact."""


def _name(step: int) -> str:
    return f"step-{int(step):09d}"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_checkpoint(
    root: Path, step: int, write_files: Callable[[Path], None], meta: dict[str, Any] | None = None, *, keep: int = 1
) -> Path:
    """Write a checkpoint of ``step`` under ``root`` with ``write_files(folder)``; returns its folder.

    Example:
        >>> import tempfile; root = Path(tempfile.mkdtemp())
        >>> p = write_checkpoint(root, 5, lambda d: (d / "x.txt").write_text("five"))
        >>> p = write_checkpoint(root, 9, lambda d: (d / "x.txt").write_text("nine"))
        >>> latest_checkpoint(root).name, sorted(q.name for q in root.iterdir())
        ('step-000000009', ['LATEST', 'step-000000009'])

    Raises:
        CheckpointWriteError: an OS error while writing; the temporary folder is removed and the
            previous checkpoint stays the latest.
    """
    tmp = root / f".tmp-{_name(step)}-{os.getpid()}"
    final, n = root / _name(step), 0
    while final.exists():  # the same step again (a resumed run re-reaching it): a new name, never a swap
        n += 1
        final = root / f"{_name(step)}-{n}"
    try:
        root.mkdir(parents=True, exist_ok=True)
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        write_files(tmp)
        files = {p.name: p.stat().st_size for p in sorted(tmp.iterdir())}
        info = {
            "format": 1,
            "step": int(step),
            "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "files": files,
            **(meta or {}),
        }
        with open(tmp / META, "w") as f:
            json.dump(info, f, indent=2)
        for p in tmp.iterdir():
            with open(p, "rb") as f:
                os.fsync(f.fileno())
        _fsync_dir(tmp)
        os.rename(tmp, final)
        _fsync_dir(root)
        atomic_write_text(root / LATEST, final.name + "\n")
        _fsync_dir(root)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise CheckpointWriteError(
            f"could not write the checkpoint of step {step} in {str(root)!r} ({exc.strerror or exc}); "
            "the previous checkpoint is intact, resume from it with --resume once the cause is fixed"
        ) from None
    _prune(root, keep=keep, current=final.name)
    return final


def _complete(path: Path) -> bool:
    return path.is_dir() and (path / META).is_file()


def _prune(root: Path, *, keep: int, current: str) -> None:
    done = sorted(p for p in root.glob("step-*") if _complete(p))
    for p in done[: max(0, len(done) - max(1, keep))]:
        if p.name != current:
            shutil.rmtree(p, ignore_errors=True)


def latest_checkpoint(root: Path) -> Path | None:
    """The last complete checkpoint under ``root`` (None if there is none); clears stale temporaries."""
    if not root.is_dir():
        return None
    for stale in root.glob(".tmp-*"):
        shutil.rmtree(stale, ignore_errors=True)
    pointer = root / LATEST
    if pointer.is_file():
        named = root / pointer.read_text().strip()
        if named.name.startswith("step-") and _complete(named):
            return named
    done = sorted(p for p in root.glob("step-*") if _complete(p))
    return done[-1] if done else None


def read_meta(checkpoint: Path) -> dict[str, Any]:
    """The ``meta.json`` of a checkpoint.

    Raises:
        InvalidParameterError: it is missing or not JSON.
    """
    try:
        return dict(json.loads((checkpoint / META).read_text()))
    except (OSError, ValueError) as exc:
        raise InvalidParameterError(f"checkpoint {str(checkpoint)!r} is unreadable: {exc}") from None
