"""Framework-free episode bookkeeping: push transitions per env, pop finished episodes relabelled."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap.bound import default_bonus, validate_horizon
from r2wrap.errors import InvalidParameterError
from r2wrap.relabel import Mode, relabel_rewards, validate_mode
from r2wrap.schedule import BonusSchedule

__all__ = ["Episode", "EpisodeRelabeler", "make_schedule"]


def make_schedule(
    schedule: BonusSchedule | None,
    bonus: float | None,
    horizon: int,
    success_reward: float,
    gamma: float | None,
    *,
    owner: str = "BonusSchedule",
    **schedule_kwargs: Any,
) -> BonusSchedule:
    """The schedule given, or a new one whose bonus defaults to the largest eq. (1) allows.

    Note:
        Without ``bonus`` and ``gamma`` the undiscounted bound is used with an
        :class:`~r2wrap.errors.UndiscountedBoundWarning` naming ``owner``
        (:func:`r2wrap.bound.default_bonus`).

    Example:
        >>> round(make_schedule(None, None, 5, 100.0, 0.95).bonus, 2)
        17.1
    """
    if schedule is not None:
        if bonus is not None or schedule_kwargs:
            raise InvalidParameterError(
                "pass either `schedule` or `bonus`/schedule options, not both. "
                f"Received schedule={schedule!r} and bonus={bonus!r}, options {sorted(schedule_kwargs)}"
            )
        return schedule
    b = default_bonus(success_reward, horizon, gamma, owner=owner, stacklevel=4) if bonus is None else bonus
    return BonusSchedule(b, success_reward=success_reward, horizon=horizon, gamma=gamma, **schedule_kwargs)


@dataclass
class Episode:
    """A finished episode, relabelled.

    Attributes:
        env_index: which sub-env it came from.
        raw_rewards: the rewards as the env gave them.
        rewards: the R²-relabelled rewards.
        success: whether it ended in success.
        truncated: whether it was cut by a time limit.
        bonus: the bonus written (b·(1−ζ)·decay at the time it ended; 0 when it failed).
        success_rate: ζ just before this episode was recorded.
        fields: every other per-step array that was pushed (obs, actions, ...), stacked.
    """

    env_index: int
    raw_rewards: NDArray[np.float64]
    rewards: NDArray[np.float64]
    success: bool
    truncated: bool
    bonus: float
    success_rate: float
    fields: dict[str, NDArray[Any]] = field(default_factory=dict)

    @property
    def length(self) -> int:
        """Number of transitions."""
        return int(self.rewards.size)


class EpisodeRelabeler:
    """Collects transitions per env index and hands back finished episodes, relabelled the R² way.

    Note:
        This is the piece for a learner of your own (no SB3): push every step, pop the finished
        episodes and write them to your buffer. It owns the :class:`BonusSchedule`: ζ counts the
        episodes of all env indices together, and all episodes that end in the same
        :meth:`push_batch` call get the same bonus (the value before any of them is recorded).

    Example:
        >>> rl = EpisodeRelabeler(n_envs=1, horizon=2, bonus=10.0, adaptive=False, decay=False)
        >>> for t in range(4):
        ...     done = t == 3
        ...     _ = rl.push(0, reward=100.0 * done, terminated=done, truncated=False, success=done, obs=t)
        >>> ep = rl.pop()[0]
        >>> ep.rewards, ep.fields["obs"], ep.success
        (array([  0.,  10.,  10., 100.]), array([0, 1, 2, 3]), True)

    Args:
        n_envs: number of sub-envs whose steps are pushed.
        horizon: L.
        bonus: b (default: the largest eq. (1) allows for ``success_reward`` and ``gamma``).
        schedule: a ready :class:`BonusSchedule` instead of ``bonus`` and its options.
        mode: "add" or "replace".
        success_reward: R, for the bound.
        gamma: the learner's discount, for the bound (None: the undiscounted bound, with an
            :class:`~r2wrap.errors.UndiscountedBoundWarning` when ``bonus`` is not given).
        **schedule_kwargs: passed to :class:`BonusSchedule` (window, adaptive, decay, ...).
    """

    def __init__(
        self,
        n_envs: int = 1,
        *,
        horizon: int = 5,
        bonus: float | None = None,
        schedule: BonusSchedule | None = None,
        mode: Mode = "add",
        success_reward: float = 100.0,
        gamma: float | None = None,
        **schedule_kwargs: Any,
    ) -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise InvalidParameterError(f"`n_envs` should be an integer >= 1. Received {n_envs!r}")
        self.n_envs = n_envs
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)
        self.schedule = make_schedule(
            schedule, bonus, self.horizon, success_reward, gamma, owner="EpisodeRelabeler", **schedule_kwargs
        )
        self._steps: list[list[dict[str, Any]]] = [[] for _ in range(n_envs)]
        self._rewards: list[list[float]] = [[] for _ in range(n_envs)]
        self._finished: list[Episode] = []

    def _check_index(self, env_index: int) -> None:
        if not 0 <= env_index < self.n_envs:
            raise InvalidParameterError(f"`env_index` should be in [0, {self.n_envs}). Received {env_index!r}")

    def _append(self, env_index: int, reward: float, fields: dict[str, Any]) -> None:
        if not np.isfinite(reward):
            raise InvalidParameterError(
                f"`reward` should be finite. Received {reward!r} for env {env_index}, step "
                f"{len(self._rewards[env_index])}; the transition was not stored"
            )
        self._rewards[env_index].append(float(reward))
        self._steps[env_index].append(fields)

    def _close(self, env_index: int, success: bool, truncated: bool, bonus: float, rate: float) -> Episode:
        raw = np.asarray(self._rewards[env_index], dtype=np.float64)
        steps = self._steps[env_index]
        stacked = {k: np.stack([np.asarray(s[k]) for s in steps]) for k in steps[0]} if steps[0] else {}
        written = bonus if success else 0.0
        rewards = relabel_rewards(raw, success, self.horizon, written, mode=self.mode).astype(np.float64)
        self._steps[env_index], self._rewards[env_index] = [], []
        return Episode(env_index, raw, rewards, success, truncated, written, rate, stacked)

    def push(
        self,
        env_index: int,
        *,
        reward: float,
        terminated: bool,
        truncated: bool,
        success: bool,
        **fields: Any,
    ) -> Episode | None:
        """Push one transition of one env; return its episode, relabelled, if this step ended it."""
        self._check_index(env_index)
        self._append(env_index, reward, fields)
        if not (terminated or truncated):
            return None
        episode = self._close(
            env_index, bool(success), bool(truncated), self.schedule.value, self.schedule.success_rate
        )
        self.schedule.record(episode.success)
        self._finished.append(episode)
        return episode

    def push_batch(
        self,
        *,
        rewards: ArrayLike,
        terminated: ArrayLike,
        truncated: ArrayLike,
        success: ArrayLike,
        **fields: ArrayLike,
    ) -> list[Episode]:
        """Push one step of every env (arrays of length ``n_envs``); return the episodes it ended."""
        r = np.asarray(rewards, dtype=np.float64).reshape(-1)
        te, tr, su = (np.asarray(x, dtype=bool).reshape(-1) for x in (terminated, truncated, success))
        arrays = {k: np.asarray(v) for k, v in fields.items()}
        for name, arr in {"rewards": r, "terminated": te, "truncated": tr, "success": su, **arrays}.items():
            if arr.shape[:1] != (self.n_envs,):
                raise InvalidParameterError(
                    f"`{name}` should have one entry per env ({self.n_envs}). Received shape {arr.shape}"
                )
        if not np.isfinite(r).all():
            raise InvalidParameterError(f"`rewards` should be finite. Received {r}; no transition was stored")
        bonus, rate = self.schedule.value, self.schedule.success_rate
        ended: list[Episode] = []
        for i in range(self.n_envs):
            self._append(i, float(r[i]), {k: v[i] for k, v in arrays.items()})
            if te[i] or tr[i]:
                ended.append(self._close(i, bool(su[i]), bool(tr[i]), bonus, rate))
        for ep in ended:
            self.schedule.record(ep.success)
        self._finished.extend(ended)
        return ended

    def pop(self) -> list[Episode]:
        """Return the episodes finished since the last call, oldest first, and forget them."""
        out, self._finished = self._finished, []
        return out

    def running_length(self, env_index: int) -> int:
        """How many steps the running episode of ``env_index`` holds."""
        self._check_index(env_index)
        return len(self._rewards[env_index])
