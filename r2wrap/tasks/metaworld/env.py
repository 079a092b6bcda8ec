"""One Meta-World v3 task as a plain Gymnasium env, with the traps of Meta-World 3.1.1 removed.

What differs from ``gym.make("Meta-World/MT1", env_name=...)`` and why:

- **Seeding.** Meta-World draws a task's goal (and object positions) from the global ``np.random``
  or, once seeded through ``make(..., seed=)``, from its own generator; ``reset(seed=)`` is ignored.
  Here the draw uses the env's ``np_random``, so ``reset(seed=s)`` and :meth:`MetaWorldTask.seed_next_reset`
  both give the same goal sequence and observations for the same ``s``. There is no old-gym ``seed()``
  method (Gymnasium's ``check_env`` warns about one).
- **Goals are resampled on every reset** (that is the task). ``num_goals=N`` instead draws N goals
  once from the seed and picks one of them at each reset, as MT1 does with its 50 — without writing
  ``metaworld._N_GOALS``, which MT1's ``num_goals=`` option overwrites for every later env.
  ``goal_seed=G`` draws those N goals from ``G`` instead of the reset seed, so a training env and an
  evaluation env seeded differently share them: ``num_goals=1, goal_seed=0`` is the *fixed-goal* form
  many Meta-World papers train on (one goal per task, object positions fixed with it), a much easier
  problem than a fresh goal every episode.
- **Observation space.** The Sawyer env caches its observation space while the goal is still hidden,
  so ``env.observation_space`` says the goal dims are [0, 0] although they hold the goal. The space
  here is recomputed with the goal visible; observations are float32 (MuJoCo's float64 precision is
  below a micrometre, far below what a learner uses) and lie inside it.
- **Time limit.** The Sawyer env raises ``ValueError`` once stepped past ``max_path_length`` (500).
  Here the Gymnasium ``TimeLimit`` of the registration (see :data:`~r2wrap.tasks.EPISODE_LIMITS`)
  owns truncation, and the Sawyer counter is set out of reach.
- **Actions** are clipped to [-1, 1] (the Sawyer env clips the arm's but not the gripper's).
- **Copies** (``copy.deepcopy``, ``pickle``, ``SubprocVecEnv``'s ``cloudpickle``) hold the whole
  simulation and step as the original would: the Sawyer env's own copy keeps only ``qpos`` and
  ``qvel`` and reloads the XML model (see :mod:`r2wrap.tasks.mujoco_copies`).
- **Goal-relative features** (``relative_features=True``, off by default): 12 numbers appended to
  Meta-World's 39, the vectors goal − hand, goal − object and object − hand and their lengths (see
  :meth:`MetaWorldTask.extend_observations`). A Meta-World task's success is mostly a distance of a
  few centimetres between two of those points (reach's is from the fingers' centre, 4.5 cm below the
  observed hand), which a critic otherwise has to work out from absolute positions to the
  millimetre. The datasets keep the 39 raw numbers; :func:`r2wrap.datasets.fit_to_env` (which
  ``r2wrap train`` calls) extends their observations with the same function.
"""

from __future__ import annotations

import sys
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from r2wrap._deps import require
from r2wrap._validate import check_flag, check_optional_int
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks.metaworld.names import metaworld_name
from r2wrap.tasks.mujoco_copies import HoldsSimulation

__all__ = ["MetaWorldTask"]

Obs = NDArray[np.float32]

# Meta-World v3's observation: [hand xyz, gripper opening, object 1 xyz + quaternion, object 2 xyz +
# quaternion] for this frame and the previous one (18 + 18), then the goal xyz.
RAW_DIM = 39
#: Where the raw observation holds the hand (this frame), the first object (this frame) and the goal.
HAND, OBJECT, GOAL = slice(0, 3), slice(4, 7), slice(36, 39)
#: How many numbers ``relative_features=True`` appends: three difference vectors and their lengths.
RELATIVE_DIM = 12


class MetaWorldTask(HoldsSimulation, gym.Env[Obs, NDArray[np.float32]]):
    """A Meta-World v3 task, goal observable, seeded through Gymnasium's API.

    Note:
        This is the task with Meta-World's own dense reward and no time limit; build it through
        ``gym.make("r2wrap/MetaWorld-reach-v3")`` (adds the time limit) or
        :func:`r2wrap.tasks.make_env` (adds the time limit and the R² form).

    Example:
        >>> env = MetaWorldTask("metaworld/reach-v3")
        >>> obs, info = env.reset(seed=0)
        >>> obs.dtype, obs.shape, env.observation_space.contains(obs)
        (dtype('float32'), (39,), True)
        >>> bool((MetaWorldTask("reach-v3").reset(seed=0)[0] == obs).all())
        True

    Args:
        task: a name of :data:`r2wrap.tasks.TASKS` (``"metaworld/reach-v3"`` or ``"reach-v3"``).
        num_goals: None (a fresh goal every reset) or N ≥ 1 goals drawn once from the seed.
        goal_seed: None (draw the ``num_goals`` goals from the reset seed) or a seed of their own, so
            that envs with different seeds share the same goals (``num_goals=1``: one fixed goal).
        relative_features: append the 12 goal-relative features of :meth:`extend_observations`
            (observations of 51 numbers instead of 39).
        render_mode, camera_name, camera_id, width, height: passed to the Sawyer env.

    Raises:
        InvalidParameterError: an unknown task, ``num_goals`` not None nor an integer ≥ 1, or
            ``goal_seed`` not None nor an integer ≥ 0, or given without ``num_goals``, or
            ``relative_features`` not a bool.
        DependencyNotInstalled: Meta-World is not installed.
    """

    simulation_attr = "sawyer"
    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 80}  # noqa: RUF012 (as gym.Env)

    def __init__(
        self,
        task: str,
        num_goals: int | None = None,
        goal_seed: int | None = None,
        relative_features: bool = False,
        render_mode: str | None = None,
        camera_name: str | None = None,
        camera_id: int | None = None,
        width: int = 480,
        height: int = 480,
    ) -> None:
        name = metaworld_name(task)
        check_optional_int("num_goals", num_goals)
        if check_optional_int("goal_seed", goal_seed, 0) is not None and num_goals is None:
            raise InvalidParameterError(
                f"`goal_seed` ({goal_seed}) needs `num_goals`: with num_goals=None every reset draws a fresh goal"
            )
        check_flag("relative_features", relative_features, yaml=True)
        env_dict = require("metaworld.env_dict")
        sawyer = env_dict.ALL_V3_ENVIRONMENTS[name](
            render_mode=render_mode, camera_name=camera_name, camera_id=camera_id, width=width, height=height
        )
        sawyer._partially_observable = False
        sawyer.__dict__.pop("sawyer_observation_space", None)  # cached while the goal was hidden
        sawyer._set_task_called = True
        sawyer._freeze_rand_vec = False
        sawyer.seeded_rand_vec = True  # draw from sawyer.np_random, which we point at ours
        sawyer.max_path_length = sys.maxsize  # the TimeLimit truncates; the Sawyer env would raise at 500
        self.sawyer = sawyer
        self.task = f"metaworld/{name}"
        self.num_goals = num_goals
        self.goal_seed = goal_seed
        self.relative_features = relative_features
        self.render_mode = render_mode
        space = sawyer.sawyer_observation_space
        low, high = space.low.astype(np.float32), space.high.astype(np.float32)
        if relative_features:
            low = np.concatenate([low, np.full(RELATIVE_DIM, -np.inf, np.float32)])
            high = np.concatenate([high, np.full(RELATIVE_DIM, np.inf, np.float32)])
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self._goals: list[NDArray[np.float64]] | None = None

    def extend_observations(self, raw: NDArray[np.floating]) -> Obs:
        """This env's observations from raw Meta-World ones (the datasets' form), one or a batch.

        With ``relative_features=False`` the raw observations, as float32. With it, 12 numbers are
        appended to each: goal − hand, goal − object, object − hand (3 each) and the lengths of the
        three, computed in float64 from the float32 raw positions (what a dataset stores, so an
        episode's steps and its dataset give the same numbers) and stored as float32.

        Example:
            >>> raw = np.zeros((2, 39), np.float32)
            >>> raw[:, 0:3], raw[:, 36:39] = [0.1, 0.8, 0.1], [0.1, 0.8, 0.2]  # hand, goal
            >>> env = MetaWorldTask("reach-v3", relative_features=True)
            >>> ext = env.extend_observations(raw)
            >>> ext.shape, ext[0, 39:42].round(3).tolist(), float(ext[0, 48].round(3))
            ((2, 51), [0.0, 0.0, 0.1], 0.1)
            >>> env.extend_observations(ext)  # doctest: +ELLIPSIS
            Traceback (most recent call last):
            ...
            r2wrap.errors.InvalidParameterError: raw Meta-World observations have 39 numbers (the last axis). ...

        Raises:
            InvalidParameterError: the last axis is not 39 long.
        """
        raw = np.asarray(raw)
        if raw.ndim == 0 or raw.shape[-1] != RAW_DIM:
            raise InvalidParameterError(
                f"raw Meta-World observations have {RAW_DIM} numbers (the last axis). Received shape {raw.shape}"
            )
        if not self.relative_features:
            return raw.astype(np.float32)
        x = raw.astype(np.float32).astype(np.float64)  # from the stored float32 numbers, as a dataset's
        hand, obj, goal = x[..., HAND], x[..., OBJECT], x[..., GOAL]
        diffs = [goal - hand, goal - obj, obj - hand]
        norms = [np.linalg.norm(d, axis=-1, keepdims=True) for d in diffs]
        return np.concatenate([x, *diffs, *norms], axis=-1).astype(np.float32)

    def seed_next_reset(self, seed: int | None = None) -> None:
        """Seed the goal stream without resetting: the next ``reset()`` acts as ``reset(seed=seed)``.

        (Gymnasium's API seeds through ``reset(seed=)``; :func:`r2wrap.tasks.make_env` seeds a task
        without resetting it, so that its first ``reset()`` is the seeded one.)
        """
        self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        self._goals = None

    def _draw_goals(self) -> list[NDArray[np.float64]]:
        # MT1's recipe: let the Sawyer env sample (it rejects invalid layouts itself), keep the vectors.
        goals = []
        if self.goal_seed is not None:  # a stream of their own: the reset seed does not move the goals
            self.sawyer.np_random = gym.utils.seeding.np_random(self.goal_seed)[0]
        for _ in range(int(self.num_goals or 0)):
            self.sawyer._freeze_rand_vec = False
            self.sawyer.reset()
            goals.append(np.array(self.sawyer._last_rand_vec))
        self.sawyer.np_random = self.np_random
        return goals

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Obs, dict[str, Any]]:
        """Start an episode with a new goal (drawn from ``np_random``, reseeded when ``seed`` is given)."""
        if seed is not None:
            self._goals = None
        super().reset(seed=seed)
        self.sawyer.np_random = self.np_random
        if self.num_goals is not None:
            if self._goals is None:
                self._goals = self._draw_goals()
            self.sawyer._last_rand_vec = self._goals[int(self.np_random.integers(len(self._goals)))]
            self.sawyer._freeze_rand_vec = True
        obs, info = self.sawyer.reset()
        return self.extend_observations(obs), dict(info)

    def step(self, action: NDArray[np.float32]) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the Sawyer env with the action clipped to [-1, 1]; it never terminates or truncates itself."""
        act = np.clip(np.asarray(action, dtype=np.float64).reshape(4), -1.0, 1.0)
        obs, reward, terminated, truncated, info = self.sawyer.step(act)
        return self.extend_observations(obs), float(reward), bool(terminated), bool(truncated), dict(info)
