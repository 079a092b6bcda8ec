"""Deprecated: the scripted experts moved to their suites, and :func:`for_task` to ``r2wrap.tasks``.

Each suite's expert is part of its entry (:attr:`r2wrap.tasks.Suite.expert`):
:class:`r2wrap.tasks.metaworld.experts.Expert`, :class:`r2wrap.tasks.pybullet.experts.WaypointExpert`,
:class:`r2wrap.tasks.robotics.experts.FetchExpert`. ``r2wrap.tasks.for_task`` and
``r2wrap.tasks.EXPERT_VERSIONS`` replace this module's; every name here warns with a
``DeprecationWarning`` and hands the new one on.
"""

from __future__ import annotations

import warnings
from typing import Any

# Handed on by __getattr__ (PEP 562), which warns at each use.
__all__ = ["EXPERT_VERSIONS", "FACTORIES", "Expert", "FingersReachPolicy", "for_task"]  # noqa: F822


def __getattr__(name: str) -> Any:
    from r2wrap.tasks._deprecated import check_moved, moved

    check_moved(__name__, name, (*__all__, "FINGERS_BELOW_HAND"))
    from r2wrap import tasks
    from r2wrap.tasks.metaworld import experts

    if name == "FACTORIES":  # the "module:callable" strings the suites' entries replace
        warnings.warn(
            "r2wrap.experts.FACTORIES is deprecated; a suite's expert is r2wrap.tasks.SUITES[prefix].expert",
            DeprecationWarning,
            stacklevel=2,
        )
        return {
            prefix: f"{suite.expert.__module__}:{suite.expert.__qualname__}"
            for prefix, suite in tasks.SUITES.items()
            if suite.expert is not None
        }
    return moved(__name__, name, tasks if name in ("EXPERT_VERSIONS", "for_task") else experts)
