"""The fixed-goal form of a Meta-World task: ``num_goals=1, goal_seed=G`` shares one goal across seeds."""

from __future__ import annotations

import numpy as np
import pytest

from r2wrap.errors import InvalidParameterError

pytest.importorskip("metaworld")

from r2wrap.tasks.metaworld.env import MetaWorldTask


def _goal(env: MetaWorldTask, seed: int | None = None) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    return obs[-3:]


def test_goal_seed_gives_one_goal_whatever_the_reset_seed() -> None:
    train, evaluation = (
        MetaWorldTask("reach-v3", num_goals=1, goal_seed=3),
        MetaWorldTask("reach-v3", num_goals=1, goal_seed=3),
    )
    first = _goal(train, seed=0)
    assert all(np.array_equal(_goal(train), first) for _ in range(3))  # every episode
    assert np.array_equal(_goal(evaluation, seed=1_000_000), first)  # another seed, the same goal
    assert not np.array_equal(_goal(MetaWorldTask("reach-v3", num_goals=1, goal_seed=4), seed=0), first)


def test_without_goal_seed_the_reset_seed_picks_the_goals() -> None:
    a, b = MetaWorldTask("reach-v3", num_goals=1), MetaWorldTask("reach-v3", num_goals=1)
    assert not np.array_equal(_goal(a, seed=0), _goal(b, seed=5))
    assert np.array_equal(_goal(a, seed=0), _goal(b, seed=0))


def test_fixed_goal_keeps_the_hand_start_random_stream_independent() -> None:
    env = MetaWorldTask("reach-v3", num_goals=2, goal_seed=0)
    goals = {tuple(_goal(env, seed=s)) for s in range(12)}
    assert len(goals) == 2  # two goals drawn once, the reset seed only picks among them


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"goal_seed": 0}, "needs `num_goals`"),
        ({"num_goals": 1, "goal_seed": -1}, "`goal_seed` should be None or an integer >= 0. Received -1"),
        ({"num_goals": 1, "goal_seed": True}, "Received True"),
        ({"num_goals": 1, "goal_seed": 1.5}, "Received 1.5"),
    ],
)
def test_bad_goal_seed_is_refused(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        MetaWorldTask("reach-v3", **kwargs)
