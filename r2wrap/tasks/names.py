"""Deprecated: the Meta-World names moved to :mod:`r2wrap.tasks.metaworld`, :class:`Suite` to ``r2wrap.tasks``."""

from __future__ import annotations

from typing import Any

from r2wrap.tasks._deprecated import check_moved, moved


def __getattr__(name: str) -> Any:
    check_moved(__name__, name, ("EPISODE_LIMITS", "METAWORLD", "METAWORLD_V3", "Suite", "metaworld_name"))
    from r2wrap import tasks
    from r2wrap.tasks import metaworld

    return moved(__name__, name, tasks if name == "Suite" else metaworld)
