"""The slow, obvious reference of R²'s labels for tagged episodes (plain Python loops, no r2wrap maths).

:func:`r2wrap.testing.assert_relabelled` compares stored rewards with these; they are written from
the method's definition (the paper's section 2: final R, the previous L get b, failures and truncations
untouched; ζ over the last ``window`` episodes; episodes that end in the same step share a bonus),
one step at a time, so that a bug in r2wrap's vectorized code cannot hide itself.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from r2wrap.testing.envs import TaggedEnv, tagged_envs

__all__ = ["EpisodeTruth", "episode_timeline", "episode_truth", "reference_bonuses", "reference_rewards"]


@dataclass(frozen=True)
class EpisodeTruth:
    """What really happened in one episode of a :class:`~r2wrap.testing.envs.TaggedEnv` in R² form.

    Attributes:
        env_id: the sub-env.
        episode: the episode index (0 for the first episode after construction).
        length: number of transitions (the success step when it succeeded, else the time limit).
        success: whether it ended in success.
        success_step: the step (1-based) of a success signal that did not end the episode (R is
            given there, no bonus: ``terminate_on_success=False``), else None.
    """

    env_id: int
    episode: int
    length: int
    success: bool
    success_step: int | None = None


def episode_truth(env: TaggedEnv, episode: int, *, terminate_on_success: bool = True) -> EpisodeTruth:
    """The truth of ``episode`` of ``env``: it ends at its success (the R² form), else at the time limit.

    With ``terminate_on_success=False`` (and an env that does not end on success itself) every
    episode runs to the time limit and is no success: a truncation is never one, even when the
    success signal is on at the last step; R is given on the success step.

    Example:
        >>> episode_truth(TaggedEnv(success_at=[3, None, 12], max_episode_steps=10), 0)
        EpisodeTruth(env_id=0, episode=0, length=3, success=True, success_step=None)
        >>> [episode_truth(TaggedEnv(success_at=[3, None, 12], max_episode_steps=10), k).length for k in (1, 2)]
        [10, 10]
        >>> episode_truth(TaggedEnv(success_at=4, max_episode_steps=4), 0, terminate_on_success=False)
        EpisodeTruth(env_id=0, episode=0, length=4, success=False, success_step=4)
    """
    step = env.success_step(episode)
    reached = step is not None and 1 <= step <= env.max_episode_steps
    if reached and (terminate_on_success or env.terminate_on_success):
        return EpisodeTruth(env.env_id, episode, int(step), True)  # type: ignore[arg-type]
    return EpisodeTruth(env.env_id, episode, env.max_episode_steps, False, int(step) if reached else None)  # type: ignore[arg-type]


def reference_rewards(
    truth: EpisodeTruth, *, horizon: int, bonus: float, success_reward: float = 100.0, mode: str = "add"
) -> list[float]:
    """The rewards R² gives a finished episode, one Python loop iteration per step.

    The env gives ``success_reward`` on the success step and 0 elsewhere; when the episode
    succeeded, each of the ``horizon`` steps before the final one gets the bonus (added, or
    written in place with ``mode="replace"``); failed and truncated episodes keep their rewards.

    Example:
        >>> reference_rewards(EpisodeTruth(0, 0, 4, True), horizon=2, bonus=5.0)
        [0.0, 5.0, 5.0, 100.0]
        >>> reference_rewards(EpisodeTruth(0, 0, 3, False), horizon=2, bonus=5.0)
        [0.0, 0.0, 0.0]

    Args:
        truth: the episode, as the tagged env played it.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        bonus: b.
        success_reward: R.
        mode: ``"add"`` or ``"replace"``.
    """
    out = []
    for step in range(truth.length):
        is_final = step == truth.length - 1
        reward = success_reward if (truth.success and is_final) or truth.success_step == step + 1 else 0.0
        steps_before_end = truth.length - 1 - step
        if truth.success and 1 <= steps_before_end <= horizon:
            reward = reward + bonus if mode == "add" else bonus
        out.append(float(reward))
    return out


def episode_timeline(
    env: Any, n_steps: int, *, resets: Any = (), terminate_on_success: bool = True
) -> list[tuple[int, EpisodeTruth]]:
    """The episodes that end within ``n_steps`` synchronous vector steps, as ``(step, truth)`` in end order.

    Sub-envs restart right after an episode ends (SB3's ``DummyVecEnv``, Gymnasium's ``SAME_STEP``
    autoreset); episodes that end in the same step are listed in sub-env order. ``resets`` are the
    step counts after which every sub-env was reset (a ``learn()`` with ``reset_num_timesteps=True``):
    each running episode is abandoned there (not listed) and every sub-env starts a new episode.

    Example:
        >>> [(t, e.env_id, e.episode) for t, e in episode_timeline([TaggedEnv(2, env_id=0), TaggedEnv(3, env_id=1)], 4)]
        [(2, 0, 0), (3, 1, 0), (4, 0, 1)]
        >>> [(t, e.env_id, e.episode) for t, e in episode_timeline(TaggedEnv(3), 7, resets=[2])]
        [(5, 0, 1)]
    """
    envs = tagged_envs(env)
    episode = {i: 0 for i in envs}
    taken = {i: 0 for i in envs}
    reset_at = {int(r) for r in resets}
    out = []
    for step in range(1, n_steps + 1):
        if step - 1 in reset_at and step > 1:
            for i in envs:  # env.reset() starts a new episode whatever the old one had done
                episode[i], taken[i] = episode[i] + 1, 0
        for i in sorted(envs):
            taken[i] += 1
            truth = episode_truth(envs[i], episode[i], terminate_on_success=terminate_on_success)
            if taken[i] == truth.length:
                out.append((step, truth))
                episode[i], taken[i] = episode[i] + 1, 0
    return out


class _ReferenceSchedule:
    """The paper's schedule (section 2.1), one episode at a time: b·(1−ζ), then a linear decay after a plateau."""

    def __init__(self, bonus: float, window: int, adaptive: bool, decay: bool, patience: int, decay_episodes: int):
        self.bonus, self.window, self.adaptive = bonus, window, adaptive
        self.decay, self.patience, self.decay_episodes = decay, patience, decay_episodes
        self.outcomes: list[bool] = []
        self.best_rate, self.since_improvement = 0.0, 0
        self.decay_start: int | None = None

    def rate(self) -> float:
        # the last `window` episodes, the ones not played yet counted as failures
        recent = self.outcomes[-self.window :]
        return sum(recent) / self.window

    def value(self) -> float:
        factor = 1.0
        if self.decay_start is not None:
            factor = max(0.0, 1.0 - (len(self.outcomes) - self.decay_start) / self.decay_episodes)
        return self.bonus * ((1.0 - self.rate()) if self.adaptive else 1.0) * factor

    def record(self, success: bool) -> None:
        self.outcomes.append(success)
        # The plateau is judged once zeta spans a full window, and only after some success.
        if not self.decay or self.decay_start is not None or len(self.outcomes) < self.window:
            return
        if self.rate() > self.best_rate:
            self.best_rate, self.since_improvement = self.rate(), 0
        elif self.best_rate > 0:
            self.since_improvement += 1
            if self.since_improvement >= self.patience:
                self.decay_start = len(self.outcomes)


def reference_bonuses(
    env: Any,
    n_steps: int,
    *,
    bonus: float,
    window: int = 100,
    adaptive: bool = True,
    shared: bool = True,
    decay: bool = False,
    patience: int = 100,
    decay_episodes: int = 100,
    resets: Any = (),
    terminate_on_success: bool = True,
) -> tuple[dict[tuple[int, int], float], float]:
    """The bonus each episode gets when it ends, frozen then, and the schedule's value after ``n_steps``.

    ``value = bonus · (1 − ζ) · decay_factor`` (no (1 − ζ) when not adaptive), ζ the successes
    among the last ``window`` ended episodes over ``window`` (episodes not played yet are
    failures); with ``decay`` the factor falls linearly from 1 to 0 over ``decay_episodes``
    episodes once ζ (over a full window, after some success) has not improved for ``patience``
    episodes. Episodes ending in the same step all get the
    value from before any of them is counted (``shared=True``: a batch step, SB3's callback), or each
    the value after the ones of lower sub-env index (``shared=False``: one ``push`` per sub-env).
    Episodes abandoned at ``resets`` (see :func:`episode_timeline`) get nothing and are not counted.

    Example:
        >>> bonuses, now = reference_bonuses(TaggedEnv([1, None], max_episode_steps=2), 4, bonus=10.0, window=2)
        >>> bonuses, now
        ({(0, 0): 10.0, (0, 1): 0.0, (0, 2): 5.0}, 5.0)
    """
    schedule = _ReferenceSchedule(bonus, window, adaptive, decay, patience, decay_episodes)
    per_episode: dict[tuple[int, int], float] = {}
    timeline = episode_timeline(env, n_steps, resets=resets, terminate_on_success=terminate_on_success)
    for step in sorted({t for t, _ in timeline}):
        ending = [truth for t, truth in timeline if t == step]
        now = schedule.value()
        for truth in ending:
            if not shared:
                now = schedule.value()
            per_episode[(truth.env_id, truth.episode)] = now if truth.success else 0.0
            if not shared:
                schedule.record(truth.success)
        if shared:
            for truth in ending:
                schedule.record(truth.success)
    return per_episode, schedule.value()
