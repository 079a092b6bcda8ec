"""Flat transition arrays, the hand-off format between datasets, buffers and learners."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from r2wrap.errors import InvalidParameterError

__all__ = ["Transitions"]


@dataclass(frozen=True)
class Transitions:
    """Whole episodes as flat arrays, episodes laid end to end (N transitions in all).

    Attributes:
        observations: ``(N, *obs_shape)``.
        actions: ``(N, *action_shape)``.
        rewards: (N,) the rewards as labelled (R² labels when the producer applied them).
        next_observations: ``(N, *obs_shape)``.
        terminations: (N,) bool.
        truncations: (N,) bool.
        steps_to_end: (N,) int, distance to the final transition of the episode (0 there).
        success: (N,) bool, whether the episode the transition belongs to ended in success.
        is_demo: (N,) bool.
        raw_rewards: (N,) the rewards before any R² label, when ``rewards`` holds labels (None: the
            rewards are raw). Consumers that label again (``add_demonstrations``) start from these.
    """

    observations: NDArray[np.floating]
    actions: NDArray[np.floating]
    rewards: NDArray[np.floating]
    next_observations: NDArray[np.floating]
    terminations: NDArray[np.bool_]
    truncations: NDArray[np.bool_]
    steps_to_end: NDArray[np.int64]
    success: NDArray[np.bool_]
    is_demo: NDArray[np.bool_]
    raw_rewards: NDArray[np.floating] | None = None

    def __post_init__(self) -> None:
        n = len(self.rewards)
        for f in fields(self):
            arr = getattr(self, f.name)
            if arr is not None and len(arr) != n:
                raise InvalidParameterError(
                    f"`{f.name}` should have {n} entries like `rewards`. Received shape {np.shape(arr)}"
                )

    @property
    def unlabelled_rewards(self) -> NDArray[np.floating]:
        """The rewards without R² labels: ``raw_rewards`` when set, else ``rewards``."""
        return self.rewards if self.raw_rewards is None else self.raw_rewards

    def __len__(self) -> int:
        return len(self.rewards)

    @property
    def lengths(self) -> NDArray[np.int64]:
        """The episodes' lengths, in order.

        Example:
            >>> t = Transitions(*([np.zeros(5)] * 6), np.array([2, 1, 0, 1, 0]), *([np.ones(5, bool)] * 2))
            >>> t.lengths
            array([3, 2])
        """
        ends = np.flatnonzero(np.asarray(self.steps_to_end) == 0)
        return np.diff(np.concatenate([[-1], ends])).astype(np.int64)
