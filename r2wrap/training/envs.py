"""From a task string to a function ``seed -> env`` in R² form."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym

from r2wrap.errors import InvalidParameterError
from r2wrap.wrapper import RewardRelabelWrapper

__all__ = ["env_maker"]

EnvMaker = Callable[[int], gym.Env[Any, Any]]


class _SeedFirstReset(gym.Wrapper[Any, Any, Any, Any]):
    """Pass ``seed`` to the first ``reset()`` that gives none (a user's env, seeded the Gymnasium way)."""

    def __init__(self, env: gym.Env[Any, Any], seed: int) -> None:
        super().__init__(env)
        self._seed: int | None = seed

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is None:
            seed, self._seed = self._seed, None
        else:
            self._seed = None
        return self.env.reset(seed=seed, options=options)

    def forget_seed(self) -> None:
        """Drop the pending seed (a resumed run restores the generators instead)."""
        self._seed = None


def _has_relabel_wrapper(env: gym.Env[Any, Any]) -> bool:
    layer: Any = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, RewardRelabelWrapper):
            return True
        layer = layer.env
    return False


def _user_env(make: Callable[[], Any], seed: int, report: Mapping[str, Any]) -> gym.Env[Any, Any]:
    env = make()
    if not isinstance(env, gym.Env):
        raise InvalidParameterError(f"the task should build a gymnasium.Env. Received {type(env).__name__}")
    if not _has_relabel_wrapper(env):
        env = RewardRelabelWrapper(env, **report)
    env.action_space.seed(seed)
    return _SeedFirstReset(env, seed)


def env_maker(task: str, options: Mapping[str, Any] | None = None, report: Mapping[str, Any] | None = None) -> EnvMaker:
    """A function ``seed -> env`` for ``task``.

    Note:
        ``task`` is a name of :data:`r2wrap.tasks.TASKS` (built by :func:`r2wrap.tasks.make_env`,
        seeded through ``make(seed=)``), a registered Gymnasium id, or a ``module:Class`` entry point
        (a user's own env). A user's env is wrapped in :class:`r2wrap.RewardRelabelWrapper` (unless it
        already is) and seeded at its first reset; it must end its episodes itself (a time limit).
        Nothing is built until the function is called, but the name is checked now. ``report``
        (``gamma``, ``horizon``: the learner's) configures the wrapper's ``info["r2"]`` report of a
        task of :data:`r2wrap.tasks.TASKS` unless ``options`` sets them; the learner-side buffer
        owns the real bonus either way.

    Example:
        >>> make = env_maker("r2wrap.testing.envs:TaggedEnv", {"success_at": 2}, {"gamma": 0.95})
        >>> env = make(0); _ = env.reset(); _, reward, terminated, *_ = env.step(env.action_space.sample())
        >>> _, reward, terminated, *_ = env.step(env.action_space.sample()); reward, terminated
        (100.0, True)
        >>> env_maker("metaworld/reech-v3")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown task 'metaworld/reech-v3'; closest: metaworld/reach-v3, ...

    Raises:
        InvalidParameterError: an unknown task (close matches and every valid name are listed), or an
            entry point that cannot be imported.
    """
    opts = dict(options or {})
    report = {k: v for k, v in (report or {}).items() if v is not None}
    if ":" in task:
        try:
            creator = gym.envs.registration.load_env_creator(task)
        except (ImportError, AttributeError, ValueError) as exc:
            raise InvalidParameterError(f"cannot load the env entry point {task!r}: {exc}") from None
        return lambda seed: _user_env(lambda: creator(**opts), seed, report)
    from r2wrap import tasks

    name = task if "/" in task else f"metaworld/{task}"
    if name in tasks.TASKS:
        # The wrapper's info["r2"] report uses the learner's gamma and horizon unless the user set them.
        opts = {**report, **opts}
        return lambda seed: tasks.make_env(name, seed=seed, **opts)
    if task in gym.registry:
        return lambda seed: _user_env(lambda: gym.make(task, **opts), seed, report)
    try:
        tasks.resolve_task(task)
    except InvalidParameterError as exc:
        raise InvalidParameterError(
            f"{exc}; or a registered Gymnasium id, or a `module:Class` entry point of your own env"
        ) from None
    raise AssertionError("unreachable")  # resolve_task accepted what TASKS lacks
