"""The no-delay bound R·(1 − γ): with it, finishing sooner is never worth less; above it, delay pays."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from r2wrap.bound import max_bonus, no_delay_bonus
from r2wrap.errors import InvalidParameterError
from r2wrap.relabel import relabel_rewards


def _episode_value(n: int, bonus: float, horizon: int, gamma: float, success_reward: float = 100.0) -> float:
    """Discounted return of an episode that succeeds on its n-th transition, labelled by R² itself."""
    rewards = np.zeros(n)
    rewards[-1] = success_reward
    labelled = relabel_rewards(rewards, True, horizon=horizon, bonus=bonus)
    return float(sum(gamma**t * r for t, r in enumerate(labelled)))


@pytest.mark.parametrize("gamma", [0.9, 0.95, 0.99])
@pytest.mark.parametrize("horizon", [1, 3, 5, 10])
def test_at_the_no_delay_bound_a_later_success_is_never_worth_more(gamma: float, horizon: int) -> None:
    b = no_delay_bonus(100.0, gamma)
    values = [_episode_value(n, b, horizon, gamma) for n in range(1, horizon + 8)]
    assert all(later <= sooner + 1e-9 for sooner, later in itertools.pairwise(values))


@pytest.mark.parametrize("gamma", [0.9, 0.95, 0.99])
@pytest.mark.parametrize("horizon", [2, 5, 10, 30])
def test_above_it_delay_pays_and_eq1_allows_more_when_gamma_to_the_L_exceeds_half(gamma: float, horizon: int) -> None:
    b = no_delay_bonus(100.0, gamma) * 1.01
    assert _episode_value(2, b, horizon, gamma) > _episode_value(1, b, horizon, gamma)
    eq1 = max_bonus(100.0, horizon, gamma)
    # Eq. (1)'s bound is above the no-delay bound exactly when γ^L > 1/2; then, at eq. (1)'s bound,
    # a state one step from success is worth more if the agent takes L + 1 steps.
    assert (eq1 > no_delay_bonus(100.0, gamma)) == (gamma**horizon > 0.5)
    if gamma**horizon > 0.5:
        assert _episode_value(horizon + 1, eq1, horizon, gamma) > _episode_value(1, eq1, horizon, gamma)


def test_the_paper_setting_one_step_from_success_is_worth_155_if_the_agent_dawdles() -> None:
    b = max_bonus(100.0, 5, 0.95)
    assert _episode_value(1, b, 5, 0.95) == pytest.approx(100.0)
    assert _episode_value(6, b, 5, 0.95) == pytest.approx(2 * 100 * 0.95**5)  # 154.8


@pytest.mark.parametrize("bad", [0.0, 1.5, None])
def test_bad_gamma_is_refused(bad: object) -> None:
    with pytest.raises(InvalidParameterError, match="gamma"):
        no_delay_bonus(100.0, bad)  # type: ignore[arg-type]
