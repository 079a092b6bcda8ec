"""Gymnasium-Robotics' Fetch tasks as r2wrap tasks: Dict observations kept, seeded without a reset.

``robotics/FetchReach-v4``, ``robotics/FetchPush-v4``, ``robotics/FetchSlide-v4`` and
``robotics/FetchPickAndPlace-v4`` are registered as ``r2wrap/Robotics-<name>`` (string entry point
:class:`FetchTask`, 50-step limit as Gymnasium-Robotics' own) and built in R² form by
:func:`r2wrap.tasks.make_env`. What differs from ``gym.make("FetchPush-v4")`` and why:

- **The time limit** is the registration's ``TimeLimit``; the inner env is Gymnasium-Robotics'
  unwrapped one (its own registration would add a second limit).
- **``info["is_success"]`` is a bool** (Gymnasium-Robotics gives a float 0.0/1.0), so the R² wrapper and
  SB3's ``rollout/success_rate`` read it as they do Meta-World's.
- **``compute_reward``** gives the R² form's reward, R where the achieved goal lies within
  ``distance_threshold`` (5 cm) of the desired goal and 0 elsewhere, instead of Fetch's -1/0: SB3's
  ``HerReplayBuffer`` calls it to reward relabelled goals, and those rewards must be on the same scale
  as the real ones (which the R² wrapper gives: R on success, 0 before). R is the ``success_reward``
  option of :func:`~r2wrap.tasks.make_env`, which goes to both this env and the wrapper.
- **:meth:`FetchTask.seed`** seeds the next reset without resetting (what ``make_env(seed=)`` needs).

Nothing here imports Gymnasium-Robotics or MuJoCo until a :class:`FetchTask` is built.
"""

from __future__ import annotations

import importlib
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from r2wrap.bound import validate_success_reward
from r2wrap.errors import DependencyNotInstalled, InvalidParameterError
from r2wrap.tasks.names import Suite

__all__ = ["FETCH_TASKS", "ROBOTICS", "FetchTask"]

#: The Fetch tasks (Gymnasium-Robotics 1.4.2 ids) and their time limits (Gymnasium-Robotics' own, 50 steps).
FETCH_TASKS: dict[str, int] = {
    "FetchReach-v4": 50,
    "FetchPush-v4": 50,
    "FetchSlide-v4": 50,
    "FetchPickAndPlace-v4": 50,
}

#: The Gymnasium-Robotics suite: ``robotics/<Fetch task>``.
ROBOTICS = Suite(
    prefix="robotics",
    limits=FETCH_TASKS,
    gym_prefix="r2wrap/Robotics-",
    entry_point="r2wrap.tasks.robotics:FetchTask",
    # success_reward goes to both the env (compute_reward, for HER) and the R² wrapper (make_env
    # hands an option to each side that names it).
    env_options=("render_mode", "width", "height", "success_reward"),
    requirement="robotics",
)

Obs = dict[str, NDArray[np.float64]]


def _fetch_class(name: str) -> Any:
    try:
        import gymnasium_robotics
    except ImportError as exc:
        raise DependencyNotInstalled(
            f'gymnasium_robotics is not installed; run `pip install "r2wrap[{ROBOTICS.requirement}]"`'
        ) from exc
    gym.register_envs(gymnasium_robotics)
    module, _, attr = str(gym.spec(name).entry_point).partition(":")
    return getattr(importlib.import_module(module), attr)


class FetchTask(gym.Env[Obs, NDArray[np.float32]]):
    """A Gymnasium-Robotics Fetch task with Dict observations, a bool ``is_success`` and R² ``compute_reward``.

    Note:
        Observations are Gymnasium-Robotics' own dict (``observation``, ``achieved_goal``,
        ``desired_goal``; float64), actions (dx, dy, dz, gripper) in [-1, 1] (Fetch moves the
        gripper by at most 5 cm a step). The reward returned by :meth:`step` is Fetch's own (-1 until
        the goal is reached, 0 there); :func:`r2wrap.tasks.make_env` wraps the env in
        :class:`~r2wrap.RewardRelabelWrapper`, which replaces it by R on success and 0 before and
        keeps Fetch's in ``info["env_reward"]``. There is no time limit here: build the task with
        ``gym.make("r2wrap/Robotics-FetchPush-v4")`` or ``make_env`` for the 50-step limit.

    Example:
        >>> env = FetchTask("FetchPush-v4")
        >>> obs, info = env.reset(seed=0)
        >>> sorted(obs), obs["observation"].shape, info
        (['achieved_goal', 'desired_goal', 'observation'], (25,), {'is_success': False})
        >>> goal = obs["desired_goal"]
        >>> env.compute_reward(goal, goal, {}), env.compute_reward(obs["achieved_goal"], goal, {})
        (100.0, 0.0)
        >>> bool((FetchTask("FetchPush-v4").reset(seed=0)[0]["observation"] == obs["observation"]).all())
        True

    Args:
        task: a Fetch task name, with or without the ``robotics/`` prefix (``"FetchPush-v4"``).
        render_mode: ``None`` or ``"rgb_array"`` (``"human"`` needs a display).
        width: image width for ``rgb_array``.
        height: image height for ``rgb_array``.
        success_reward: R, the reward :meth:`compute_reward` gives a reached goal (the R² wrapper's R).

    Raises:
        InvalidParameterError: an unknown task or a bad ``success_reward``.
        DependencyNotInstalled: Gymnasium-Robotics is not installed.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        task: str,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        success_reward: float = 100.0,
    ) -> None:
        name = str(task).removeprefix("robotics/")
        if name not in FETCH_TASKS:
            raise InvalidParameterError(f"`task` should be one of {sorted(FETCH_TASKS)}. Received {task!r}")
        self.task = f"robotics/{name}"
        self.success_reward = validate_success_reward(success_reward)
        self._env: Any = _fetch_class(name)(render_mode=render_mode, width=width, height=height)
        self.render_mode = render_mode
        self.observation_space = self._env.observation_space
        self.action_space = self._env.action_space
        self.distance_threshold = float(self._env.distance_threshold)
        self._next_seed: int | None = None

    def seed(self, seed: int | None) -> None:
        """Seed the next :meth:`reset` without resetting: the first ``reset()`` then equals ``reset(seed=seed)``."""
        self._next_seed = None if seed is None else int(seed)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Obs, dict[str, Any]]:
        """Reset Fetch (a new goal and, but for Reach, a new object position); ``info["is_success"]`` is False."""
        if seed is None:
            seed, self._next_seed = self._next_seed, None
        super().reset(seed=seed)
        obs, _ = self._env.reset(seed=seed, options=options)
        return self._copy(obs), {"is_success": False}

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step Fetch; the reward is Fetch's own (-1/0), ``info["is_success"]`` a bool."""
        obs, reward, _, _, info = self._env.step(np.asarray(action, dtype=np.float32))
        return self._copy(obs), float(reward), False, False, {"is_success": bool(info["is_success"])}

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> NDArray[np.float64] | float:
        """R where ``achieved_goal`` is within ``distance_threshold`` of ``desired_goal``, else 0 (batched or not)."""
        d = np.linalg.norm(np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal), axis=-1)
        reward = np.where(d < self.distance_threshold, self.success_reward, 0.0)
        return float(reward) if reward.ndim == 0 else reward

    def render(self) -> Any:
        """Gymnasium-Robotics' render (an RGB array with ``render_mode="rgb_array"``)."""
        return self._env.render()

    def close(self) -> None:
        """Close the MuJoCo renderer."""
        self._env.close()

    @staticmethod
    def _copy(obs: Obs) -> Obs:
        # Fetch returns views of arrays it reuses; a stored observation must not change later.
        return {key: np.array(value, dtype=np.float64) for key, value in obs.items()}
