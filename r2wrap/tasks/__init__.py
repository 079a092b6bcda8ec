"""The tasks in R² form, by suite, registered with Gymnasium under string entry points.

``import r2wrap.tasks`` registers every task (``r2wrap/MetaWorld-<task>`` for the 50 Meta-World v3
tasks, ``r2wrap/PyBullet-<task>`` for the four PyBullet ones) without importing a simulator;
building one (:func:`make_env`, ``gym.make``) needs its suite's extra: ``pip install
"r2wrap[metaworld]"`` or ``"r2wrap[pybullet]"``.

Example:
    >>> import gymnasium as gym
    >>> import r2wrap.tasks
    >>> len(r2wrap.tasks.METAWORLD.tasks), "r2wrap/MetaWorld-sweep-into-v3" in gym.registry
    (50, True)
    >>> r2wrap.tasks.PYBULLET.tasks[0], "r2wrap/PyBullet-reach-target-v0" in gym.registry
    ('pybullet/reach-target-v0', True)
"""

from __future__ import annotations

from r2wrap.tasks.names import EPISODE_LIMITS, METAWORLD, METAWORLD_V3, Suite
from r2wrap.tasks.pybullet.names import PYBULLET
from r2wrap.tasks.registry import SUITES, TASKS, episode_limit, gym_id, make_env, register_tasks, resolve_task, suite_of

__all__ = [
    "EPISODE_LIMITS",
    "METAWORLD",
    "METAWORLD_V3",
    "PYBULLET",
    "SUITES",
    "TASKS",
    "Suite",
    "episode_limit",
    "gym_id",
    "make_env",
    "register_tasks",
    "resolve_task",
    "suite_of",
]

register_tasks()
