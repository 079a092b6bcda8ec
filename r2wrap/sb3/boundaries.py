"""Episodes that a reset abandoned in an SB3 replay buffer: found, and cut so no target runs across.

An episode is abandoned when the env is reset before it ends (:attr:`r2wrap.episodes.EpisodeEnd.ABANDONED`):
SB3's ``learn()`` with ``reset_num_timesteps=True`` resets the envs, and so does a resume from a
mid-episode checkpoint. SB3 writes nothing for it, so the buffer would join the abandoned episode
to the next one: an R² bonus, a return-to-go or an n-step sum would run across the reset. Here the
abandoned episode's last stored row becomes a time-limit cut (``dones=1, timeouts=1``, as SB3 stores
a truncation), and a buffer with R² bookkeeping hears of it through ``_episodes_abandoned``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

__all__ = ["EpisodeBoundaryMixin", "abandon_episodes", "broken_episodes", "running_episodes"]


_NONE = np.zeros(0, dtype=np.int64)


def _last_row(buffer: ReplayBuffer) -> int | None:
    if buffer.pos == 0 and not buffer.full:
        return None
    return (buffer.pos - 1) % buffer.buffer_size


def running_episodes(buffer: ReplayBuffer) -> np.ndarray:
    """The env columns whose last stored row is not an episode end (their episode runs on)."""
    row = _last_row(buffer)
    if row is None:
        return _NONE
    return np.flatnonzero(buffer.dones[row] == 0)


def _same_rows(stored: np.ndarray, given: Any, n_envs: int) -> np.ndarray:
    if isinstance(given, np.ndarray) and given.dtype == stored.dtype and given.tobytes() == stored.tobytes():
        return np.ones(n_envs, dtype=bool)  # the common case, an episode going on: one bytes compare
    a = stored.reshape(n_envs, -1)
    b = np.asarray(given).reshape(n_envs, -1)
    same = (a == b).all(axis=1)
    if not same.all() and np.issubdtype(a.dtype, np.floating):  # NaN equals NaN here (rare: only then)
        same = ((a == b) | (np.isnan(a) & np.isnan(b.astype(a.dtype)))).all(axis=1)
    return np.asarray(same)


def broken_episodes(buffer: ReplayBuffer, obs: Any) -> np.ndarray:
    """The running episodes whose next stored observation would not be ``obs``: a reset came between.

    Note:
        In a run the observation of step t+1 is the next observation stored with step t (SB3's
        ``_store_transition`` stores ``_last_original_obs``, which is the previous ``new_obs``). An
        env that was reset in between breaks that. An env whose reset observation equals the
        observation its episode stopped at is not seen: call :func:`abandon_episodes` then. It
        runs on every ``add`` of the R² buffers: a few microseconds, one comparison of the row.
    """
    row = _last_row(buffer)
    if row is None:
        return _NONE
    dones = buffer.dones[row]
    if dones.all():
        return _NONE
    n = buffer.n_envs
    if isinstance(buffer, DictReplayBuffer):
        same = np.ones(n, dtype=bool)
        for key, arr in buffer.next_observations.items():
            same &= _same_rows(arr[row], obs[key], n)
    elif buffer.optimize_memory_usage:  # SB3 keeps the next observation in the next row
        same = _same_rows(buffer.observations[(row + 1) % buffer.buffer_size], obs, n)
    else:
        same = _same_rows(buffer.next_observations[row], obs, n)
    if same.all():
        return _NONE
    return np.flatnonzero((dones == 0) & ~same)


def abandon_episodes(buffer: ReplayBuffer, envs: Any = None) -> np.ndarray:
    """End the running episodes of ``envs`` (default: all) as abandoned; return the envs cut.

    The last stored row of each becomes a time-limit cut (``dones=1, timeouts=1``): SB3's 1-step
    target bootstraps there and its n-step sum stops there. A buffer with R² bookkeeping
    (:class:`EpisodeBoundaryMixin`) first ends its own records of those episodes (no bonus, the
    return-to-go of the steps stored). Columns whose last row already ends an episode are left alone.

    Example:
        >>> import gymnasium as gym
        >>> buf = ReplayBuffer(4, gym.spaces.Box(-1, 1, (1,)), gym.spaces.Box(-1, 1, (1,)))
        >>> buf.add(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.array([False]), [{}])
        >>> abandon_episodes(buf), buf.dones[0], buf.timeouts[0]
        (array([0]), array([1.], dtype=float32), array([1.], dtype=float32))
    """
    running = running_episodes(buffer)
    if envs is not None:
        running = np.intersect1d(running, np.asarray(envs, dtype=np.int64).reshape(-1))
    if running.size == 0:
        return running
    hook = getattr(buffer, "_episodes_abandoned", None)
    if hook is not None:
        hook(running)
    row = _last_row(buffer)
    buffer.dones[row, running] = 1.0
    buffer.timeouts[row, running] = 1.0
    return running


class EpisodeBoundaryMixin:
    """Finds abandoned episodes at ``add`` and cuts them before the new row is written.

    Note:
        Sits right before the SB3 buffer class (the R² and return mixins derive from it), so its
        ``add`` runs inside theirs, before SB3 writes the row: a running episode whose next
        observation is not the one being stored (:func:`broken_episodes`) is ended as abandoned
        (:func:`abandon_episodes`), and the mixins' ``_episodes_abandoned`` hooks close their
        records of it. Each hook calls ``super()._episodes_abandoned(envs)``.
    """

    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: list[dict[str, Any]]) -> None:
        broken = broken_episodes(self, obs)  # type: ignore[arg-type]
        if broken.size:
            abandon_episodes(self, broken)  # type: ignore[arg-type]
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[misc]

    def _episodes_abandoned(self, envs: np.ndarray) -> None:
        """The R² bookkeeping's hook: ``envs``' running episodes end here, abandoned."""

    def abandon_episodes(self, envs: Any = None) -> np.ndarray:
        """:func:`abandon_episodes` on this buffer."""
        return abandon_episodes(self, envs)  # type: ignore[arg-type]
