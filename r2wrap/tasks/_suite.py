"""What a task suite is (:class:`Suite`), and the name checks every suite shares; nothing of a suite here.

Each suite (``r2wrap.tasks.metaworld``, ``.pybullet``, ``.robotics``) declares one :class:`Suite` in its
``__init__``; :mod:`r2wrap.tasks.registry` reads them. This module imports no suite, so a suite's
modules can use it without reaching the registry.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from r2wrap.errors import InvalidParameterError

__all__ = ["ExpertFactory", "Suite", "check_expert_version", "unknown_task"]

#: A suite's expert: ``factory(task, noise=, seed=)`` (and ``version=`` where the suite has versions)
#: returns ``obs -> action``, float32 in the action space, with a ``rng`` attribute for its noise.
ExpertFactory = Callable[..., Callable[[Any], NDArray[np.float32]]]


@dataclass(frozen=True)
class Suite:
    """One family of tasks: its prefix, task names, time limits, Gymnasium registration and expert.

    Note:
        The env class named by ``entry_point`` is built as ``cls(task=<name>, **env_options)`` (the
        name without the prefix) and must have ``seed_next_reset(seed)``, which seeds the task
        without resetting (:func:`r2wrap.tasks.make_env` calls it), and no old-gym ``seed()``.
        ``max_episode_steps`` is always an option (the Gymnasium ``TimeLimit``); the others are
        ``env_options``. ``r2wrap.tasks.for_task`` builds the suite's ``expert``.

    Example:
        >>> from r2wrap.tasks import METAWORLD
        >>> METAWORLD.tasks[:2], METAWORLD.gym_id("reach-v3"), METAWORLD.limits["reach-v3"]
        (('metaworld/assembly-v3', 'metaworld/basketball-v3'), 'r2wrap/MetaWorld-reach-v3', 150)

    Args:
        prefix: the names' prefix without the slash (``"metaworld"``).
        limits: task name (without the prefix) -> time limit in steps, in listing order.
        gym_prefix: the Gymnasium id of a task is ``gym_prefix + name``.
        entry_point: ``"module:Class"`` of the env (a string, so ``env.spec`` serializes).
        env_options: the keyword options of :func:`~r2wrap.tasks.make_env` that go to the env class.
        bare_names: whether a name without the prefix resolves to this suite (Meta-World's do).
        requirement: the extra that installs the simulator (``pip install "r2wrap[<extra>]"``).
        expert: the scripted expert's factory, ``expert(task, noise=, seed=)`` (None: the suite has none).
        expert_versions: task name (without the prefix) -> {version: policy class} for the experts
            beyond version 0 (``expert`` is then also given ``version=``).
        simulator: the module the extra installs (``"gymnasium_robotics"``), imported only when a
            task is built.
    """

    prefix: str
    limits: Mapping[str, int]
    gym_prefix: str
    entry_point: str
    env_options: tuple[str, ...]
    bare_names: bool = False
    requirement: str = ""
    expert: ExpertFactory | None = None
    expert_versions: Mapping[str, Mapping[int, type]] = field(default_factory=dict)
    simulator: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        """The task names without the prefix, in listing order."""
        return tuple(self.limits)

    @property
    def tasks(self) -> tuple[str, ...]:
        """The full task names, ``"<prefix>/<name>"``."""
        return tuple(f"{self.prefix}/{name}" for name in self.limits)

    def gym_id(self, name: str) -> str:
        """The Gymnasium id of the task ``name`` (without the prefix)."""
        return f"{self.gym_prefix}{name}"


def unknown_task(task: object, tasks: Sequence[str]) -> InvalidParameterError:
    """The error for a name that is none of ``tasks``: close matches first, then every other task.

    The close matches are looked for among the tasks of the prefix the name gives (all of them when
    it gives none or an unknown one), by the part after the last slash.

    Example:
        >>> print(unknown_task("metaworld/rech-v3", ["metaworld/reach-v3", "metaworld/push-v3"]))
        unknown task 'metaworld/rech-v3'; closest: metaworld/reach-v3; valid tasks: metaworld/push-v3
    """
    prefix, _, bare = str(task).rpartition("/")
    pool = [t for t in tasks if not prefix or t.startswith(f"{prefix}/")] or list(tasks)
    by_bare = {t.rsplit("/", 1)[-1]: t for t in pool}
    close = [by_bare[b] for b in difflib.get_close_matches(bare, list(by_bare), n=3, cutoff=0.6)]
    rest = [t for t in tasks if t not in close]
    head = f"closest: {', '.join(close)}; " if close else ""
    return InvalidParameterError(f"unknown task {task!r}; {head}valid tasks: {', '.join(rest)}")


def check_expert_version(task: str, version: object, versions: Mapping[int, object]) -> int:
    """``version`` if it is 0 or one of ``versions`` (the task's experts beyond version 0).

    Example:
        >>> check_expert_version("metaworld/push-v3", 0, {})
        0
        >>> check_expert_version("metaworld/push-v3", 1, {})
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: metaworld/push-v3 has no expert version 1; valid: 0

    Raises:
        InvalidParameterError: any other version (a bool or a non-integer included).
    """
    valid = [0, *versions]
    if isinstance(version, bool) or not isinstance(version, int) or version not in valid:
        raise InvalidParameterError(f"{task} has no expert version {version!r}; valid: {', '.join(map(str, valid))}")
    return version
