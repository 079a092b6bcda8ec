"""Replay buffers that add the R² bonus from the current schedule (for ``replay_buffer_class=``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer, NStepReplayBuffer, ReplayBuffer

from r2wrap._validate import check_flag
from r2wrap.bound import validate_horizon, validate_success_reward
from r2wrap.episodes import EpisodeEnd
from r2wrap.errors import InvalidParameterError
from r2wrap.relabel import Mode, validate_mode
from r2wrap.sb3._gamma import require_gamma
from r2wrap.sb3._success import step_end
from r2wrap.sb3.boundaries import EpisodeBoundaryMixin
from r2wrap.schedule import BonusSchedule, make_schedule

__all__ = ["R2BufferMixin", "R2DictReplayBuffer", "R2NStepReplayBuffer", "R2ReplayBuffer"]


class R2BufferMixin(EpisodeBoundaryMixin):
    """The R² bookkeeping shared by the R² buffers (mixed in before an SB3 buffer class).

    Note:
        Per stored transition it keeps ``raw_rewards`` (what the env gave), ``steps_to_end`` (for the
        final L+1 steps of a successful episode, the distance to its success step, 0 on it; -1
        everywhere else: earlier steps, running, failed and truncated episodes) and ``is_demo``.
        ``rewards`` — the array SB3's own ``sample()`` reads — holds ``raw + b_t`` (or ``b_t`` with ``mode="replace"``)
        on the transitions with ``1 ≤ steps_to_end ≤ L``, with ``b_t`` the schedule's value now: it
        is rewritten whenever the value changes (at most once per finished episode), so the decay
        reaches transitions already stored while sampling stays SB3's own code, with no extra work
        per batch. Being in ``rewards`` before sampling, the bonus enters n-step sums as a reward
        (:class:`R2NStepReplayBuffer`). Steps of an episode that the ring buffer overwrote before
        the episode ended are skipped, never mislabelled.

        How each episode ended is :class:`r2wrap.episodes.EpisodeEnd`: only ``SUCCESS`` (a done
        step that is not SB3's ``TimeLimit.truncated``, with success in its info) gets the bonus;
        a success on a time-limit step is a truncation, never a success. A terminal step needs a success
        key in its info (else :class:`~r2wrap.errors.MissingSuccessSignalError`); ``success_signal=False``
        declares an env that reports none, whose terminal steps are then failures. An episode abandoned by
        a reset gets no bonus and ζ does not record it; its last row becomes a cut
        (``dones=1, timeouts=1``). Abandonments are declared where the reset is known, never guessed
        from the observations (:mod:`r2wrap.sb3.boundaries`): :class:`r2wrap.sb3.EpisodeCutCallback`
        at each ``learn()`` that resets the envs, r2wrap's trainer at a resume, or
        :meth:`abandon_episodes` in a loop of your own. ``reset()`` empties the online rows and
        every record of them (the schedule, ζ, stays).

        ``gamma`` is the learner's discount and SB3 does not pass it to a ``replay_buffer_class``:
        give it in ``replay_buffer_kwargs``. It is needed for the default bonus (no ``bonus`` nor
        ``schedule``) and by the n-step form (its discount); without it those are refused
        (:class:`r2wrap.sb3.MissingGammaError`). At training start the callbacks and r2wrap's
        learners check it against ``model.gamma`` (:func:`r2wrap.sb3.check_buffer_gamma`).

    Args:
        args, kwargs: the SB3 buffer's own arguments.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        bonus: b, or None for the bound of eq. (1) (then ``gamma`` is needed).
        success_reward: R, the reward of the success step.
        gamma: the learner's discount.
        schedule: a schedule to share (instead of ``bonus`` and ``schedule_kwargs``).
        mode: ``"add"`` (raw + b) or ``"replace"`` (b) on the bonus transitions.
        schedule_kwargs: :class:`~r2wrap.BonusSchedule`'s other options.
        success_signal: False for an env that reports no success (its terminal steps are failures).
    """

    buffer_size: int
    n_envs: int
    pos: int
    full: bool
    rewards: np.ndarray

    def __init__(
        self,
        *args: Any,
        horizon: int = 5,
        bonus: float | None = None,
        success_reward: float = 100.0,
        gamma: float | None = None,
        schedule: BonusSchedule | None = None,
        mode: Mode = "add",
        schedule_kwargs: dict[str, Any] | None = None,
        success_signal: bool = True,
        **kwargs: Any,
    ) -> None:
        horizon, mode = validate_horizon(horizon), validate_mode(mode)  # named before a missing gamma is
        check_flag("success_signal", success_signal)
        success_reward = validate_success_reward(success_reward)
        nstep = isinstance(self, NStepReplayBuffer)
        if gamma is not None or nstep or (bonus is None and schedule is None):
            why = "its n-step discount" if nstep else "the default bonus of eq. (1) (or pass `bonus=`)"
            given = {"bonus": bonus, "success_reward": success_reward, "mode": mode, "schedule_kwargs": schedule_kwargs}
            options = {
                **getattr(self, "_given_options", {}),  # a mixin's before this one (the demo mix's)
                "horizon": horizon,
                **{k: v for k, v in given.items() if v not in (None, 100.0, "add")},
                **{k: kwargs[k] for k in ("n_steps", "handle_timeout_termination") if k in kwargs},
            }
            gamma = require_gamma(gamma, type(self).__name__, why, options)
        if nstep:
            kwargs["gamma"] = gamma  # the n-step discount and the bound's gamma are the learner's one gamma
        super().__init__(*args, **kwargs)
        self.bound_gamma = gamma
        self.allow_above_bound = bool((schedule_kwargs or {}).get("allow_above_bound", False))
        self.horizon, self.mode, self.success_reward = horizon, mode, success_reward
        self.success_signal = success_signal  # False: a terminal step without a success key is a failure
        self.schedule = make_schedule(
            schedule, bonus, self.horizon, success_reward, gamma, owner=type(self).__name__, **(schedule_kwargs or {})
        )
        shape = (self.buffer_size, self.n_envs)
        self.raw_rewards = np.zeros(shape, dtype=np.float32)
        self.steps_to_end = np.full(shape, -1, dtype=np.int32)
        self.is_demo = np.zeros(shape, dtype=bool)
        self.bonus_mask = np.zeros(shape, dtype=bool)
        self.rows_written = 0  # rows ever written; row of write k is k % buffer_size
        self.episode_start = np.zeros(self.n_envs, dtype=np.int64)  # write count of each running episode's start
        self.relabelled_episodes = 0
        self._written_value = self.schedule.value

    # -- the bonus -----------------------------------------------------------------------------
    def refresh_bonus(self) -> None:
        """Rewrite ``rewards`` on the bonus transitions from the schedule's current value."""
        value = self.schedule.value
        mask = self.bonus_mask
        base = 0.0 if self.mode == "replace" else self.raw_rewards[mask]
        self.rewards[mask] = base + value
        self._written_value = value

    @property
    def written_bonus(self) -> float:
        """The bonus value ``rewards`` holds now on the bonus transitions."""
        return self._written_value

    def sync_bonus(self) -> None:
        """Rewrite the bonus if the schedule moved on (e.g. a schedule shared with another buffer)."""
        if self.schedule.value != self._written_value:
            self.refresh_bonus()

    def _mark(self, rows: np.ndarray, env: int, steps: np.ndarray) -> None:
        """Record the distances to the success; the rewards are written by the caller afterwards."""
        self.steps_to_end[rows, env] = steps
        self.bonus_mask[rows, env] = (steps >= 1) & (steps <= self.horizon)

    def _write_bonus(self, rows: np.ndarray, env: int) -> None:
        on = self.bonus_mask[rows, env]
        raw = self.raw_rewards[rows, env]
        self.rewards[rows, env] = np.where(on, (0.0 if self.mode == "replace" else raw) + self._written_value, raw)

    # -- online transitions --------------------------------------------------------------------
    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: list[dict[str, Any]]) -> None:
        """SB3's ``add``, plus the R² bookkeeping; relabels each episode that ends here in success."""
        row, count = self.pos, self.rows_written
        if not np.isfinite(reward).all():
            raise InvalidParameterError(
                f"`reward` should be finite. Received {np.asarray(reward).tolist()}; the transition was not stored"
            )
        done = np.asarray(done, dtype=bool).reshape(self.n_envs)
        ends = [step_end(infos[e], int(e), success_signal=self.success_signal) for e in np.flatnonzero(done)]
        super().add(obs, next_obs, action, reward, done, infos)  # abandoned episodes are cut in here
        self.raw_rewards[row] = np.asarray(reward, dtype=np.float32).reshape(self.n_envs)
        self.steps_to_end[row], self.is_demo[row], self.bonus_mask[row] = -1, False, False
        self.rows_written += 1
        marked: list[tuple[np.ndarray, int]] = []
        for e, end in zip(np.flatnonzero(done).tolist(), ends, strict=True):
            if end is EpisodeEnd.SUCCESS:
                # counts [first, count] are the episode's stored steps that are still in the buffer;
                # e.g. size 4, start 2, count 7: counts 4..7 -> rows 0..3; counts 2, 3 were overwritten.
                first = max(int(self.episode_start[e]), count - self.horizon, count + 1 - self.buffer_size)
                counts = np.arange(first, count + 1)
                rows = counts % self.buffer_size
                self._mark(rows, int(e), count - counts)
                marked.append((rows, int(e)))
                self.relabelled_episodes += 1
            self.episode_start[e] = count + 1
        # Record every outcome of this step first, then write: all rows get the same, current value.
        for end in ends:
            self.schedule.record(end.success)
        if self.schedule.value != self._written_value:
            self.refresh_bonus()
        else:
            for rows, e in marked:
                self._write_bonus(rows, e)

    def _episodes_abandoned(self, envs: np.ndarray) -> None:
        # the next row starts a new episode; the abandoned one's rows keep their raw rewards
        self.episode_start[envs] = self.rows_written
        super()._episodes_abandoned(envs)

    def reset(self) -> None:
        """Empty the buffer (SB3's ``reset``: ``pos = 0``) and every R² record of its rows.

        Write counts, episode starts, distances to success, demo flags and bonus marks start again
        with the next ``add``, so a bonus lands on the rows that episode wrote; the schedule (ζ) is
        the learner's and stays.
        """
        super().reset()
        self.raw_rewards[:] = 0.0
        self.steps_to_end[:] = -1
        self.is_demo[:] = False
        self.bonus_mask[:] = False
        self.rows_written = 0
        self.episode_start[:] = 0

    # -- demonstrations ------------------------------------------------------------------------
    def _after_demo_rows(self, rows: np.ndarray, raw: np.ndarray, steps: np.ndarray, is_demo: np.ndarray) -> None:
        """Record metadata for rows that ``add_demonstrations`` wrote (arrays of shape (m, n_envs))."""
        self.raw_rewards[rows] = raw
        self.is_demo[rows] = is_demo
        self.steps_to_end[rows] = steps
        on = (steps >= 1) & (steps <= self.horizon)
        self.bonus_mask[rows] = on
        self.rewards[rows] = np.where(on, (0.0 if self.mode == "replace" else raw) + self.schedule.value, raw)
        self.rows_written += len(rows)
        # A running episode cannot straddle demo rows: its earlier steps will simply get no bonus.
        self.episode_start[:] = self.rows_written


class R2ReplayBuffer(R2BufferMixin, ReplayBuffer):
    """SB3's ``ReplayBuffer`` with the R² bonus added from the current schedule.

    Note:
        Use it as ``SAC(..., gamma=0.95, replay_buffer_class=R2ReplayBuffer,
        replay_buffer_kwargs=dict(horizon=5, gamma=0.95))`` and ``model.learn(n,
        callback=EpisodeCutCallback())``. The bonus
        defaults to the largest eq. (1) allows for ``success_reward`` and ``gamma``, the learner's γ,
        which SB3 does not pass to a ``replay_buffer_class``: give it (without it and without
        ``bonus`` the buffer is refused, :class:`r2wrap.sb3.MissingGammaError`).
        :class:`r2wrap.sb3.EpisodeCutCallback` checks it against the model's at every ``learn()`` and
        cuts the episodes a ``learn()`` that resets the envs abandons; without it, call
        ``model.replay_buffer.abandon_episodes()`` before a second ``learn()`` that resets
        (``reset_num_timesteps=True``, SB3's default, or after ``load``/``set_env``).
        Success is read from each finished episode's info (``is_success``, as
        :class:`r2wrap.RewardRelabelWrapper` writes, or ``success``). The buffer owns the schedule
        (ζ over every sub-env's episodes): do not combine it with :class:`r2wrap.sb3.R2Callback`,
        which would add the bonus a second time. See :class:`R2BufferMixin` for the bookkeeping.

    Example:
        >>> import gymnasium as gym
        >>> obs_space = gym.spaces.Box(-1, 1, (2,)); act_space = gym.spaces.Box(-1, 1, (1,))
        >>> buf = R2ReplayBuffer(10, obs_space, act_space, horizon=2, bonus=5.0,
        ...                      schedule_kwargs=dict(adaptive=False))
        >>> z = np.zeros((1, 2)); a = np.zeros((1, 1))
        >>> for t in range(4):
        ...     done = t == 3
        ...     buf.add(z, z, a, np.array([100.0 * done]), np.array([done]), [{"is_success": done}])
        >>> buf.rewards[:4, 0], buf.steps_to_end[:4, 0]
        (array([  0.,   5.,   5., 100.], dtype=float32), array([-1,  2,  1,  0], dtype=int32))
    """


class R2NStepReplayBuffer(R2BufferMixin, NStepReplayBuffer):
    """SB3's ``NStepReplayBuffer`` with the R² bonus: the bonus enters the n-step sum as a reward.

    Note:
        ``replay_buffer_kwargs=dict(n_steps=5, horizon=5, gamma=0.95)``: one ``gamma``, the model's,
        serves both the n-step discount and the bound of eq. (1); it is required (SB3's
        ``NStepReplayBuffer`` would otherwise discount with its own default 0.99).
    """


class R2DictReplayBuffer(R2BufferMixin, DictReplayBuffer):
    """SB3's ``DictReplayBuffer`` (dict observations) with the R² bonus from the current schedule."""
