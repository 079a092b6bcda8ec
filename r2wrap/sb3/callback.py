"""``R2Callback``: relabel each successful episode in ``model.replay_buffer`` once it has ended.

``EpisodeCutCallback``: the training-start part alone (γ checked, abandoned episodes cut), for the
r2wrap buffers that relabel themselves.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from r2wrap._validate import check_flag
from r2wrap.bound import check_bonus, max_bonus, validate_bonus, validate_horizon, validate_success_reward
from r2wrap.errors import InvalidParameterError, ScheduleConflictError
from r2wrap.relabel import Mode, validate_mode
from r2wrap.sb3._gamma import check_buffer_gamma
from r2wrap.sb3._success import step_end
from r2wrap.sb3.boundaries import abandon_at_learn_start, learn_resets_envs, remember_training_end
from r2wrap.sb3.buffer import R2BufferMixin
from r2wrap.schedule import BonusSchedule, make_schedule

__all__ = ["EpisodeCutCallback", "R2Callback"]

#: The attribute of the model that carries the schedule, so ``model.save`` keeps it.
MODEL_ATTR = "r2_schedule"
#: The settings of a schedule (the rest of its state is counters).
SETTINGS = ("bonus", "window", "adaptive", "decay", "patience", "decay_episodes", "min_improvement")


def _settings(schedule: BonusSchedule) -> dict[str, Any]:
    return {k: getattr(schedule, k) for k in SETTINGS}


class _LearnStart(BaseCallback):
    """What every r2wrap callback does when a ``learn()`` starts and ends: γ checked, abandonments cut."""

    def _cut_abandoned(self) -> bool:
        """Check the buffer's γ; if this ``learn()`` reset the envs, cut the episodes it abandoned.

        Returns whether the envs were reset (:func:`r2wrap.sb3.boundaries.learn_resets_envs`).
        """
        model = self.model
        check_buffer_gamma(model)
        reset = learn_resets_envs(model, bool(self.locals.get("reset_num_timesteps", True)))
        abandon_at_learn_start(model, reset)  # HER's buffer keeps its own episode records
        return reset

    def _on_training_end(self) -> None:
        remember_training_end(self.model)


class EpisodeCutCallback(_LearnStart):
    """Cuts the episodes each ``learn()`` abandons and checks the buffer's γ: for ``replay_buffer_class=``.

    Note:
        An r2wrap buffer (:class:`r2wrap.sb3.R2ReplayBuffer` and its n-step, dict and demo-mix forms,
        the learners' return buffers) cannot see a ``learn()`` start; this callback can. At each
        training start it refuses a buffer whose γ is not the model's
        (:func:`r2wrap.sb3.check_buffer_gamma`) and, when SB3 has just reset the envs
        (``reset_num_timesteps=True``, SB3's default, or ``model._last_obs`` made anew after
        ``load``/``set_env``: :func:`r2wrap.sb3.boundaries.learn_resets_envs`), ends the running
        episodes as abandoned (:func:`r2wrap.sb3.abandon_episodes`): their last row becomes a cut,
        they get no bonus and ζ does not count them. A ``learn(reset_num_timesteps=False)`` that
        continues the episodes keeps them. Pass it to every ``learn()`` of the model (a fresh one
        each time is fine); without it, call ``model.replay_buffer.abandon_episodes()`` before a
        ``learn()`` that resets. It works on any SB3 off-policy buffer (not ``HerReplayBuffer``,
        which keeps its own episodes). Do not combine it with :class:`R2Callback`, which does the same.

    Example:
        >>> import r2wrap
        >>> from stable_baselines3 import SAC
        >>> from r2wrap.sb3 import R2ReplayBuffer
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=6), gamma=0.95)
        >>> rb = dict(horizon=2, gamma=0.95, bonus=10.0, schedule_kwargs=dict(adaptive=False))
        >>> model = SAC("MlpPolicy", env, gamma=0.95, learning_starts=100, seed=0,
        ...             replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=rb)
        >>> _ = model.learn(2, callback=EpisodeCutCallback())
        >>> _ = model.learn(4, callback=EpisodeCutCallback())  # resets: episode 0 is abandoned after 2 steps
        >>> buf = model.replay_buffer
        >>> buf.observations[:6, 0, 1], buf.timeouts[:6, 0], buf.rewards[:6, 0]
        (array([0., 0., 1., 1., 1., 1.], dtype=float32), array([0., 1., 0., 0., 0., 0.], dtype=float32),
         array([  0.,   0.,   0.,  10.,  10., 100.], dtype=float32))

    Raises:
        GammaMismatchError: at ``learn()``, a buffer γ other than the model's.
    """

    def _on_training_start(self) -> None:
        self._cut_abandoned()

    def _on_step(self) -> bool:
        return True


class R2Callback(_LearnStart):
    """The R² episode-buffer callback for any SB3 off-policy algorithm (SAC, TD3, DDPG, DQN).

    Note:
        For every env index it remembers the buffer rows of the running episode's last L+1 steps;
        when an episode ends in success, the L non-final steps before the success step get the bonus,
        added in place to ``model.replay_buffer.rewards`` (frozen at that moment, as in the authors'
        code; :class:`r2wrap.sb3.R2ReplayBuffer` instead applies the current bonus at sample time).
        Failed and truncated episodes are left alone (:class:`r2wrap.episodes.EpisodeEnd`: a success
        on a time-limit step is a truncation, never a success). Steps that the ring buffer has already
        overwritten are skipped, never mislabelled; if something else writes the buffer during an
        episode (``pos`` jumps), that episode's earlier steps are skipped too. A ``learn()`` that
        resets the envs (``reset_num_timesteps=True``, SB3's default, or a ``model._last_obs`` made
        anew after ``load``/``set_env``: :func:`r2wrap.sb3.boundaries.learn_resets_envs`, decided at
        training start) abandons the running episodes: they get no bonus, ζ does not count them,
        and their last row becomes a cut (``dones=1, timeouts=1``; ``dones=1`` alone in a buffer
        with ``handle_timeout_termination=False``, which reads every time limit as terminal) so that
        n-step sums stop there (:func:`r2wrap.sb3.boundaries.abandon_episodes`). At training start it
        also refuses a buffer whose γ (an n-step discount) is not the model's
        (:func:`r2wrap.sb3.check_buffer_gamma`).

        All episodes that end in the same env step get the same bonus, ``schedule.value`` before any
        of them is recorded; then each outcome is recorded, so ζ counts the episodes of all sub-envs.
        Logs ``r2/bonus``, ``r2/success_rate`` and ``r2/relabelled_episodes``.

        **The schedule exists from construction** (``callback.schedule``), so the wrappers can share
        it: ``RewardRelabelWrapper(env, schedule=callback.schedule)``. Its bonus, when not given,
        is the largest eq. (1) allows for the env's R and the model's γ: it is 0 until ``learn()``
        starts and sets it. The callback keeps this one object for its whole life.

        **A model that already has a schedule.** The schedule is stored on the model
        (``model.r2_schedule``), so ``model.save`` keeps it. A new ``R2Callback`` on a model that has
        one (after a ``learn`` or a ``load``) continues it: the model's state is loaded into the
        callback's own schedule. If the callback was given settings (``bonus``, ``schedule=``,
        ``window``, ``adaptive``, ``decay``, ...) that differ from the model's schedule, it raises
        :class:`~r2wrap.errors.ScheduleConflictError` rather than ignore them; ``del
        model.r2_schedule`` first to start a new schedule.

        With ``HerReplayBuffer`` the bonus goes to the stored (real) transitions; HER's virtual
        transitions get their reward from ``compute_reward`` at sample time and no bonus.

    Example:
        >>> import gymnasium as gym, r2wrap
        >>> from stable_baselines3 import SAC
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=6))
        >>> model = SAC("MlpPolicy", env, gamma=0.95, learning_starts=100, seed=0)
        >>> cb = R2Callback(horizon=2, bonus=10.0, adaptive=False)
        >>> _ = model.learn(8, callback=cb)
        >>> model.replay_buffer.rewards[:8, 0]
        array([  0.,  10.,  10., 100.,   0.,  10.,  10., 100.], dtype=float32)

    Args:
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        bonus: b (default: the largest eq. (1) allows for the env's R and the model's gamma).
        schedule: a ready :class:`r2wrap.BonusSchedule` instead of ``bonus`` and its options.
        mode: "add" or "replace".
        success_reward: R for the bound (default: read from the :class:`r2wrap.RewardRelabelWrapper`
            inside the env, else 100).
        allow_above_bound: warn instead of raising when b is above eq. (1).
        success_signal: False for an env that reports no success: its terminal steps are failures
            (default: a terminal step without ``is_success``/``success`` raises).
        **schedule_kwargs: window, adaptive, decay, patience, decay_episodes, min_improvement.

    Raises:
        InvalidParameterError: on an on-policy algorithm, with an R² replay buffer, or bad L/b/mode.
        ScheduleConflictError: at ``learn()``, settings that differ from the model's schedule.
        BonusAboveBoundError: at ``learn()``, ``bonus`` above eq. (1) for the env's R and the model's γ.
    """

    def __init__(
        self,
        horizon: int = 5,
        bonus: float | None = None,
        schedule: BonusSchedule | None = None,
        mode: Mode = "add",
        success_reward: float | None = None,
        allow_above_bound: bool = False,
        success_signal: bool = True,
        verbose: int = 0,
        **schedule_kwargs: Any,
    ) -> None:
        super().__init__(verbose)
        self.success_signal = check_flag("success_signal", success_signal)
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)
        self._bonus = None if bonus is None else validate_bonus(bonus)
        self._success_reward = None if success_reward is None else validate_success_reward(success_reward)
        self._allow_above_bound = bool(allow_above_bound)
        if schedule is not None:
            make_schedule(schedule, bonus, self.horizon, 100.0, 1.0, **schedule_kwargs)  # validates the mix
        self._given_schedule = schedule
        # the settings asked for (compared with a schedule the model already has)
        self._asked = {**schedule_kwargs, **({} if bonus is None else {"bonus": self._bonus})}
        # Built now, so wrappers can share it; a default bonus is set when learn() knows R and gamma.
        try:
            self.schedule: BonusSchedule = (
                schedule
                if schedule is not None
                else BonusSchedule(0.0 if self._bonus is None else self._bonus, **schedule_kwargs)
            )
        except TypeError as exc:
            raise InvalidParameterError(
                f"unknown R2Callback option: {exc}; schedule options are {', '.join(SETTINGS[1:])}"
            ) from None
        self._bonus_pending = schedule is None and self._bonus is None
        self._bound_checked = schedule is not None
        self.relabelled_episodes = 0

    def _init_callback(self) -> None:
        model = self.model
        if not isinstance(model, OffPolicyAlgorithm) or not isinstance(model.replay_buffer, ReplayBuffer):
            raise InvalidParameterError(
                "R2Callback needs an off-policy algorithm with a replay buffer (SAC, TD3, DDPG, DQN). "
                f"Received {type(model).__name__}"
            )
        if isinstance(model.replay_buffer, R2BufferMixin):
            raise InvalidParameterError(
                f"the model's replay buffer is an {type(model.replay_buffer).__name__}, which adds the bonus "
                "itself; use either it or R2Callback, not both"
            )
        self.buffer = model.replay_buffer
        self._take_schedule(model)
        n = self.training_env.num_envs
        if len(getattr(self, "_rows", ())) != n:
            self._rows: list[deque[int]] = [deque(maxlen=self.horizon + 1) for _ in range(n)]
            self._expected_pos: int | None = None

    def _on_training_start(self) -> None:
        # learn(..., reset_num_timesteps=False) continues the running episodes: keep their rows.
        # A learn() that reset the envs abandoned them: cut them in the buffer, forget their rows.
        if self._cut_abandoned():
            for rows in self._rows:
                rows.clear()

    def _take_schedule(self, model: OffPolicyAlgorithm) -> None:
        """Continue the model's schedule in ours, or set our default bonus; put ours on the model."""
        existing = getattr(model, MODEL_ATTR, None)
        if isinstance(existing, BonusSchedule) and existing is not self.schedule:
            self._check_same(existing)
            self.schedule.load_state_dict(existing.state_dict())
            self._bonus_pending, self._bound_checked = False, True
        r = self._success_reward if self._success_reward is not None else self._env_success_reward()
        if self._bonus_pending:
            self.schedule.bonus = max_bonus(r, self.horizon, model.gamma)
            self._bonus_pending, self._bound_checked = False, True
        elif not self._bound_checked:
            check_bonus(self.schedule.bonus, r, self.horizon, model.gamma, allow_above_bound=self._allow_above_bound)
            self._bound_checked = True
        setattr(model, MODEL_ATTR, self.schedule)

    def _check_same(self, existing: BonusSchedule) -> None:
        theirs = _settings(existing)
        if self._given_schedule is not None:
            asked, how = _settings(self._given_schedule), "schedule="
        else:
            asked, how = self._asked, "settings"
        differ = {k: v for k, v in asked.items() if k in theirs and not np.isclose(float(v), float(theirs[k]))}
        if differ:
            listed = ", ".join(f"{k}={v!r} (the model's: {theirs[k]!r})" for k, v in differ.items())
            raise ScheduleConflictError(
                f"the model already has an R² schedule (model.{MODEL_ATTR}, from an earlier learn() or a load) "
                f"and this R2Callback's {how} differ: {listed}. Pass no schedule settings (or the same) to "
                f"continue it, or `del model.{MODEL_ATTR}` to start a new schedule"
            )

    def _env_success_reward(self) -> float:
        try:
            values = self.training_env.get_attr("success_reward")
        except AttributeError:
            return 100.0
        return float(values[0])

    def _on_step(self) -> bool:
        # Called before SB3 stores this step, so ``buffer.pos`` is the row this step goes to.
        pos = self.buffer.pos
        if self._expected_pos is not None and pos != self._expected_pos:
            for rows in self._rows:  # the buffer was written by someone else: forget, never mislabel
                rows.clear()
        self._expected_pos = (pos + 1) % self.buffer.buffer_size
        for rows in self._rows:
            if rows and rows[0] == pos:  # this step overwrites the oldest remembered row
                rows.popleft()
            rows.append(pos)
        dones = self.locals["dones"]
        if dones.any():  # the common case, no episode ending, costs one check
            self._relabel(np.flatnonzero(dones).tolist(), self.locals["infos"])
        return True

    def _relabel(self, ended: list[int], infos: list[dict[str, Any]]) -> None:
        bonus = self.schedule.value  # one value for every episode that ends in this step
        outcomes = [
            step_end(infos[e], e, success_signal=self.success_signal) for e in ended
        ]  # a time-limit step is never a success
        for e, end in zip(ended, outcomes, strict=True):
            idx = np.asarray(self._rows[e], dtype=np.int64)[:-1]  # the last row is this step: it keeps R
            if end.success and idx.size and bonus > 0:
                current = self.buffer.rewards[idx, e]
                self.buffer.rewards[idx, e] = bonus if self.mode == "replace" else current + bonus
            self.relabelled_episodes += int(end.success)
            self._rows[e].clear()
        for end in outcomes:
            self.schedule.record(end.success)
        self.logger.record("r2/bonus", bonus)
        self.logger.record("r2/success_rate", self.schedule.success_rate)
        self.logger.record("r2/relabelled_episodes", self.relabelled_episodes)
