"""Replay buffers of the comparison learners: 1-step and n-step views of one batch, stored returns.

Both are mixins that sit before an SB3 buffer class (``NStepReplayBuffer`` or the lead's
:class:`r2wrap.sb3.R2NStepReplayBuffer`) and keep that class's own sampling code.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from r2wrap.baselines._sac import as_batch
from r2wrap.errors import InvalidParameterError
from r2wrap.sb3 import R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.sb3._gamma import require_gamma
from r2wrap.sb3.boundaries import EpisodeBoundaryMixin
from r2wrap.sb3.success_store import SuccessRecorderMixin, SuccessShelf, used_rows, validate_success_store, write_shelf
from r2wrap.transitions import Transitions

__all__ = [
    "DemoSuccesses",
    "NStepPairReplayBuffer",
    "R2NStepPairReturnReplayBuffer",
    "R2ReturnReplayBuffer",
    "ReturnReplayBuffer",
    "ReturnsMixin",
    "SuccessRecordingReplayBuffer",
    "TwoHorizonMixin",
    "discounted_returns",
    "peek_env_indices",
    "recording_buffer_class",
]


def peek_env_indices(n_envs: int, size: int) -> np.ndarray:
    """The env column SB3's next ``_get_samples`` call will draw, without drawing it.

    Note:
        SB3's ``ReplayBuffer._get_samples`` and ``NStepReplayBuffer._get_samples`` both start with
        ``np.random.randint(0, n_envs, size=len(batch_inds))`` on numpy's global generator; reading
        the same draw and restoring the generator's state gives those indices. The tests check it
        against SB3 on tagged observations, so an SB3 change that breaks it fails loudly.
    """
    state = np.random.get_state()
    idx = np.random.randint(0, n_envs, size=size)
    np.random.set_state(state)
    return idx


def discounted_returns(rewards: np.ndarray, lengths: np.ndarray, gamma: float) -> np.ndarray:
    """Return-to-go ``G_t = Σ_k γᵏ r_{t+k}`` inside each episode (episodes laid end to end).

    Example:
        >>> discounted_returns(np.array([0.0, 0.0, 100.0, 1.0, 2.0]), np.array([3, 2]), 0.5)
        array([ 25.,  50., 100.,   2.,   2.])
    """
    out = np.empty(len(rewards), dtype=np.float64)
    end = 0
    for length in lengths:
        start, end = end, end + int(length)
        g = 0.0
        for t in range(end - 1, start - 1, -1):
            g = float(rewards[t]) + gamma * g
            out[t] = g
    return out


class TwoHorizonMixin:
    """Samples the 1-step and the n-step view of the same transitions (same rows, same env columns).

    Note:
        The n-step view is SB3's ``NStepReplayBuffer._get_samples`` (the parent class's, so R²
        bonuses enter its sums); the 1-step view is the same call with ``n_steps`` set to 1 for
        the call, which is SB3's 1-step sample (reward r, next observation s', discount γ). The env
        columns agree because numpy's generator is restored between the two calls. ``gamma``, the
        n-step discount, is required (:class:`r2wrap.sb3.MissingGammaError`): SB3 passes none to a
        ``replay_buffer_class``; :class:`r2wrap.baselines.SACfD` puts the model's in.
    """

    n_steps: int

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        options = {"n_steps": kwargs["n_steps"]} if "n_steps" in kwargs else {}
        kwargs["gamma"] = require_gamma(kwargs.get("gamma"), type(self).__name__, "its n-step discount", options)
        super().__init__(*args, **kwargs)

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> Any:  # a Batch
        state = np.random.get_state()
        nstep = super()._get_samples(batch_inds, env)  # type: ignore[misc]
        np.random.set_state(state)
        n, self.n_steps = self.n_steps, 1
        try:
            one = super()._get_samples(batch_inds, env)  # type: ignore[misc]
        finally:
            self.n_steps = n
        return as_batch(one)._replace(nstep=ReplayBufferSamples(*nstep[:6]))


class ReturnsMixin(EpisodeBoundaryMixin):
    """Keeps per transition the discounted return-to-go of its episode, written when the episode ends.

    Note:
        ``returns_base`` holds ``Σ_k γᵏ r_{t+k}`` over the episode's stored rewards without any R²
        bonus and ``returns_bonus`` holds ``Σ_k γᵏ [t+k is a bonus step]``; a sample's return is
        ``returns_base + b·returns_bonus`` with the bonus ``b`` the buffer writes now, so the R²
        decay reaches stored returns too. Both are NaN while the episode runs (and for a transition
        whose episode the ring buffer cut); time-limit truncated episodes get the return of the
        steps they have (no bootstrap). Demonstrations written by ``add_demonstrations`` get their
        returns when :func:`r2wrap.sb3.add_demonstrations` writes them (any way in: the learners'
        ``add_demonstrations`` or the free function on ``model.replay_buffer``);
        an episode abandoned by a reset (:class:`r2wrap.episodes.EpisodeEnd`) gets, like a
        truncated one, the return of the steps it has, never one summed across the reset;
        rows written behind the buffer's back make the running episodes restart after them, so an
        online return never sums across them. ``gamma`` is the learner's and is required (SB3 passes
        none to a ``replay_buffer_class``; :class:`r2wrap.baselines.SACSAIL` puts the model's in).
        ``reset()`` empties the returns with the rows.
    """

    buffer_size: int
    n_envs: int
    pos: int
    rewards: np.ndarray
    dones: np.ndarray

    def __init__(self, *args: Any, gamma: float | None = None, **kwargs: Any) -> None:
        gamma = require_gamma(gamma, type(self).__name__, "its returns-to-go")
        if isinstance(self, NStepReplayBuffer) or isinstance(self, R2ReplayBuffer):
            kwargs["gamma"] = gamma
        super().__init__(*args, **kwargs)
        self.return_gamma = float(gamma)
        shape = (self.buffer_size, self.n_envs)
        self.returns_base = np.full(shape, np.nan, dtype=np.float64)
        self.returns_bonus = np.zeros(shape, dtype=np.float64)
        self._writes = 0  # rows ever written; write k is row k % buffer_size
        self._ret_start = np.zeros(self.n_envs, dtype=np.int64)
        self._next_row = 0  # where our next add should land; elsewhere means rows were written behind our back

    def _bonus_now(self) -> float:
        return float(getattr(self, "written_bonus", 0.0))

    def _bonus_rows(self, rows: np.ndarray, env: int | slice) -> np.ndarray:
        if hasattr(self, "bonus_mask"):
            return np.asarray(self.bonus_mask[rows, env], dtype=np.float64)
        return np.zeros(np.shape(self.rewards[rows, env]), dtype=np.float64)

    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: list[dict[str, Any]]) -> None:
        row = self.pos
        jump = (row - self._next_row) % self.buffer_size
        if jump:  # something else wrote rows since our last add (demos): running episodes restart here
            self._writes += jump
            self._ret_start[:] = self._writes
        count = self._writes
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[misc]
        self.returns_base[row], self.returns_bonus[row] = np.nan, 0.0
        self._writes += 1
        self._next_row = self.pos
        for e in np.flatnonzero(np.asarray(done, dtype=bool).reshape(self.n_envs)):
            self._close_returns(int(e), count + 1)

    def _close_returns(self, e: int, end: int) -> None:
        """Write the returns of env ``e``'s episode, whose last write is ``end - 1``."""
        first = max(int(self._ret_start[e]), end - self.buffer_size)
        if first < end:
            rows = np.arange(first, end) % self.buffer_size
            bonus = self._bonus_rows(rows, e)
            base = self.rewards[rows, e].astype(np.float64) - self._bonus_now() * bonus
            lengths = np.array([len(rows)])
            self.returns_base[rows, e] = discounted_returns(base, lengths, self.return_gamma)
            self.returns_bonus[rows, e] = discounted_returns(bonus, lengths, self.return_gamma)
        self._ret_start[e] = end

    def _episodes_abandoned(self, envs: np.ndarray) -> None:
        for e in envs.tolist():  # as a truncated episode: the return of the steps it has
            self._close_returns(int(e), self._writes)
        super()._episodes_abandoned(envs)

    def reset(self) -> None:
        """Empty the buffer and its returns; write counts start again with the next ``add``."""
        super().reset()  # type: ignore[misc]
        self.returns_base[:] = np.nan
        self.returns_bonus[:] = 0.0
        self._writes = 0
        self._ret_start[:] = 0
        self._next_row = 0

    def _demonstrations_written(self, demos: Transitions) -> None:
        """Fill the returns of the demo rows ``add_demonstrations`` just wrote (its column layout).

        :func:`r2wrap.sb3.add_demonstrations` calls it, so every way in (``model.add_demonstrations``
        or ``r2wrap.sb3.add_demonstrations(model.replay_buffer, ...)``) gives the same buffer.
        """
        from r2wrap.sb3.demos import demo_layout

        n = len(demos)
        idx = demo_layout(n, self.n_envs)
        rows = (self.pos - idx.shape[0] + np.arange(idx.shape[0])) % self.buffer_size
        bonus = np.zeros(n)
        rewards = np.zeros(n)
        cols = np.arange(self.n_envs)
        bonus[idx] = self._bonus_rows(rows[:, None], cols[None, :])  # type: ignore[arg-type]
        rewards[idx] = self.rewards[rows][:, cols]
        base = rewards - self._bonus_now() * bonus
        lengths = demos.lengths
        self.returns_base[rows] = discounted_returns(base, lengths, self.return_gamma)[idx]
        self.returns_bonus[rows] = discounted_returns(bonus, lengths, self.return_gamma)[idx]
        self._writes += idx.shape[0]
        self._ret_start[:] = self._writes  # as the R² buffer: a running episode restarts after demos
        self._next_row = self.pos

    def after_demonstrations(self, demos: Transitions) -> None:
        """Nothing to do: :func:`r2wrap.sb3.add_demonstrations` has filled the demo rows' returns.

        Kept so that callers written for the earlier two-step way (write, then this) still work.
        """

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> Any:  # a Batch
        env_inds = peek_env_indices(self.n_envs, len(batch_inds))
        batch = as_batch(super()._get_samples(batch_inds, env))  # type: ignore[misc]
        g = self.returns_base[batch_inds, env_inds] + self._bonus_now() * self.returns_bonus[batch_inds, env_inds]
        returns = th.as_tensor(g.reshape(-1, 1), dtype=th.float32, device=batch.rewards.device)
        return batch._replace(returns=returns)


class NStepPairReplayBuffer(TwoHorizonMixin, EpisodeBoundaryMixin, NStepReplayBuffer):
    """SB3's ``NStepReplayBuffer`` returning both views: 1-step fields and ``.nstep`` (SAC-fD)."""


class ReturnReplayBuffer(ReturnsMixin, ReplayBuffer):
    """SB3's ``ReplayBuffer`` with each episode's discounted return-to-go (SAC-SAIL)."""


class R2ReturnReplayBuffer(ReturnsMixin, R2ReplayBuffer):
    """The R² buffer with each episode's discounted return-to-go (bonus included)."""


class R2NStepPairReturnReplayBuffer(SuccessRecorderMixin, ReturnsMixin, TwoHorizonMixin, R2NStepReplayBuffer):
    """The R² n-step buffer with both views and the returns (STIR²); it records successes when asked to.

    Note:
        The recorder (:class:`r2wrap.sb3.success_store.SuccessRecorderMixin`) is off unless the
        learner turns it on (STIR²'s ``success_store``): ``add`` is then the parent's, unchanged.
    """


class SuccessRecordingReplayBuffer(SuccessRecorderMixin, ReplayBuffer):
    """SB3's ``ReplayBuffer`` that records its successful episodes for a learner's demo buffer (SAC-BC)."""


def recording_buffer_class(cls: type | None, success_store: int) -> type | None:
    """The online buffer class of a learner with a demo buffer of its own, able to record its successes.

    Note:
        ``success_store=0``: ``cls`` as it is. Otherwise SB3's ``ReplayBuffer`` (or None, SB3's
        default) becomes :class:`SuccessRecordingReplayBuffer`; a class with the recorder stays.

    Raises:
        InvalidParameterError: ``success_store`` > 0 and a buffer class that cannot record.
    """
    if not validate_success_store(success_store):
        return cls
    if cls is None or cls is ReplayBuffer:
        return SuccessRecordingReplayBuffer
    if issubclass(cls, SuccessRecorderMixin):
        return cls
    raise InvalidParameterError(
        f"`success_store`={success_store} records the online successes in the replay buffer, but "
        f"{cls.__name__} cannot: use a class built on r2wrap.sb3.success_store.SuccessRecorderMixin, "
        "or set success_store=0"
    )


class DemoSuccesses:
    """A learner's online successes in its own demo buffer (SAC-BC, STIR² with ``success_store=K``).

    Note:
        The online buffer records each successful episode (:class:`SuccessRecorderMixin`);
        :meth:`take`, called before each demo sample, moves them onto the shelf (at most K
        transitions, the oldest online-sourced episodes evicted first) and writes the shelf after
        the demonstrations with the options the demos were written with
        (:func:`r2wrap.sb3.success_store.write_shelf`): R² labels from the shared schedule, stored
        returns and n-step views for STIR², raw rewards for SAC-BC. The demonstrations' rows are
        never written. Kept on the model, so ``model.save`` keeps it with the demo buffer.
    """

    def __init__(self, cap: int) -> None:
        self.shelf = SuccessShelf(cap)
        self.demo_rows = 0
        self.options: dict[str, Any] = {}
        self._due = False  # the demo buffer was made anew: the shelf is to be written again

    def demos_written(self, store: ReplayBuffer, options: dict[str, Any]) -> None:
        """The demo buffer now holds only demonstrations, written with ``options``."""
        self.demo_rows, self.options = used_rows(store), dict(options)
        self._due = bool(self.shelf.episodes)

    def take(self, online: ReplayBuffer, store: ReplayBuffer) -> ReplayBuffer:
        """The demo buffer with the successes ``online`` recorded since the last call (grown if needed)."""
        if not isinstance(online, SuccessRecorderMixin):
            return store
        online.record_successes(self.shelf.cap)  # a no-op once on; on again after load_replay_buffer
        admitted = [self.shelf.admit(t) for t in online.pop_successes()]
        if any(admitted) or self._due:
            store = write_shelf(store, self.demo_rows, self.shelf, self.options)
            self._due = False
        return store
