"""The bound of eq. (1)."""

from __future__ import annotations

import pytest

import r2wrap
from r2wrap import BonusAboveBoundError, InvalidParameterError


def test_paper_value() -> None:
    assert r2wrap.max_bonus(100.0, 5, 0.95) == pytest.approx(17.1025, abs=1e-4)
    assert round(r2wrap.max_bonus(100.0, 5, 0.95), 2) == 17.10


def test_undiscounted_and_gamma_one_agree() -> None:
    assert r2wrap.max_bonus(100.0, 4) == 25.0
    assert r2wrap.max_bonus(100.0, 4, 1.0) == pytest.approx(25.0)


@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
@pytest.mark.parametrize("horizon", [1, 3, 10])
def test_bound_is_tight(gamma: float, horizon: int) -> None:
    b = r2wrap.max_bonus(10.0, horizon, gamma)
    assert b * sum(gamma**i for i in range(horizon)) == pytest.approx(10.0 * gamma**horizon)


def test_authors_value_passes_and_above_raises_naming_bound() -> None:
    assert r2wrap.check_bonus(17.1, 100.0, 5, 0.95) == 17.1
    with pytest.raises(BonusAboveBoundError, match=r"17\.1025"):
        r2wrap.check_bonus(17.2, 100.0, 5, 0.95)


def test_opt_out_warns() -> None:
    with pytest.warns(UserWarning, match="above the bound"):
        assert r2wrap.check_bonus(30.0, 100.0, 5, 0.95, allow_above_bound=True) == 30.0


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.0, 5, 0.95), r"`success_reward` \(R\) should be a finite number > 0. Received 0.0"),
        ((-1.0, 5, None), r"Received -1.0"),
        ((100.0, 0, 0.95), r"`horizon` \(L\) should be an integer >= 1. Received 0"),
        ((100.0, 5, 0.0), r"`gamma` should be a number in \(0, 1\]. Received 0.0"),
        ((100.0, 5, 1.5), r"Received 1.5"),
    ],
)
def test_bad_inputs(args: tuple, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        r2wrap.max_bonus(*args)
