"""The Gymnasium entry point of the Meta-World tasks, ``r2wrap.tasks.metaworld_env:MetaWorldTask``.

The env lives in :mod:`r2wrap.tasks.metaworld.env`. This module hands :class:`MetaWorldTask` on
because the registrations and the shipped datasets' env specs name it (``recover_environment()``
imports it); its other names are deprecated aliases of that module's.
"""

from __future__ import annotations

from typing import Any

from r2wrap.tasks._deprecated import check_moved, moved
from r2wrap.tasks.metaworld.env import MetaWorldTask

__all__ = ["MetaWorldTask"]


def __getattr__(name: str) -> Any:
    check_moved(__name__, name, ("GOAL", "HAND", "OBJECT", "RAW_DIM", "RELATIVE_DIM", "Obs"))
    from r2wrap.tasks.metaworld import env

    return moved(__name__, name, env)
