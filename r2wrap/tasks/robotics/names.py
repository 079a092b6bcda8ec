"""The Fetch tasks' names and time limits (no Gymnasium-Robotics import)."""

from __future__ import annotations

__all__ = ["FETCH_TASKS"]

#: The Fetch tasks (Gymnasium-Robotics 1.4.2 ids) and their time limits (Gymnasium-Robotics' own, 50 steps).
FETCH_TASKS: dict[str, int] = dict.fromkeys(
    ("FetchReach-v4", "FetchPush-v4", "FetchSlide-v4", "FetchPickAndPlace-v4"), 50
)
