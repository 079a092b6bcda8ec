"""Meta-World v3 tasks in R² form, registered with Gymnasium under string entry points.

``import r2wrap.tasks`` registers ``r2wrap/MetaWorld-<task>`` for every v3 task without importing
Meta-World; building one (:func:`make_env`, ``gym.make``) needs ``pip install "r2wrap[metaworld]"``.

Example:
    >>> import gymnasium as gym
    >>> import r2wrap.tasks
    >>> len(r2wrap.tasks.TASKS), "r2wrap/MetaWorld-sweep-into-v3" in gym.registry
    (50, True)
"""

from __future__ import annotations

from r2wrap.tasks.names import EPISODE_LIMITS, METAWORLD_V3, TASKS, episode_limit, gym_id, resolve_task
from r2wrap.tasks.registry import make_env, register_tasks

__all__ = [
    "EPISODE_LIMITS",
    "METAWORLD_V3",
    "TASKS",
    "episode_limit",
    "gym_id",
    "make_env",
    "register_tasks",
    "resolve_task",
]

register_tasks()
