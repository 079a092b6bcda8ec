"""Framework-free episode bookkeeping: push transitions per env, pop finished episodes relabelled."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap._validate import check_int
from r2wrap.bound import validate_horizon
from r2wrap.errors import InvalidParameterError
from r2wrap.relabel import Mode, relabel_rewards, validate_mode
from r2wrap.schedule import BonusSchedule
from r2wrap.schedule import make_schedule as _make_schedule  # not bound as make_schedule: see __getattr__

__all__ = [
    "Episode",
    "EpisodeEnd",
    "EpisodeRelabeler",
    "episode_end",
    "episode_ends",
    "last_step_flags",
]


class EpisodeEnd(Enum):
    """How an episode ended: the one notion every R² bookkeeping layer reads.

    Note:
        - ``SUCCESS``: terminated with the success signal on. The only end that gets the bonus;
          ζ records a success.
        - ``FAILURE``: terminated without success. No bonus; ζ records a failure.
        - ``TRUNCATED``: cut by a time limit (truncated, not terminated). **Never a success**, even
          when the success signal is on at that step (``terminate_on_success=False`` and a success
          on the last step): the learner bootstraps through it, so it is no terminal success. No
          bonus; ζ records a failure.
        - ``ABANDONED``: the learner reset the env mid-episode (a second ``learn()`` that resets,
          a resume from a mid-episode checkpoint). No bonus, no return-to-go past it, and ζ does not
          record it; in a replay buffer its last stored row reads as a time-limit cut (SB3's
          ``dones=1, timeouts=1``), so 1-step and n-step targets bootstrap there and stop.

        :func:`episode_end` classifies a step; :class:`EpisodeRelabeler`,
        :class:`r2wrap.RewardRelabelWrapper`, :class:`r2wrap.sb3.R2Callback`, the R² and return
        replay buffers and :func:`r2wrap.testing.assert_relabelled` all read it, and
        :func:`episode_ends` applies it to the last step of each episode of a dataset.

    Example:
        >>> [(e.name, e.success, e.recorded, e.bootstrap) for e in EpisodeEnd][2:]
        [('TRUNCATED', False, True, True), ('ABANDONED', False, False, True)]
    """

    SUCCESS = "success"
    FAILURE = "failure"
    TRUNCATED = "truncated"
    ABANDONED = "abandoned"

    @property
    def success(self) -> bool:
        """Whether the episode gets the R² bonus and counts as a success in ζ."""
        return self is EpisodeEnd.SUCCESS

    @property
    def recorded(self) -> bool:
        """Whether ζ records the outcome (every real end; not an abandoned episode)."""
        return self is not EpisodeEnd.ABANDONED

    @property
    def bootstrap(self) -> bool:
        """Whether a TD target bootstraps at the last step (a time-limit cut or an abandonment)."""
        return self in (EpisodeEnd.TRUNCATED, EpisodeEnd.ABANDONED)


def episode_end(terminated: bool, truncated: bool, success: bool) -> EpisodeEnd | None:
    """How a step ends its episode, or None when the episode goes on.

    Termination wins over truncation (Gymnasium allows both flags on one step); a truncation is
    never a success.

    Example:
        >>> episode_end(True, False, True), episode_end(True, True, True), episode_end(False, True, True)
        (<EpisodeEnd.SUCCESS: 'success'>, <EpisodeEnd.SUCCESS: 'success'>, <EpisodeEnd.TRUNCATED: 'truncated'>)
        >>> episode_end(True, False, False), episode_end(False, False, True) is None
        (<EpisodeEnd.FAILURE: 'failure'>, True)
    """
    if terminated:
        return EpisodeEnd.SUCCESS if success else EpisodeEnd.FAILURE
    if truncated:
        return EpisodeEnd.TRUNCATED
    return None


def episode_ends(
    lengths: ArrayLike, terminated: ArrayLike, truncated: ArrayLike, success: ArrayLike
) -> list[EpisodeEnd]:
    """How each episode of a dataset ended: :func:`episode_end` of its last step.

    Note:
        The one reader of a recorded episode's end: :func:`r2wrap.datasets.to_transitions`,
        :func:`r2wrap.sb3.add_demonstrations` and :func:`r2wrap.torchrl.add_demonstrations` all
        call it, so a demonstration gets the bonus exactly where an online episode would. The
        arrays are flat, the episodes laid end to end (``lengths`` of them); only each episode's
        last step is read. A time-limit cut is never a success, whatever its success flag says. A
        last step with neither flag is an episode the recorder stopped mid-way:
        ``EpisodeEnd.ABANDONED`` (no bonus; its last row is a cut to bootstrap through, never joined
        to the next episode).

    Example:
        >>> [e.name for e in episode_ends([2, 1, 1], [0, 1, 0, 0], [0, 0, 1, 0], [1, 1, 1, 1])]
        ['SUCCESS', 'TRUNCATED', 'ABANDONED']

    Args:
        lengths: each episode's number of steps (≥ 1).
        terminated, truncated: each step's flags.
        success: each step's success signal.

    Raises:
        InvalidParameterError: a length < 1, or flags that are not one per step.
    """
    lens = np.asarray(lengths, dtype=np.int64).reshape(-1)
    if lens.size and lens.min() < 1:
        raise InvalidParameterError(f"`lengths` should all be >= 1. Received {lens.tolist()}")
    n = int(lens.sum())
    flags = {name: np.asarray(v, dtype=bool).reshape(-1) for name, v in
             (("terminated", terminated), ("truncated", truncated), ("success", success))}  # fmt: skip
    for name, arr in flags.items():
        if arr.size != n:
            raise InvalidParameterError(f"`{name}` should have one entry per step ({n}). Received {arr.size}")
    last = np.cumsum(lens) - 1
    te, tr, su = (flags[k][last].tolist() for k in ("terminated", "truncated", "success"))
    return [episode_end(t, c, s) or EpisodeEnd.ABANDONED for t, c, s in zip(te, tr, su, strict=True)]


def last_step_flags(
    lengths: ArrayLike, ends: list[EpisodeEnd], terminated: ArrayLike, truncated: ArrayLike
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Per step, (terminal, cut) as a replay buffer writes them, each episode's last step from its end.

    Note:
        ``terminal``: the step ends its episode with no bootstrap (a success or a failure); ``cut``:
        it ends it with a bootstrap (a time-limit cut, an abandoned episode), SB3's ``timeouts`` and
        TorchRL's ``truncated``. A step before an episode's last keeps its own flags (termination
        winning).

    Example:
        >>> ends = episode_ends([2, 1], [0, 0, 0], [0, 1, 0], [0, 0, 1])
        >>> [a.astype(int).tolist() for a in last_step_flags([2, 1], ends, [0, 0, 0], [0, 1, 0])]
        [[0, 0, 0], [0, 1, 1]]
    """
    lens = np.asarray(lengths, dtype=np.int64).reshape(-1)
    last = np.cumsum(lens) - 1
    terminal = np.asarray(terminated, dtype=bool).reshape(-1).copy()
    cut = np.asarray(truncated, dtype=bool).reshape(-1) & ~terminal
    terminal[last] = [e in (EpisodeEnd.SUCCESS, EpisodeEnd.FAILURE) for e in ends]
    cut[last] = [e.bootstrap for e in ends]
    return terminal, cut


@dataclass
class Episode:
    """A finished episode, relabelled.

    Attributes:
        env_index: which sub-env it came from.
        raw_rewards: the rewards as the env gave them.
        rewards: the R²-relabelled rewards.
        success: whether it ended in success (``end`` is ``EpisodeEnd.SUCCESS``).
        truncated: whether its last step is a cut to bootstrap through (time limit or abandoned):
            write it to a buffer as a truncation.
        bonus: the bonus written (b·(1−ζ)·decay at the time it ended; 0 when it did not succeed).
        success_rate: ζ just before this episode was recorded.
        fields: every other per-step array that was pushed (obs, actions, ...), stacked.
        end: how it ended (:class:`EpisodeEnd`).
    """

    env_index: int
    raw_rewards: NDArray[np.float64]
    rewards: NDArray[np.float64]
    success: bool
    truncated: bool
    bonus: float
    success_rate: float
    fields: dict[str, NDArray[Any]] = field(default_factory=dict)
    end: EpisodeEnd | None = None

    def __post_init__(self) -> None:
        if self.end is None:
            self.end = (
                EpisodeEnd.SUCCESS if self.success else (EpisodeEnd.TRUNCATED if self.truncated else EpisodeEnd.FAILURE)
            )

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
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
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
        self.n_envs = check_int("n_envs", n_envs)
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)
        self.schedule = _make_schedule(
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

    def _close(self, env_index: int, end: EpisodeEnd, bonus: float, rate: float) -> Episode:
        raw = np.asarray(self._rewards[env_index], dtype=np.float64)
        steps = self._steps[env_index]
        stacked = {k: np.stack([np.asarray(s[k]) for s in steps]) for k in steps[0]} if steps[0] else {}
        written = bonus if end.success else 0.0
        rewards = relabel_rewards(raw, end.success, self.horizon, written, mode=self.mode).astype(np.float64)
        self._steps[env_index], self._rewards[env_index] = [], []
        return Episode(env_index, raw, rewards, end.success, end.bootstrap, written, rate, stacked, end)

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
        """Push one transition of one env; return its episode, relabelled, if this step ended it.

        A step that is truncated and not terminated ends the episode as ``EpisodeEnd.TRUNCATED``:
        never a success, whatever ``success`` says (:func:`episode_end`).
        """
        self._check_index(env_index)
        self._append(env_index, reward, fields)
        end = episode_end(bool(terminated), bool(truncated), bool(success))
        if end is None:
            return None
        episode = self._close(env_index, end, self.schedule.value, self.schedule.success_rate)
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
            end = episode_end(bool(te[i]), bool(tr[i]), bool(su[i]))
            if end is not None:
                ended.append(self._close(i, end, bonus, rate))
        for ep in ended:
            self.schedule.record(ep.success)
        self._finished.extend(ended)
        return ended

    def abandon(self, env_index: int | None = None) -> list[Episode]:
        """End the running episode of ``env_index`` (every env: None) as ``EpisodeEnd.ABANDONED``.

        Call it when your loop resets an env mid-episode. The episodes come back (and from
        :meth:`pop`) with their raw rewards, no bonus and ``truncated=True``: write their last
        step as a cut. ζ does not record them. Envs with no running step are skipped.

        Example:
            >>> rl = EpisodeRelabeler(1, horizon=2, bonus=1.0)
            >>> _ = rl.push(0, reward=0.0, terminated=False, truncated=False, success=False)
            >>> [(ep.end.name, ep.length, ep.truncated) for ep in rl.abandon()], rl.schedule.episodes
            ([('ABANDONED', 1, True)], 0)
        """
        if env_index is not None:
            self._check_index(env_index)
        indices = range(self.n_envs) if env_index is None else [env_index]
        out = [
            self._close(i, EpisodeEnd.ABANDONED, 0.0, self.schedule.success_rate) for i in indices if self._rewards[i]
        ]
        self._finished.extend(out)
        return out

    def pop(self) -> list[Episode]:
        """Return the episodes finished since the last call, oldest first, and forget them."""
        out, self._finished = self._finished, []
        return out

    def running_length(self, env_index: int) -> int:
        """How many steps the running episode of ``env_index`` holds."""
        self._check_index(env_index)
        return len(self._rewards[env_index])


def __getattr__(name: str) -> Any:
    # make_schedule moved to r2wrap.schedule; the old path hands it on, with a warning, for one release.
    if name == "make_schedule":
        warnings.warn(
            "r2wrap.episodes.make_schedule moved to r2wrap.schedule.make_schedule; "
            "the old import path will be removed in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        return _make_schedule
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
