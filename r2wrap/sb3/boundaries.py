"""Where the episodes in an SB3 replay buffer are cut: explicitly, at the places that know of a reset.

An episode is abandoned when its env is reset before it ends (:attr:`r2wrap.episodes.EpisodeEnd.ABANDONED`).
SB3 writes nothing for it, so the buffer would join the abandoned episode to the next one: an R²
bonus, a return-to-go or an n-step sum would run across the reset. The abandoned episode's last
stored row becomes a time-limit cut (``dones=1, timeouts=1``, as SB3 stores a truncation), and a
buffer with R² bookkeeping hears of it through ``_episodes_abandoned``.

Episodes are cut where the reset is known, never guessed from the data:

- **SB3's** ``learn()`` resets the envs when ``reset_num_timesteps=True`` (its default) or when
  ``model._last_obs`` is None (after ``load`` or ``set_env``); ``OffPolicyAlgorithm._setup_learn``.
  :class:`r2wrap.sb3.R2Callback` and :class:`r2wrap.sb3.EpisodeCutCallback` decide at training
  start (:func:`learn_resets_envs`) and cut then; a learner's own ``_setup_learn`` can decide
  exactly as SB3 does (:func:`abandon_at_learn_start`).
- **r2wrap's trainer** cuts when a resume cannot put the env back where its checkpoint stopped.
- **You**, in a loop of your own or between two ``learn()`` calls without one of those callbacks:
  ``buffer.abandon_episodes()`` (or :func:`abandon_episodes` on any SB3 buffer) right after
  resetting envs mid-episode. ``buffer.reset()`` empties the buffer and ends every record in it.

``check_continuity=True`` (a keyword of every r2wrap buffer) adds an opt-in check: before each
``add``, a running episode whose stored next observation is not the observation given (cast to the
stored dtype first, so float64 observations of a float32 space compare equal) is cut as abandoned.
It is a safety net for loops that reset envs without saying so, not the place where episodes end.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

__all__ = [
    "EpisodeBoundaryMixin",
    "abandon_at_learn_start",
    "abandon_episodes",
    "broken_episodes",
    "learn_resets_envs",
    "remember_training_end",
    "running_episodes",
]


_NONE = np.zeros(0, dtype=np.int64)
#: The model attribute holding ``model._last_obs`` as it was when the last r2wrap callback's training ended.
OBS_AT_END = "_r2_obs_at_training_end"


def _last_row(buffer: ReplayBuffer) -> int | None:
    if buffer.pos == 0 and not buffer.full:
        return None
    return (buffer.pos - 1) % buffer.buffer_size


def running_episodes(buffer: ReplayBuffer) -> np.ndarray:
    """The env columns whose episode runs on in the buffer's last stored row.

    Note:
        An r2wrap buffer (:class:`EpisodeBoundaryMixin`) knows it from its own ``add``: the envs whose
        last added step did not end the episode, and none once something else wrote rows after it
        (demonstrations, which restart every episode) or after ``reset()``. Any other SB3 buffer:
        the columns whose last row has ``dones=0``.
    """
    if isinstance(buffer, EpisodeBoundaryMixin):
        return buffer._running_envs()
    row = _last_row(buffer)
    if row is None:
        return _NONE
    return np.flatnonzero(buffer.dones[row] == 0)


def _same_rows(stored: np.ndarray, given: Any, n_envs: int) -> np.ndarray:
    # SB3 stores np.array(obs) into an array of the space's dtype: compare in that dtype
    b = np.asarray(given).astype(stored.dtype, copy=False).reshape(n_envs, -1)
    a = stored.reshape(n_envs, -1)
    same = (a == b).all(axis=1)
    if not same.all() and np.issubdtype(a.dtype, np.floating):  # NaN equals NaN here (rare: only then)
        same = ((a == b) | (np.isnan(a) & np.isnan(b))).all(axis=1)
    return np.asarray(same)


def broken_episodes(buffer: ReplayBuffer, obs: Any) -> np.ndarray:
    """The running episodes whose stored next observation is not ``obs``: the opt-in continuity check.

    Note:
        In a run the observation of step t+1 is the next observation stored with step t (SB3's
        ``_store_transition`` stores ``_last_original_obs``, the previous ``new_obs``). ``obs`` is
        cast to the stored dtype before the comparison, so a float64 observation of a float32 space
        (SubprocVecEnv, a custom loop) continues its episode. An env whose reset observation equals
        where its episode stopped is not seen; this is a check, the cuts belong where the reset is
        known (module docstring).

    Example:
        >>> import gymnasium as gym
        >>> buf = ReplayBuffer(4, gym.spaces.Box(-1, 1, (1,)), gym.spaces.Box(-1, 1, (1,)))
        >>> buf.add(np.zeros(1), np.full(1, 0.1), np.zeros(1), np.zeros(1), np.array([False]), [{}])
        >>> broken_episodes(buf, np.full((1, 1), 0.1)), broken_episodes(buf, np.zeros((1, 1)))  # float64 given
        (array([], dtype=int64), array([0]))
    """
    running = running_episodes(buffer)
    row = _last_row(buffer)
    if row is None or running.size == 0:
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
    return running[~same[running]]


def _cut(buffer: ReplayBuffer, envs: Any, bootstrap: bool) -> np.ndarray:
    """Cut ``envs``' running episodes in the last row; ``timeouts=1`` too where ``bootstrap``."""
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
    # With optimize_memory_usage the next observation of the last row is the next row's observation,
    # which the reset's first observation will overwrite: no bootstrap there (SB3 does the same,
    # https://github.com/DLR-RM/stable-baselines3/issues/46).
    buffer.timeouts[row, running] = 1.0 if bootstrap and not buffer.optimize_memory_usage else 0.0
    return running


def abandon_episodes(buffer: ReplayBuffer, envs: Any = None) -> np.ndarray:
    """End the running episodes of ``envs`` (default: all) as abandoned; return the envs cut.

    Note:
        Call it right after resetting envs mid-episode, before the next ``add``. The last stored row
        of each becomes a time-limit cut (``dones=1, timeouts=1``): SB3's 1-step target bootstraps
        there and its n-step sum stops there. A buffer with R² bookkeeping (:class:`EpisodeBoundaryMixin`)
        first ends its own records of those episodes (no bonus, the return-to-go of the steps stored);
        it clears the ``timeouts`` flag again when it writes that row anew. A plain SB3 buffer with
        ``handle_timeout_termination=False`` never rewrites ``timeouts`` and reads every time limit as
        terminal: it gets ``dones=1`` alone, which SB3 rewrites with the row, so no flag outlives
        its row. Columns whose episode already ended are left alone, so a second call does nothing.

    Example:
        >>> import gymnasium as gym
        >>> buf = ReplayBuffer(4, gym.spaces.Box(-1, 1, (1,)), gym.spaces.Box(-1, 1, (1,)))
        >>> buf.add(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.array([False]), [{}])
        >>> abandon_episodes(buf), buf.dones[0], buf.timeouts[0]
        (array([0]), array([1.], dtype=float32), array([1.], dtype=float32))
    """
    cleared = isinstance(buffer, EpisodeBoundaryMixin) or getattr(buffer, "handle_timeout_termination", True)
    return _cut(buffer, envs, bootstrap=bool(cleared))


def learn_resets_envs(model: Any, reset_num_timesteps: bool) -> bool:
    """Whether the ``learn()`` now starting reset the envs, so the buffer's running episodes are abandoned.

    Note:
        ``BaseAlgorithm._setup_learn`` resets the envs when ``reset_num_timesteps`` is True or
        ``model._last_obs`` is None (after ``load`` or ``set_env``): then ``model._last_obs`` is a new
        object. :func:`remember_training_end` keeps the object each training ended with on the model,
        so a ``learn(reset_num_timesteps=False)`` that continues the episodes is told apart from one
        whose ``_last_obs`` had to be made anew. A model no r2wrap callback saw end a training gives
        True: a cut that was not needed costs a bonus at most, a missing one joins two episodes.
    """
    if reset_num_timesteps:
        return True
    return getattr(model, OBS_AT_END, None) is not getattr(model, "_last_obs", None)


def abandon_at_learn_start(model: Any, reset: bool) -> np.ndarray:
    """Cut the model's running episodes if ``reset``: the envs are (about to be) reset by ``learn()``.

    Note:
        For a learner of your own, in its ``_setup_learn`` before SB3's: SB3 resets the envs when
        ``reset_num_timesteps or self._last_obs is None``, so ``abandon_at_learn_start(self,
        reset_num_timesteps or self._last_obs is None)`` decides exactly where SB3 does. The callbacks
        call it at training start with :func:`learn_resets_envs`. ``HerReplayBuffer`` keeps its own
        episode records and is left alone.
    """
    buf = getattr(model, "replay_buffer", None)
    if not reset or not isinstance(buf, ReplayBuffer) or isinstance(buf, HerReplayBuffer):
        return _NONE
    return abandon_episodes(buf)


def remember_training_end(model: Any) -> None:
    """Keep ``model._last_obs`` as training ends, for :func:`learn_resets_envs` at the next start."""
    setattr(model, OBS_AT_END, getattr(model, "_last_obs", None))


class EpisodeBoundaryMixin:
    """The episode records every r2wrap buffer keeps, and the cuts made at abandonments.

    Note:
        Sits right before the SB3 buffer class (the R², return and demo-mix buffers derive from it),
        so its ``add`` runs inside theirs. It records which envs' episodes run on after each ``add``
        (:func:`running_episodes`), clears a cut's ``timeouts`` flag when its row is written again
        (SB3 rewrites it only with ``handle_timeout_termination=True``) and, with
        ``check_continuity=True``, runs the opt-in check (:func:`broken_episodes`) before writing.
        ``abandon_episodes`` cuts running episodes where a reset is known; the mixins'
        ``_episodes_abandoned`` hooks close their records of them (each calls
        ``super()._episodes_abandoned(envs)``). ``reset()`` forgets every running episode.

    Args:
        *args, **kwargs: the SB3 buffer's.
        check_continuity: cut a running episode whose stored next observation is not the observation
            given to ``add`` (a safety net; off by default).
    """

    pos: int
    n_envs: int
    dones: np.ndarray
    timeouts: np.ndarray
    handle_timeout_termination: bool
    #: Class defaults, so buffers pickled before these existed still load and run.
    check_continuity: bool = False
    _open: np.ndarray | None = None
    _pos_after_add: int | None = None

    def __init__(self, *args: Any, check_continuity: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.check_continuity = bool(check_continuity)
        self._open = np.zeros(self.n_envs, dtype=bool)  # env e's last added step did not end its episode
        self._pos_after_add = None  # pos right after our last add; another value: rows were written since

    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: list[dict[str, Any]]) -> None:
        if self.check_continuity:
            broken = broken_episodes(self, obs)  # type: ignore[arg-type]
            if broken.size:
                abandon_episodes(self, broken)  # type: ignore[arg-type]
        row = self.pos
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[misc]
        if not self.handle_timeout_termination:
            self.timeouts[row] = 0.0  # a cut written here before is gone with its row
        self._open = ~np.asarray(done, dtype=bool).reshape(self.n_envs)
        self._pos_after_add = self.pos

    def _running_envs(self) -> np.ndarray:
        if self._open is None:  # pickled before these records existed: read the last row's dones
            row = _last_row(self)  # type: ignore[arg-type]
            return _NONE if row is None else np.flatnonzero(self.dones[row] == 0)
        if self._pos_after_add != self.pos:
            return _NONE
        return np.flatnonzero(self._open)

    def _episodes_abandoned(self, envs: np.ndarray) -> None:
        """The R² bookkeeping's hook: ``envs``' running episodes end here, abandoned."""
        if self._open is not None:
            self._open[envs] = False

    def abandon_episodes(self, envs: Any = None) -> np.ndarray:
        """:func:`abandon_episodes` on this buffer: call it right after resetting envs mid-episode."""
        return abandon_episodes(self, envs)  # type: ignore[arg-type]

    def reset(self) -> None:
        """SB3's ``reset`` (the buffer is empty again); no episode runs on in it."""
        super().reset()  # type: ignore[misc]
        self._open = np.zeros(self.n_envs, dtype=bool)
        self._pos_after_add = None
