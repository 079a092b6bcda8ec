"""The tasks in R² form, by suite, registered with Gymnasium under string entry points.

``import r2wrap.tasks`` registers every task (``r2wrap/MetaWorld-<task>`` for the 50 Meta-World v3
tasks, ``r2wrap/PyBullet-<task>`` for the four PyBullet ones, ``r2wrap/Robotics-<task>`` for the
four Fetch ones) without importing a simulator; building one (:func:`make_env`, ``gym.make``) needs
its suite's extra: ``pip install "r2wrap[metaworld]"``, ``"r2wrap[pybullet]"`` or ``"r2wrap[robotics]"``.

Each suite is a package laid out alike: ``names`` (its task names and time limits), ``env`` (its
Gymnasium env), ``experts`` (its scripted expert) and, in its ``__init__``, its :class:`Suite`
entry, which :mod:`r2wrap.tasks.registry` reads.

Example:
    >>> import gymnasium as gym
    >>> import r2wrap.tasks
    >>> len(r2wrap.tasks.METAWORLD.tasks), "r2wrap/MetaWorld-sweep-into-v3" in gym.registry
    (50, True)
    >>> r2wrap.tasks.PYBULLET.tasks[0], "r2wrap/PyBullet-reach-target-v0" in gym.registry
    ('pybullet/reach-target-v0', True)
"""

from __future__ import annotations

from r2wrap.tasks._suite import Suite
from r2wrap.tasks.metaworld import EPISODE_LIMITS, METAWORLD, METAWORLD_V3
from r2wrap.tasks.pybullet import PYBULLET
from r2wrap.tasks.registry import (
    EXPERT_VERSIONS,
    SUITES,
    TASKS,
    episode_limit,
    for_task,
    gym_id,
    make_env,
    register_tasks,
    resolve_task,
    suite_of,
)
from r2wrap.tasks.robotics import ROBOTICS

__all__ = [
    "EPISODE_LIMITS",
    "EXPERT_VERSIONS",
    "METAWORLD",
    "METAWORLD_V3",
    "PYBULLET",
    "ROBOTICS",
    "SUITES",
    "TASKS",
    "Suite",
    "episode_limit",
    "for_task",
    "gym_id",
    "make_env",
    "register_tasks",
    "resolve_task",
    "suite_of",
]

register_tasks()
