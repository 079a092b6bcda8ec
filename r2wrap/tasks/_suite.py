"""What a task suite is (:class:`Suite`), and the name checks every suite shares; nothing of a suite here.

Each suite (``r2wrap.tasks.metaworld``, ``.pybullet``, ``.robotics``) declares one :class:`Suite` in its
``__init__``; :mod:`r2wrap.tasks.registry` reads them. This module imports no suite, so a suite's
modules can use it without reaching the registry.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from r2wrap._validate import check_number
from r2wrap.errors import InvalidParameterError

__all__ = ["ExpertFactory", "ScriptedExpert", "Suite", "check_expert_version", "suite_name", "unknown_task"]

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


def unknown_task(task: object, tasks: Sequence[str], label: str = "") -> InvalidParameterError:
    """The error for a name that is none of ``tasks``: close matches first, then every other task.

    The close matches are looked for among the tasks of the prefix the name gives (all of them when
    it gives none or an unknown one), by the part after the last slash. ``label`` names the suite
    (``"unknown PyBullet task"``) where only one suite's tasks are valid.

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
    kind = f"{label} task" if label else "task"
    return InvalidParameterError(f"unknown {kind} {task!r}; {head}valid tasks: {', '.join(rest)}")


def suite_name(task: object, prefix: str, names: Collection[str], label: str) -> str:
    """The name without the prefix of one of a suite's tasks, given with or without its prefix.

    Example:
        >>> suite_name("robotics/FetchPush-v4", "robotics", ["FetchPush-v4"], "Fetch")
        'FetchPush-v4'
        >>> suite_name("FetchPsh-v4", "robotics", ["FetchPush-v4"], "Fetch")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown Fetch task 'FetchPsh-v4'; closest: robotics/FetchPush-v4; ...

    Raises:
        InvalidParameterError: none of ``names`` (the close ones and every valid task named, by ``label``).
    """
    name = str(task).removeprefix(f"{prefix}/")
    if isinstance(task, str) and name in names:
        return name
    raise unknown_task(task, [f"{prefix}/{n}" for n in names], label)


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


class ScriptedExpert:
    """``obs -> action``: a scripted plan's action, plus optional Gaussian noise, clipped to [-1, 1].

    Note:
        The base of every suite's expert. A subclass names its suite (``prefix``, ``label``) and its
        ``plans`` (task name without the prefix -> ``obs -> action``), or builds its own
        :meth:`plan_action`. The clip comes after the noise, so a dataset holds the action the env
        applied (Meta-World's policies return actions far outside the action space). The noise is
        drawn from ``rng`` (a ``numpy.random.Generator``; a dataset build sets it per episode).

    Args:
        task: one of the suite's tasks, with or without its prefix.
        noise: standard deviation of the Gaussian noise added to each action dim (≥ 0).
        seed: seed of the noise (None: fresh entropy).

    Raises:
        InvalidParameterError: an unknown task, or a noise that is not a finite number ≥ 0.
    """

    prefix: ClassVar[str] = ""
    label: ClassVar[str] = ""
    plans: ClassVar[Mapping[str, Callable[[Any], NDArray[np.float64]]]] = {}

    def __init__(self, task: str, noise: float = 0.0, seed: int | None = None) -> None:
        name = suite_name(task, self.prefix, self.plans, self.label)
        self._start(f"{self.prefix}/{name}", noise, seed)
        self.plan = self.plans[name]

    def _start(self, task: str, noise: object, seed: int | None) -> None:
        self.task, self.noise = task, check_number("noise", noise)
        self.rng = np.random.default_rng(seed)

    def plan_action(self, obs: Any) -> NDArray[np.float64]:
        """The plan's action for one observation, before the noise and the clip."""
        return self.plan(obs)

    def __call__(self, obs: Any) -> NDArray[np.float32]:
        """The action for one observation, float32 in [-1, 1]."""
        action = self.plan_action(obs)
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, size=action.shape)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.task!r}, noise={self.noise})"
