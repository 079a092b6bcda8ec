"""The R² bonus schedule: b·(1−ζ), times a linear decay once ζ stops improving (pure numpy)."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping
from typing import Any

from r2wrap._validate import check_int, check_interval
from r2wrap.bound import check_bonus, default_bonus, validate_bonus, validate_gamma
from r2wrap.errors import InvalidParameterError

__all__ = ["BonusSchedule", "make_schedule"]


class BonusSchedule:
    """The bonus R² writes at the current point of training.

    ``value = bonus · (1 − ζ) · decay_factor`` where ζ is the success rate over the last ``window``
    episodes and ``decay_factor`` falls linearly from 1 to 0 over ``decay_episodes`` episodes once ζ
    has not improved for ``patience`` episodes.

    Note:
        **ζ before ``window`` episodes.** ζ always divides by ``window``: the episodes not played
        yet count as failures (the paper's ζ is the success rate of the last 100 episodes). One early
        success therefore gives ζ = 1/``window`` and a bonus of b·(1 − 1/``window``), not ζ = 1 and
        a bonus of 0, which would also rewrite every stored bonus (demonstrations included) to 0
        in :class:`r2wrap.sb3.R2ReplayBuffer`. ``studies/zeta-window/`` shows the difference
        on drawer-close, where random exploration succeeds early.
        The plateau count starts only once ``window`` episodes have been recorded and some success
        has been seen: an agent that has never succeeded keeps its full bonus. Once the decay has
        started it runs to 0 (the paper: the final phase of training is the true sparse problem).
        ``adaptive=False`` drops the (1 − ζ) factor, ``decay=False`` the decay. The state (recent
        outcomes, best ζ, counters) saves with :meth:`state_dict` and restores with
        :meth:`load_state_dict`, so a resumed run continues exactly where it stopped.

    Example:
        >>> s = BonusSchedule(10.0, window=4, patience=2, decay_episodes=2)
        >>> s.value
        10.0
        >>> s.record_many([True, False, True, False])
        >>> s.success_rate, s.value
        (0.5, 5.0)
        >>> s.record_many([True, False])   # zeta stays at .5 for 2 episodes: the decay starts
        >>> s.decay_factor, s.value
        (1.0, 5.0)
        >>> s.record(True); s.decay_factor
        0.5
        >>> s.record(True); s.value
        0.0

    Args:
        bonus: b, the bonus before scaling (≥ 0).
        window: how many recent episodes ζ counts (the paper: 100).
        adaptive: scale by (1 − ζ).
        decay: decay to 0 once ζ stops improving.
        patience: episodes without improvement of ζ before the decay starts.
        decay_episodes: episodes over which the decay falls from 1 to 0.
        min_improvement: how much ζ must rise above its best to count as an improvement.
        success_reward, horizon, gamma: when R and L are given, b is checked against eq. (1) (``horizon``
            is L, the number of steps before a success that get the bonus, not the episode length).
        allow_above_bound: warn instead of raising when b is above the bound.

    Raises:
        InvalidParameterError: a negative bonus, a window, patience or decay length < 1.
        BonusAboveBoundError: b above eq. (1) for the given R, L, γ.
    """

    def __init__(
        self,
        bonus: float,
        *,
        window: int = 100,
        adaptive: bool = True,
        decay: bool = True,
        patience: int = 100,
        decay_episodes: int = 100,
        min_improvement: float = 0.0,
        success_reward: float | None = None,
        horizon: int | None = None,
        gamma: float | None = None,
        allow_above_bound: bool = False,
    ) -> None:
        validate_gamma(gamma)
        if success_reward is not None and horizon is not None:
            self.bonus = check_bonus(bonus, success_reward, horizon, gamma, allow_above_bound=allow_above_bound)
        else:
            self.bonus = validate_bonus(bonus)
        self.window = check_int("window", window)
        self.patience = check_int("patience", patience)
        self.decay_episodes = check_int("decay_episodes", decay_episodes)
        self.min_improvement = check_interval("min_improvement", min_improvement, 0, 1, closed="[)")
        self.adaptive = bool(adaptive)
        self.decay = bool(decay)
        self._recent: deque[bool] = deque(maxlen=self.window)
        self._successes_in_window = 0
        self.episodes = 0
        self.best_rate = 0.0
        self.since_improvement = 0
        self.decay_start: int | None = None

    @property
    def success_rate(self) -> float:
        """ζ: successes among the last ``window`` episodes, over ``window`` (unplayed ones count as failures)."""
        return self._successes_in_window / self.window

    @property
    def decay_factor(self) -> float:
        """1 until the decay starts, then falling linearly to 0 over ``decay_episodes`` episodes."""
        if self.decay_start is None:
            return 1.0
        return max(0.0, 1.0 - (self.episodes - self.decay_start) / self.decay_episodes)

    @property
    def value(self) -> float:
        """The bonus to write now."""
        scale = (1.0 - self.success_rate) if self.adaptive else 1.0
        return self.bonus * scale * self.decay_factor

    def record(self, success: bool) -> None:
        """Record the outcome of one finished episode."""
        if len(self._recent) == self.window:
            self._successes_in_window -= int(self._recent[0])
        self._recent.append(bool(success))
        self._successes_in_window += int(bool(success))
        self.episodes += 1
        # zeta is "the success rate of the last `window` episodes": judge plateaus only once it is.
        if not self.decay or self.decay_start is not None or len(self._recent) < self.window:
            return
        rate = self.success_rate
        if rate > self.best_rate + self.min_improvement:
            self.best_rate, self.since_improvement = rate, 0
        elif self.best_rate > 0:
            self.since_improvement += 1
            if self.since_improvement >= self.patience:
                self.decay_start = self.episodes

    def record_many(self, successes: Iterable[bool]) -> None:
        """Record several finished episodes in order."""
        for s in successes:
            self.record(bool(s))

    def state_dict(self) -> dict[str, Any]:
        """The full state as plain Python values (JSON-serializable)."""
        return {
            "bonus": self.bonus,
            "window": self.window,
            "adaptive": self.adaptive,
            "decay": self.decay,
            "patience": self.patience,
            "decay_episodes": self.decay_episodes,
            "min_improvement": self.min_improvement,
            "recent": [bool(x) for x in self._recent],
            "episodes": self.episodes,
            "best_rate": self.best_rate,
            "since_improvement": self.since_improvement,
            "decay_start": self.decay_start,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`."""
        try:
            self.bonus = validate_bonus(state["bonus"])
            self.window = check_int("window", state["window"])
            self.adaptive, self.decay = bool(state["adaptive"]), bool(state["decay"])
            self.patience = check_int("patience", state["patience"])
            self.decay_episodes = check_int("decay_episodes", state["decay_episodes"])
            self.min_improvement = float(state["min_improvement"])
            self._recent = deque((bool(x) for x in state["recent"]), maxlen=self.window)
            self._successes_in_window = sum(self._recent)
            self.episodes = int(state["episodes"])
            self.best_rate = float(state["best_rate"])
            self.since_improvement = int(state["since_improvement"])
            start = state["decay_start"]
            self.decay_start = None if start is None else int(start)
        except KeyError as exc:
            raise InvalidParameterError(f"schedule state is missing the key {exc.args[0]!r}") from None

    @classmethod
    def from_state_dict(cls, state: Mapping[str, Any]) -> BonusSchedule:
        """Build a schedule from a saved state."""
        try:
            sched = cls(float(state["bonus"]))
        except KeyError:
            raise InvalidParameterError("schedule state is missing the key 'bonus'") from None
        sched.load_state_dict(state)
        return sched

    def __repr__(self) -> str:
        return (
            f"BonusSchedule(bonus={self.bonus}, value={self.value:.4g}, success_rate={self.success_rate:.3f}, "
            f"episodes={self.episodes}, decay_factor={self.decay_factor:.3f})"
        )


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

    Args:
        schedule: a learner's schedule, returned as is (then no bonus or options may be given).
        bonus: b, or None for the bound of eq. (1) (:func:`r2wrap.bound.default_bonus`).
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        success_reward: R (> 0).
        gamma: the learner's discount in (0, 1], or None for the undiscounted bound.
        owner: who asks, named in the warning of an undiscounted default.
        schedule_kwargs: :class:`BonusSchedule`'s other options (``window``, ``patience``, ...).

    Raises:
        InvalidParameterError: a schedule together with a bonus or options, or a bad R, L, b or γ.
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
