"""A tagged test env: every observation says which env, episode and step it is."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from r2wrap.errors import InvalidParameterError

__all__ = ["TaggedEnv"]

SuccessPattern = int | None | Sequence[int | None] | Callable[[int], int | None]


class TaggedEnv(gym.Env[np.ndarray, np.ndarray]):
    """A tiny env with a scripted success step, for tests of relabelling semantics.

    Note:
        The observation is ``[env_id, episode, step]`` (float32), so a transition found anywhere
        (a replay buffer, a dataset) tells where it came from. ``success_at`` gives the step (1-based)
        on which episode ``k`` reports success: an int for every episode, a sequence cycled over
        episodes, a function of the episode index, or None for never. Episodes are cut (truncated) at
        ``max_episode_steps``. The env's reward is 1 on success, else 0; success is in
        ``info[success_key]`` (no success signal at all with ``success_key=None``). Like Meta-World, it
        does not end the episode on success unless ``terminate_on_success=True``. Actions are ignored.

    Example:
        >>> env = TaggedEnv(success_at=[2, None], max_episode_steps=3, env_id=7)
        >>> env.reset(seed=0)[0]
        array([7., 0., 0.], dtype=float32)
        >>> [env.step(np.zeros(1))[1:4] for _ in range(2)]
        [(0.0, False, False), (1.0, False, False)]
        >>> env.reset()[0], [env.step(np.zeros(1))[3] for _ in range(3)]
        (array([7., 1., 0.], dtype=float32), [False, False, True])
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        success_at: SuccessPattern = 3,
        max_episode_steps: int = 10,
        env_id: int = 0,
        success_key: str | None = "success",
        obs_dim: int = 3,
        terminate_on_success: bool = False,
    ) -> None:
        if max_episode_steps < 1:
            raise InvalidParameterError(f"`max_episode_steps` should be >= 1. Received {max_episode_steps!r}")
        if obs_dim < 3:
            raise InvalidParameterError(f"`obs_dim` should be >= 3. Received {obs_dim!r}")
        self.success_at, self.max_episode_steps = success_at, int(max_episode_steps)
        self.env_id, self.success_key = int(env_id), success_key
        self.terminate_on_success = bool(terminate_on_success)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.episode, self.t = -1, 0

    def success_step(self, episode: int) -> int | None:
        """The step (1-based) at which ``episode`` succeeds, or None."""
        pat = self.success_at
        if callable(pat):
            return pat(episode)
        if pat is None or isinstance(pat, int | np.integer):
            return None if pat is None else int(pat)
        return pat[episode % len(pat)]

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.observation_space.shape, dtype=np.float32)
        obs[:3] = (self.env_id, self.episode, self.t)
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.episode, self.t = self.episode + 1, 0
        return self._obs(), ({} if self.success_key is None else {self.success_key: False})

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.t += 1
        success = self.success_step(self.episode) == self.t
        terminated = success and self.terminate_on_success
        truncated = self.t >= self.max_episode_steps and not terminated
        info: dict[str, Any] = {} if self.success_key is None else {self.success_key: success}
        return self._obs(), float(success), terminated, truncated, info
