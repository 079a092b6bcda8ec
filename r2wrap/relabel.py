"""Which transitions of an episode get the R² bonus, and the relabelled rewards (pure numpy)."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap.bound import validate_bonus, validate_horizon
from r2wrap.errors import InvalidParameterError

__all__ = ["MODES", "bonus_mask", "relabel_rewards", "steps_to_end", "validate_mode"]

Mode = Literal["add", "replace"]
MODES: tuple[str, ...] = ("add", "replace")


def validate_mode(mode: object) -> Mode:
    """Return ``mode`` if it is "add" or "replace", else raise :class:`InvalidParameterError`."""
    if mode not in MODES:
        raise InvalidParameterError(f"`mode` should be one of {MODES}. Received {mode!r}")
    return mode  # type: ignore[return-value]


def _lengths(lengths: ArrayLike) -> NDArray[np.int64]:
    arr = np.asarray(lengths)
    if arr.ndim > 1 or arr.size == 0 or not np.issubdtype(arr.dtype, np.integer) or (arr < 1).any():
        raise InvalidParameterError(f"`lengths` should be one or more integers >= 1. Received {lengths!r}")
    return np.atleast_1d(arr).astype(np.int64)


def steps_to_end(lengths: ArrayLike) -> NDArray[np.int64]:
    """Distance of every transition to the final transition of its episode (0 at the final one).

    Episodes are laid end to end: ``lengths=[3, 2]`` describes 5 transitions.

    Example:
        >>> steps_to_end([3, 2])
        array([2, 1, 0, 1, 0])
    """
    lens = _lengths(lengths)
    ends = np.cumsum(lens)  # one past the last index of each episode
    return np.repeat(ends - 1, lens) - np.arange(int(ends[-1]))


def bonus_mask(lengths: ArrayLike, success: ArrayLike, horizon: int) -> NDArray[np.bool_]:
    """True for the transitions that R² gives the bonus: the last L non-final steps of a success.

    Example:
        >>> bonus_mask([4, 3], [True, False], horizon=2).astype(int)
        array([0, 1, 1, 0, 0, 0, 0])
        >>> bonus_mask([2], True, horizon=5).astype(int)  # shorter than L+1: every non-final step
        array([1, 0])

    Args:
        lengths: the episodes' lengths, in order.
        success: whether each episode ended in success (or one flag for all).
        horizon: L, the number of steps before a success that get the bonus (not the episode length); ≥ 1.
    """
    lens = _lengths(lengths)
    succ = np.broadcast_to(np.asarray(success, dtype=bool), lens.shape)
    dist = steps_to_end(lens)
    n = validate_horizon(horizon)
    return np.repeat(succ, lens) & (dist >= 1) & (dist <= n)


def relabel_rewards(
    rewards: ArrayLike,
    success: ArrayLike,
    horizon: int,
    bonus: float,
    *,
    mode: Mode = "add",
    lengths: ArrayLike | None = None,
) -> NDArray[np.floating]:
    """Return a relabelled copy of an episode's rewards (or of several episodes laid end to end).

    Note:
        When ``success`` holds, the L (``horizon``) non-final transitions before the final success
        transition get the bonus; the final one keeps its reward. An episode shorter than L+1 gets
        it on every non-final step. Unsuccessful episodes come back unchanged. ``mode="add"`` adds b
        to the reward, ``mode="replace"`` writes b; under a sparse reward (0 before the success)
        both give the same result.

    Example:
        >>> relabel_rewards([0, 0, 0, 0, 100], True, horizon=3, bonus=10.0)
        array([  0.,  10.,  10.,  10., 100.])
        >>> relabel_rewards([0, 0, 0], False, horizon=3, bonus=10.0)
        array([0., 0., 0.])
        >>> relabel_rewards([0, 0, 100, 0, 0], [True, False], horizon=1, bonus=5.0, lengths=[3, 2])
        array([  0.,   5., 100.,   0.,   0.])

    Args:
        rewards: the rewards, one per transition (flat, episodes end to end when ``lengths`` is given).
        success: whether the episode (or each episode) ended in success.
        horizon: L, the number of steps before a success that get the bonus (not the episode length); ≥ 1.
        bonus: b ≥ 0.
        mode: "add" (r + b) or "replace" (b).
        lengths: the episodes' lengths when ``rewards`` holds several; they must sum to its size.

    Raises:
        InvalidParameterError: L < 1, b < 0, an unknown mode, NaN/inf rewards, or lengths that do
            not add up to the number of rewards.
    """
    r = np.asarray(rewards)
    if r.ndim != 1 or r.size == 0:
        raise InvalidParameterError(f"`rewards` should be a non-empty 1-d array. Received shape {r.shape}")
    if not np.issubdtype(r.dtype, np.floating):
        r = r.astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(r))
    if bad.size:
        raise InvalidParameterError(
            f"`rewards` should be finite; index {int(bad[0])} holds {r[bad[0]]} ({bad.size} non-finite in all)"
        )
    b = validate_bonus(bonus)
    m = validate_mode(mode)
    lens = _lengths([r.size] if lengths is None else lengths)
    if int(lens.sum()) != r.size:
        raise InvalidParameterError(
            f"`lengths` should sum to the number of rewards ({r.size}). Received a sum of {int(lens.sum())}"
        )
    succ = np.asarray(success, dtype=bool)
    if succ.size not in (1, lens.size):
        raise InvalidParameterError(f"`success` should hold one flag per episode ({lens.size}). Received {succ.size}")
    mask = bonus_mask(lens, succ.reshape(-1) if succ.size > 1 else succ.reshape(()), horizon)
    out = r.copy()
    if m == "add":
        out[mask] += b
    else:
        out[mask] = b
    return out
