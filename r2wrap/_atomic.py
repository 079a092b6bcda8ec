"""Crash-safe writes of one file: into a temporary sibling, then renamed over the target.

A reader (another process, or this one after a crash or a Ctrl-C) sees the old file or the new
one, never a half-written one: ``os.replace`` is atomic on POSIX and Windows when both paths are on
one file system, which a sibling is.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "atomic_write_text"]


@contextlib.contextmanager
def atomic_path(path: Path, suffix: str = "") -> Iterator[Path]:
    """A temporary sibling of ``path`` to write; renamed over ``path`` when the block ends.

    Note:
        The name is ``.<name>.tmp-<pid><suffix>`` (hidden, one per process); ``suffix`` keeps an
        extension a writer reads the format from (``".png"`` for Matplotlib's ``savefig``). If the
        block raises, the temporary file is removed and ``path`` is left as it was.

    Example:
        >>> import tempfile
        >>> target = Path(tempfile.mkdtemp()) / "out.txt"
        >>> with atomic_path(target) as tmp:
        ...     _ = tmp.write_text("new")
        >>> target.read_text(), sorted(p.name for p in target.parent.iterdir())
        ('new', ['out.txt'])
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}{suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)  # there only when the block failed


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through :func:`atomic_path`, flushed to disk before the rename."""
    with atomic_path(path) as tmp, open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
