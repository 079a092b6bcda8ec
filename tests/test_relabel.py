"""relabel_rewards, bonus_mask, steps_to_end: hand-computed arrays, properties, reference loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import r2wrap
from r2wrap import InvalidParameterError
from tests._reference import relabel_loop


def test_hand_computed_success() -> None:
    out = r2wrap.relabel_rewards(np.array([0, 0, 0, 0, 0, 0, 100.0]), True, horizon=5, bonus=17.1)
    np.testing.assert_allclose(out, [0, 17.1, 17.1, 17.1, 17.1, 17.1, 100])


def test_short_episode_gets_bonus_on_every_non_final_step() -> None:
    np.testing.assert_allclose(r2wrap.relabel_rewards([0, 0, 100.0], True, 5, 3.0), [3, 3, 100])
    np.testing.assert_allclose(r2wrap.relabel_rewards([100.0], True, 5, 3.0), [100])


def test_failed_episode_unchanged_and_input_not_modified() -> None:
    r = np.array([0.0, 1.0, 2.0])
    out = r2wrap.relabel_rewards(r, False, 2, 5.0)
    np.testing.assert_array_equal(out, r)
    out2 = r2wrap.relabel_rewards(r, True, 2, 5.0)
    np.testing.assert_array_equal(r, [0.0, 1.0, 2.0])  # copy, not in place
    np.testing.assert_array_equal(out2, [5.0, 6.0, 2.0])


def test_replace_vs_add() -> None:
    r = [1.0, 1.0, 1.0, 100.0]
    np.testing.assert_array_equal(r2wrap.relabel_rewards(r, True, 2, 5.0, mode="replace"), [1, 5, 5, 100])
    np.testing.assert_array_equal(r2wrap.relabel_rewards(r, True, 2, 5.0, mode="add"), [1, 6, 6, 100])


def test_batch_of_episodes() -> None:
    r = np.array([0, 0, 0, 100, 0, 0, 0, 100.0, 0])
    out = r2wrap.relabel_rewards(r, [True, False, True], 2, 1.0, lengths=[4, 3, 2])
    np.testing.assert_array_equal(out, [0, 1, 1, 100, 0, 0, 0, 101, 0])


def test_steps_to_end_and_mask() -> None:
    np.testing.assert_array_equal(r2wrap.steps_to_end([1, 3]), [0, 2, 1, 0])
    np.testing.assert_array_equal(r2wrap.bonus_mask([1, 3], [True, True], 1), [False, False, True, False])


episodes = st.lists(
    st.tuples(st.integers(1, 30), st.booleans()),
    min_size=1,
    max_size=8,
)


@settings(max_examples=150, deadline=None)
@given(eps=episodes, horizon=st.integers(1, 12), bonus=st.floats(0, 50), mode=st.sampled_from(["add", "replace"]))
def test_vectorized_matches_reference_loop(eps: list[tuple[int, bool]], horizon: int, bonus: float, mode: str) -> None:
    rng = np.random.default_rng(len(eps))
    lengths = [n for n, _ in eps]
    success = [s for _, s in eps]
    rewards = rng.integers(0, 3, sum(lengths)).astype(float)
    expected: list[float] = []
    start = 0
    for n, s in eps:
        expected += relabel_loop(list(rewards[start : start + n]), s, horizon, bonus, mode)
        start += n
    out = r2wrap.relabel_rewards(rewards, success, horizon, bonus, mode=mode, lengths=lengths)  # type: ignore[arg-type]
    np.testing.assert_allclose(out, expected)
    # property: total bonus of each successful episode is min(L, T-1)*b in add mode
    if mode == "add":
        start = 0
        for n, s in eps:
            added = out[start : start + n].sum() - rewards[start : start + n].sum()
            assert added == pytest.approx(min(horizon, n - 1) * bonus if s else 0.0, abs=1e-6)
            start += n


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"horizon": 0}, r"`horizon` \(L\) should be an integer >= 1. Received 0"),
        ({"horizon": 2.5}, r"Received 2.5"),
        ({"bonus": -1.0}, r"`bonus` \(b\) should be a finite number >= 0. Received -1.0"),
        ({"bonus": float("nan")}, r"Received nan"),
        ({"mode": "mul"}, r"`mode` should be one of \('add', 'replace'\). Received 'mul'"),
        ({"rewards": [0.0, float("inf")]}, r"index 1 holds inf"),
        ({"rewards": [0.0, float("nan"), 100]}, r"index 1 holds nan"),
        ({"lengths": [2, 2]}, r"should sum to the number of rewards \(3\)"),
        ({"lengths": [0, 3]}, r"`lengths` should be one or more integers >= 1"),
        ({"success": [True, False], "lengths": [3]}, r"one flag per episode \(1\). Received 2"),
    ],
)
def test_bad_inputs(kwargs: dict, match: str) -> None:
    args = {"rewards": [0.0, 0.0, 100.0], "success": True, "horizon": 2, "bonus": 1.0, **kwargs}
    rewards = args.pop("rewards")
    with pytest.raises(InvalidParameterError, match=match):
        r2wrap.relabel_rewards(rewards, **args)
