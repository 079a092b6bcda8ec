"""The bound of the paper's eq. (1): the largest bonus that keeps the optimal policy unchanged."""

from __future__ import annotations

import warnings

from r2wrap._validate import check_int, check_interval, check_number
from r2wrap.errors import BonusAboveBoundError, UndiscountedBoundWarning

__all__ = [
    "check_bonus",
    "default_bonus",
    "max_bonus",
    "no_delay_bonus",
    "validate_bonus",
    "validate_gamma",
    "validate_horizon",
    "validate_success_reward",
]

# A bonus written with a few decimals (the authors' 17.1) may sit a hair above the exact bound.
_REL_TOL = 1e-9


def validate_horizon(horizon: object) -> int:
    """Return ``horizon`` (L, the number of steps before a success that get the bonus) as an int ≥ 1.

    A float that is a whole number (``5.0``, as a YAML file may give) is taken too.
    """
    return check_int("horizon", horizon, symbol="L", whole_floats=True)


def validate_success_reward(success_reward: object) -> float:
    """Return ``success_reward`` (R) as a float, or raise if it is not a finite number > 0."""
    return check_number("success_reward", success_reward, strict=True, symbol="R")


def validate_gamma(gamma: object) -> float | None:
    """Return ``gamma`` as a float (None stays None), or raise if it is outside (0, 1]."""
    return None if gamma is None else check_interval("gamma", gamma, 0, 1, closed="(]")


def max_bonus(success_reward: float, horizon: int, gamma: float | None = None) -> float:
    """Return the largest bonus b that eq. (1) of the paper allows.

    Undiscounted (``gamma=None``): ``b·L ≤ R``. Discounted: ``b·Σ_{i<L} γ^i ≤ R·γ^L``.

    Example:
        >>> round(max_bonus(100.0, 5, 0.95), 2)
        17.1
        >>> max_bonus(100.0, 5)
        20.0
        >>> max_bonus(100.0, 0)
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `horizon` (L) should be an integer >= 1. Received 0

    Args:
        success_reward: R, the sparse reward of the success step (> 0).
        horizon: L, the number of steps before a success that get the bonus (not the episode length); ≥ 1.
        gamma: the learner's discount in (0, 1], or None for the undiscounted bound.

    Raises:
        InvalidParameterError: R ≤ 0, L < 1 or γ outside (0, 1].
    """
    r = validate_success_reward(success_reward)
    n = validate_horizon(horizon)
    g = validate_gamma(gamma)
    if g is None:
        return r / n
    return r * g**n / sum(g**i for i in range(n))


def no_delay_bonus(success_reward: float, gamma: float) -> float:
    """Return ``R·(1 − γ)``, the largest bonus under which finishing sooner is never worth less.

    Note:
        Eq. (1) protects an episode that starts at least L steps from success: its last L
        transitions get the bonus whatever path it takes. It does not protect a state k < L steps
        from success. An episode that succeeds after n ≤ L + 1 transitions is worth
        ``V(n) = b·(1 − γ^(n−1))/(1 − γ) + γ^(n−1)·R``. So ``V(n+1) − V(n) = γ^(n−1)·(b − R(1 − γ))``,
        and every step of delay *gains* value when ``b > R(1 − γ)``. At the eq. (1) bound
        (b = 17.1, R = 100, γ = 0.95, L = 5), a state one step from success is worth 100 if the
        agent finishes now and 155 if it takes six steps: the relabelled problem rewards dawdling
        near the goal. (STIR²'s policy on metaworld/reach-v3 does stall at the goal's edge when its
        success drops, but a run at b = R(1 − γ) dropped too: docs/results/table1.md, the STIR² dip.)
        With ``b ≤ R(1 − γ)``, V(n) never increases with n, for any L; the value does not depend
        on L. Eq. (1)'s bound is the larger of the two exactly when ``γ^L > 1/2`` (the paper's
        γ = 0.95, L = 5: γ^L = 0.77), so a bonus under both is ``min(max_bonus(R, L, γ), R·(1 − γ))``.

    Example:
        >>> round(no_delay_bonus(100.0, 0.95), 6)
        5.0
        >>> round(max_bonus(100.0, 5, 0.95) / no_delay_bonus(100.0, 0.95), 2)  # eq. (1) allows 3.4x more
        3.42

    Args:
        success_reward: R (> 0).
        gamma: the learner's discount in (0, 1]; at γ = 1 the bound is 0 (any bonus rewards delay).

    Raises:
        InvalidParameterError: R ≤ 0, or γ not in (0, 1].
    """
    r = validate_success_reward(success_reward)
    g = check_interval("gamma", gamma, 0, 1, closed="(]")
    return r * (1.0 - g)


def default_bonus(
    success_reward: float, horizon: int, gamma: float | None, *, owner: str, stacklevel: int = 3
) -> float:
    """The bonus used when none is given: :func:`max_bonus` for R, L and the learner's ``gamma``.

    Note:
        Without ``gamma`` the only bound known is the undiscounted one, R/L, which is above eq. (1)
        for every γ < 1: it is used, with an :class:`~r2wrap.errors.UndiscountedBoundWarning` naming
        ``owner`` (the piece that needed the default). ``gamma=1.0`` gives the same value on purpose,
        without the warning.

    Example:
        >>> round(default_bonus(100.0, 5, 0.95, owner="doc"), 2)
        17.1

    Args:
        success_reward: R.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        gamma: the learner's discount, or None when it is not known.
        owner: what is asking, for the warning ("RewardRelabelWrapper", "add_demonstrations", ...).
        stacklevel: passed to :func:`warnings.warn`.
    """
    if gamma is None:
        bound = max_bonus(success_reward, horizon)
        warnings.warn(
            f"{owner}: no `gamma` given, so the default bonus is the undiscounted bound R/L = {bound:.4g}, "
            f"above eq. (1) for every discounted learner ({max_bonus(success_reward, horizon, 0.99):.4g} at "
            f"gamma=0.99, {max_bonus(success_reward, horizon, 0.95):.4g} at 0.95). Pass the learner's `gamma` "
            "(gamma=1.0 asks for the undiscounted bound on purpose)",
            UndiscountedBoundWarning,
            stacklevel=stacklevel,
        )
        return bound
    return max_bonus(success_reward, horizon, gamma)


def check_bonus(
    bonus: float,
    success_reward: float,
    horizon: int,
    gamma: float | None = None,
    *,
    allow_above_bound: bool = False,
) -> float:
    """Validate a bonus against eq. (1); return it as a float.

    A bonus above the bound raises :class:`BonusAboveBoundError` naming the bound, unless
    ``allow_above_bound=True``, in which case it only warns.

    Example:
        >>> check_bonus(17.1, 100.0, 5, 0.95)
        17.1
        >>> check_bonus(18.0, 100.0, 5, 0.95)
        Traceback (most recent call last):
        ...
        r2wrap.errors.BonusAboveBoundError: `bonus` 18.0 is above the bound of eq. (1), 17.1025 for R=100.0, ...

    Args:
        bonus: b (≥ 0).
        success_reward: R (> 0).
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        gamma: the learner's discount in (0, 1], or None for the undiscounted bound.
        allow_above_bound: warn instead of raising when b is above the bound.

    Raises:
        InvalidParameterError: b < 0 or not finite, or R, L, γ invalid.
        BonusAboveBoundError: b above the bound and ``allow_above_bound`` is False.
    """
    b = validate_bonus(bonus)
    bound = max_bonus(success_reward, horizon, gamma)
    if b > bound * (1 + _REL_TOL):
        msg = (
            f"`bonus` {b} is above the bound of eq. (1), {bound:.4f} for R={float(success_reward)}, "
            f"L={horizon}, gamma={gamma}"
        )
        if not allow_above_bound:
            raise BonusAboveBoundError(msg + "; lower it or pass allow_above_bound=True")
        warnings.warn(msg + "; the optimal policy may change (allow_above_bound=True)", stacklevel=2)
    return b


def validate_bonus(bonus: object) -> float:
    """Return ``bonus`` (b) as a float, or raise if it is negative or not finite."""
    return check_number("bonus", bonus, symbol="b")
