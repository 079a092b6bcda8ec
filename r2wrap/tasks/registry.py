"""Gymnasium registration of every task, and :func:`make_env`, which returns it in R² form."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from r2wrap.errors import InvalidParameterError
from r2wrap.tasks.names import EPISODE_LIMITS, METAWORLD_V3, episode_limit, gym_id, resolve_task
from r2wrap.wrapper import RewardRelabelWrapper

__all__ = ["ENV_OPTIONS", "WRAPPER_OPTIONS", "make_env", "register_tasks"]

#: Options of :func:`make_env` that go to the env (``gym.make``).
ENV_OPTIONS: tuple[str, ...] = (
    "num_goals",
    "render_mode",
    "camera_name",
    "camera_id",
    "width",
    "height",
    "max_episode_steps",
)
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
)

_ENTRY_POINT = "r2wrap.tasks.metaworld_env:MetaWorldTask"


def register_tasks() -> None:
    """Register ``r2wrap/MetaWorld-<task>`` for every Meta-World v3 task (idempotent, no Meta-World import).

    The entry point is a string, so ``env.spec.to_json()`` works and Minari can record the env and
    rebuild it with ``recover_environment()`` (``Meta-World/MT1``'s entry point is a lambda).
    """
    for name in METAWORLD_V3:
        env_id = f"r2wrap/MetaWorld-{name}"
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=_ENTRY_POINT,
                kwargs={"task": name},
                max_episode_steps=EPISODE_LIMITS[name],
            )


def make_env(task: str, seed: int | None = None, **options: Any) -> gym.Env[Any, Any]:
    """Build a Meta-World v3 task in R² form: sparse R on success, the episode ends on success.

    Note:
        The env is ``gym.make("r2wrap/MetaWorld-<task>")`` (time limit :func:`episode_limit`) wrapped
        in :class:`~r2wrap.RewardRelabelWrapper`; ``env.spec`` records both, so
        ``gym.make(env.spec)`` (and a Minari dataset's ``recover_environment()``) rebuilds the same
        env. ``seed`` seeds the goal stream and the action space without resetting: the first
        ``reset()`` then equals ``reset(seed=seed)``, and the same seed gives the same goals and
        observations. Success does not persist on every task (``sweep-into-v3`` loses it a step
        later), which is one reason the episode ends on the first success.

    Example:
        >>> env = make_env("metaworld/reach-v3", seed=0)
        >>> env.spec.id, env.spec.max_episode_steps
        ('r2wrap/MetaWorld-reach-v3', 150)
        >>> obs, info = env.reset()
        >>> obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> reward, info["is_success"]
        (0.0, False)

    Args:
        task: a name of :data:`~r2wrap.tasks.TASKS` (``"metaworld/reach-v3"``; ``"reach-v3"`` works too).
        seed: seeds the goals, object positions and ``action_space`` (None: fresh entropy).
        **options: for the env: ``num_goals``, ``render_mode``, ``camera_name``, ``camera_id``,
            ``width``, ``height``, ``max_episode_steps``; for the wrapper: ``success_reward`` (R,
            default 100), ``terminate_on_success``, ``keep_env_reward``, ``horizon``, ``bonus``,
            ``gamma``, ``schedule``, ``mode``.

    Raises:
        InvalidParameterError: an unknown task (close matches are listed first) or option.
        DependencyNotInstalled: Meta-World is not installed.
    """
    name = resolve_task(task)
    unknown = sorted(set(options) - set(ENV_OPTIONS) - set(WRAPPER_OPTIONS))
    if unknown:
        raise InvalidParameterError(
            f"unknown option(s) {unknown} for make_env; valid: {', '.join(ENV_OPTIONS + WRAPPER_OPTIONS)}"
        )
    env_kwargs = {k: v for k, v in options.items() if k in ENV_OPTIONS}
    wrapper_kwargs = {k: v for k, v in options.items() if k in WRAPPER_OPTIONS}
    steps = env_kwargs.setdefault("max_episode_steps", episode_limit(name))
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise InvalidParameterError(f"`max_episode_steps` should be an integer >= 1. Received {steps!r}")
    register_tasks()
    env = RewardRelabelWrapper(gym.make(gym_id(name), **env_kwargs), **wrapper_kwargs)
    env.unwrapped.seed(seed)  # type: ignore[attr-defined]
    env.action_space.seed(seed)
    return env
