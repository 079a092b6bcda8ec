"""Deprecated: the Fetch experts moved to :mod:`r2wrap.tasks.robotics.experts`."""

from __future__ import annotations

from typing import Any

from r2wrap.tasks._deprecated import check_moved, moved

_NAMES = ("PLANS", "FetchExpert", "pick_and_place", "push", "reach", "slide")
_CONSTANTS = ("CLEARANCE", "CLOSE", "CONTACT", "OPEN", "SLIDE_DECELERATION", "STEP")


def __getattr__(name: str) -> Any:
    check_moved(__name__, name, (*_NAMES, *_CONSTANTS))
    from r2wrap.tasks.robotics import experts

    return moved(__name__, name, experts)
