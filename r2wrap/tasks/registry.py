"""The suites of tasks, their Gymnasium registration, :func:`make_env` (a task in R² form) and :func:`for_task`.

A suite is a package of ``r2wrap.tasks`` (``metaworld``, ``pybullet``, ``robotics``) whose
:class:`~r2wrap.tasks.Suite` entry is one line of :data:`SUITES`; every function here dispatches on a
task name's prefix (``metaworld/``, ``pybullet/``, ...) to the suite's entry. This module imports
the suites, never the reverse.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks._suite import Suite, check_expert_version, unknown_task
from r2wrap.tasks.metaworld import METAWORLD
from r2wrap.tasks.pybullet import PYBULLET
from r2wrap.tasks.robotics import ROBOTICS
from r2wrap.wrapper import RewardRelabelWrapper

__all__ = [
    "ENV_OPTIONS",
    "EXPERT_VERSIONS",
    "SUITES",
    "TASKS",
    "WRAPPER_OPTIONS",
    "episode_limit",
    "for_task",
    "gym_id",
    "make_env",
    "register_tasks",
    "resolve_task",
    "suite_of",
]

#: Every suite by prefix, in listing order: a new suite is a package with its :class:`Suite` entry,
#: and one entry here.
SUITES: dict[str, Suite] = {suite.prefix: suite for suite in (METAWORLD, PYBULLET, ROBOTICS)}

#: The names r2wrap accepts, ``"<suite>/<task>"`` (a bare Meta-World name works too).
TASKS: tuple[str, ...] = tuple(task for suite in SUITES.values() for task in suite.tasks)

#: The expert versions beyond 0 (the suite's own expert), by task: version -> the policy class that
#: replaces the suite's. A dataset's id carries its version (``.../expert-v1``).
EXPERT_VERSIONS: dict[str, Mapping[int, type]] = {
    f"{suite.prefix}/{name}": versions for suite in SUITES.values() for name, versions in suite.expert_versions.items()
}

#: Options of :func:`make_env` that go to a Meta-World env (``gym.make``); see ``Suite.env_options``
#: for the other suites'.
ENV_OPTIONS: tuple[str, ...] = (*METAWORLD.env_options, "max_episode_steps")
#: Options of :func:`make_env` that go to :class:`~r2wrap.RewardRelabelWrapper`.
WRAPPER_OPTIONS: tuple[str, ...] = (
    "success_reward",
    "terminate_on_success",
    "keep_env_reward",
    "horizon",
    "bonus",
    "gamma",
    "schedule",
    "mode",
    "allow_above_bound",
)


def resolve_task(task: object) -> str:
    """Return the canonical name (``"metaworld/reach-v3"``) of ``task``.

    Example:
        >>> resolve_task("reach-v3"), resolve_task("pybullet/push-button-v0")
        ('metaworld/reach-v3', 'pybullet/push-button-v0')
        >>> resolve_task("metaworld/rech-v3")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown task 'metaworld/rech-v3'; closest: metaworld/reach-v3, ...

    Raises:
        InvalidParameterError: an unknown name; the message lists close matches first, then every task.
    """
    if isinstance(task, str):
        if task in TASKS:
            return task
        for suite in SUITES.values():
            if suite.bare_names and task in suite.limits:
                return f"{suite.prefix}/{task}"
    raise unknown_task(task, TASKS)


def suite_of(task: str) -> Suite:
    """The suite of a task name.

    Example:
        >>> suite_of("reach-v3").prefix, suite_of("pybullet/reach-target-v0").gym_prefix
        ('metaworld', 'r2wrap/PyBullet-')

    Raises:
        InvalidParameterError: an unknown task.
    """
    return SUITES[resolve_task(task).split("/", 1)[0]]


def gym_id(task: str) -> str:
    """The Gymnasium id a task is registered under.

    Example:
        >>> gym_id("metaworld/reach-v3"), gym_id("pybullet/flip-switch-v0")
        ('r2wrap/MetaWorld-reach-v3', 'r2wrap/PyBullet-flip-switch-v0')
    """
    name = resolve_task(task)
    return suite_of(name).gym_id(name.split("/", 1)[1])


def episode_limit(task: str) -> int:
    """The time limit of ``task`` in steps.

    Example:
        >>> episode_limit("metaworld/reach-v3"), episode_limit("pybullet/slide-block-v0")
        (150, 100)
    """
    name = resolve_task(task)
    return suite_of(name).limits[name.split("/", 1)[1]]


def register_tasks() -> None:
    """Register every task of :data:`SUITES` with Gymnasium (idempotent, no simulator import).

    The entry points are strings, so ``env.spec.to_json()`` works and Minari can record the env and
    rebuild it with ``recover_environment()`` (``Meta-World/MT1``'s entry point is a lambda).

    Note:
        A process started by ``spawn`` or ``forkserver`` (SB3's ``SubprocVecEnv`` by default) has
        not imported r2wrap, unless the main script does at its top: name the module in the id
        there, as Gymnasium allows, ``make_vec_env("r2wrap.tasks:r2wrap/PyBullet-reach-target-v0",
        vec_env_cls=SubprocVecEnv)``. An env built here and sent to such a process is copied whole.
    """
    for suite in SUITES.values():
        for name, steps in suite.limits.items():
            env_id = suite.gym_id(name)
            if env_id not in gym.registry:
                gym.register(id=env_id, entry_point=suite.entry_point, kwargs={"task": name}, max_episode_steps=steps)


def make_env(task: str, seed: int | None = None, **options: Any) -> gym.Env[Any, Any]:
    """Build a task in R² form: sparse R on success, the episode ends on success.

    Note:
        The env is ``gym.make(gym_id(task))`` (time limit :func:`episode_limit`) wrapped in
        :class:`~r2wrap.RewardRelabelWrapper`; ``env.spec`` records both, so ``gym.make(env.spec)``
        (and a Minari dataset's ``recover_environment()``) rebuilds the same env. ``seed`` seeds
        the goal stream and the action space without resetting: the first ``reset()`` then equals
        ``reset(seed=seed)``, and the same seed gives the same goals and observations. Success does
        not persist on every task (``sweep-into-v3`` loses it a step later), which is one reason the
        episode ends on the first success.

    Example:
        >>> env = make_env("metaworld/reach-v3", seed=0)
        >>> env.spec.id, env.spec.max_episode_steps
        ('r2wrap/MetaWorld-reach-v3', 150)
        >>> obs, info = env.reset()
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> reward, info["is_success"]
        (0.0, False)

    Args:
        task: a name of :data:`TASKS` (``"metaworld/reach-v3"``; ``"reach-v3"`` works too).
        seed: seeds the goals, object positions and ``action_space`` (None: fresh entropy).
        **options: for the env: ``max_episode_steps`` and the suite's options (Meta-World:
            ``num_goals``, ``goal_seed``, ``relative_features``, ``render_mode``, ``camera_name``,
            ``camera_id``, ``width``, ``height``;
            PyBullet: ``render_mode``, ``width``, ``height``); for the wrapper: ``success_reward``
            (R, default 100), ``terminate_on_success``, ``keep_env_reward``, ``horizon``, ``bonus``,
            ``gamma``, ``schedule``, ``mode``, ``allow_above_bound`` (a ``bonus`` above the bound of
            eq. (1) on purpose).

    Raises:
        InvalidParameterError: an unknown task (close matches are listed first) or option.
        DependencyNotInstalled: the suite's simulator is not installed.
    """
    name = resolve_task(task)
    suite = suite_of(name)
    env_options = (*suite.env_options, "max_episode_steps")
    unknown = sorted(set(options) - set(env_options) - set(WRAPPER_OPTIONS))
    if unknown:
        raise InvalidParameterError(
            f"unknown option(s) {unknown} for make_env({name!r}); valid: {', '.join(env_options + WRAPPER_OPTIONS)}"
        )
    env_kwargs = {k: v for k, v in options.items() if k in env_options}
    wrapper_kwargs = {k: v for k, v in options.items() if k in WRAPPER_OPTIONS}
    check_int("max_episode_steps", env_kwargs.setdefault("max_episode_steps", episode_limit(name)))
    register_tasks()
    env = RewardRelabelWrapper(gym.make(gym_id(name), **env_kwargs), **wrapper_kwargs)
    env.unwrapped.seed_next_reset(seed)  # type: ignore[attr-defined]
    env.action_space.seed(seed)
    return env


def for_task(
    task: str, noise: float = 0.0, seed: int | None = None, version: int = 0
) -> Callable[[ArrayLike], NDArray[np.float32]]:
    """The scripted expert of a task, as a function ``obs -> action``.

    Note:
        The expert is the ``expert`` of the task's suite (:func:`~r2wrap.tasks.suite_of`):
        Meta-World's scripted policy (``r2wrap.tasks.metaworld.experts.Expert``), a PyBullet
        waypoint plan (``r2wrap.tasks.pybullet.experts.WaypointExpert``) or a Fetch one
        (``r2wrap.tasks.robotics.experts.FetchExpert``). Each has a ``rng`` attribute, the generator
        of its noise.

    Example:
        >>> expert = for_task("metaworld/reach-v3", noise=0.1, seed=0)
        >>> expert
        Expert('metaworld/reach-v3', noise=0.1)
        >>> obs, _ = make_env("metaworld/reach-v3", seed=0).reset()
        >>> action = expert(obs)
        >>> action.dtype, action.shape, bool(abs(action).max() <= 1.0)
        (dtype('float32'), (4,), True)

    Args:
        task: a task name of :data:`~r2wrap.tasks.TASKS`.
        noise: standard deviation of Gaussian action noise (0: the scripted policy as is).
        seed: seed of the noise.
        version: 0 (the suite's expert) or one of the task's ``EXPERT_VERSIONS``.

    Raises:
        InvalidParameterError: an unknown task, a negative noise, a version the task does not have,
            or a suite without an expert.
        DependencyNotInstalled: the suite's simulator is not installed.
    """
    name = resolve_task(task)
    suite = suite_of(name)
    check_expert_version(name, version, EXPERT_VERSIONS.get(name, {}))
    if suite.expert is None:
        raise InvalidParameterError(f"the {suite.prefix}/ suite has no scripted expert (task {name!r})")
    extra = {"version": version} if version else {}
    return suite.expert(name, noise=noise, seed=seed, **extra)
