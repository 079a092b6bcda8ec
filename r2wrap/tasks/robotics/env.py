"""Gymnasium-Robotics' Fetch tasks as r2wrap tasks: Dict observations kept, seeded without a reset.

``robotics/FetchReach-v4``, ``robotics/FetchPush-v4``, ``robotics/FetchSlide-v4`` and
``robotics/FetchPickAndPlace-v4`` are registered as ``r2wrap/Robotics-<name>`` (string entry point
:class:`FetchTask`, 50-step limit as Gymnasium-Robotics' own) and built in R² form by
:func:`r2wrap.tasks.make_env`. What differs from ``gym.make("FetchPush-v4")`` and why:

- **The time limit** is the registration's ``TimeLimit``; the inner env is Gymnasium-Robotics'
  unwrapped one (its own registration would add a second limit).
- **``info["is_success"]`` is a bool** (Gymnasium-Robotics gives a float 0.0/1.0), so the R² wrapper and
  SB3's ``rollout/success_rate`` read it as they do Meta-World's.
- **The reward is R² form's, in** :meth:`FetchTask.step` **and** :meth:`FetchTask.compute_reward`
  **alike**: R where the achieved goal lies within ``distance_threshold`` (5 cm) of the desired goal
  and 0 elsewhere, instead of Fetch's -1/0 (which is ``reward / R - 1``). SB3's ``HerReplayBuffer``
  calls ``compute_reward`` to reward relabelled goals, and those rewards must be on the scale of the
  real ones, whether the env is the registered id alone (``gym.make("r2wrap/Robotics-FetchPush-v4")``)
  or in the R² wrapper of :func:`~r2wrap.tasks.make_env`. R is the ``success_reward`` option, which
  ``make_env`` gives to both this env and the wrapper.
- **:meth:`FetchTask.seed_next_reset`** seeds the next reset without resetting (what
  ``make_env(seed=)`` needs); there is no old-gym ``seed()`` method (Gymnasium's ``check_env`` warns
  about one).

- **Copies** (``copy.deepcopy``, ``pickle``, ``SubprocVecEnv``'s ``cloudpickle``) hold the whole
  simulation and step as the original would (Fetch's own copy is a new env, never reset; see
  :mod:`r2wrap.tasks.mujoco_copies`).

Nothing here imports Gymnasium-Robotics or MuJoCo until a :class:`FetchTask` is built.
"""

from __future__ import annotations

import importlib
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from r2wrap._deps import require
from r2wrap.bound import validate_success_reward
from r2wrap.tasks._suite import suite_name
from r2wrap.tasks.mujoco_copies import HoldsSimulation
from r2wrap.tasks.robotics.names import FETCH_TASKS

__all__ = ["FetchTask"]

Obs = dict[str, NDArray[np.float64]]


def _fetch_class(name: str) -> Any:
    gym.register_envs(require("gymnasium_robotics"))
    module, _, attr = str(gym.spec(name).entry_point).partition(":")
    return getattr(importlib.import_module(module), attr)


class FetchTask(HoldsSimulation, gym.Env[Obs, NDArray[np.float32]]):
    """A Gymnasium-Robotics Fetch task with Dict observations, a bool ``is_success`` and R² ``compute_reward``.

    Note:
        Observations are Gymnasium-Robotics' own dict (``observation``, ``achieved_goal``,
        ``desired_goal``; float64), actions (dx, dy, dz, gripper) in [-1, 1] (Fetch moves the
        gripper by at most 5 cm a step). The reward of :meth:`step` is :meth:`compute_reward` of the
        step's goals: R once the goal is reached, 0 before (Fetch's own -1/0 is ``reward / R - 1``),
        so HER's relabelled rewards and the real ones are on one scale; the R² wrapper of
        :func:`r2wrap.tasks.make_env` gives the same R on success (and keeps this env's reward in
        ``info["env_reward"]``). There is no time limit here: build the task with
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
        >>> obs, reward, *_, info = env.step(env.action_space.sample())
        >>> reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        True

    Args:
        task: a Fetch task name, with or without the ``robotics/`` prefix (``"FetchPush-v4"``).
        render_mode: ``None`` or ``"rgb_array"`` (``"human"`` needs a display).
        width: image width for ``rgb_array``.
        height: image height for ``rgb_array``.
        success_reward: R, the reward :meth:`step` and :meth:`compute_reward` give a reached goal (the
            R² wrapper's R).

    Raises:
        InvalidParameterError: an unknown task or a bad ``success_reward``.
        DependencyNotInstalled: Gymnasium-Robotics is not installed.
    """

    simulation_attr = "_env"
    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 25}  # noqa: RUF012

    def __init__(
        self,
        task: str,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        success_reward: float = 100.0,
    ) -> None:
        name = suite_name(task, "robotics", FETCH_TASKS, "Fetch")
        self.task = f"robotics/{name}"
        self.success_reward = validate_success_reward(success_reward)
        self._env: Any = _fetch_class(name)(render_mode=render_mode, width=width, height=height)
        self.render_mode = render_mode
        self.observation_space = self._env.observation_space
        self.action_space = self._env.action_space
        self.distance_threshold = float(self._env.distance_threshold)
        self._next_seed: int | None = None

    def seed_next_reset(self, seed: int | None = None) -> None:
        """Seed the next :meth:`reset` without resetting: the first ``reset()`` then equals ``reset(seed=seed)``.

        (Gymnasium's API seeds through ``reset(seed=)``; :func:`r2wrap.tasks.make_env` seeds a task
        without resetting it. Fetch draws from its own generator at reset, so the seed waits there.)
        """
        self._next_seed = None if seed is None else int(seed)

    def forget_seed(self) -> None:
        """Drop a seed waiting for the next reset (a resumed run restores the generators instead)."""
        self._next_seed = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Obs, dict[str, Any]]:
        """Reset Fetch (a new goal and, but for Reach, a new object position); ``info["is_success"]`` is False."""
        if seed is None:
            seed, self._next_seed = self._next_seed, None
        super().reset(seed=seed)
        obs, _ = self._env.reset(seed=seed, options=options)
        return self._copy(obs), {"is_success": False}

    def step(self, action: Any) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step Fetch; the reward is :meth:`compute_reward`'s (R on a reached goal, else 0), ``is_success`` a bool."""
        raw, _, _, _, fetch_info = self._env.step(np.asarray(action, dtype=np.float32))
        obs, info = self._copy(raw), {"is_success": bool(fetch_info["is_success"])}
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, False, info

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> NDArray[np.float64] | float:
        """R where ``achieved_goal`` is within ``distance_threshold`` of ``desired_goal``, else 0 (batched or not)."""
        d = np.linalg.norm(np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal), axis=-1)
        reward = np.where(d < self.distance_threshold, self.success_reward, 0.0)
        return float(reward) if reward.ndim == 0 else reward

    @staticmethod
    def _copy(obs: Obs) -> Obs:
        # Fetch returns views of arrays it reuses; a stored observation must not change later.
        return {key: np.array(value, dtype=np.float64) for key, value in obs.items()}
