"""RewardRelabelWrapper's env.spec: a rebuild keeps the success signal, or is refused by name; allow_above_bound."""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import BonusAboveBoundError, BonusSchedule, InvalidParameterError, RewardRelabelWrapper
from r2wrap.testing.envs import TaggedEnv

ENV_ID = "r2wrap-test/TaggedSpec-v0"


def succeeds_on_step_3(obs: Any, reward: Any, terminated: bool, truncated: bool, info: dict[str, Any]) -> bool:
    """A success signal other than the env's own (whose info["success"] is on at step 1)."""
    return bool(obs[2] == 3)


@pytest.fixture
def env_id() -> Iterator[str]:
    # info["success"] on at step 1; three steps an episode
    gym.register(ENV_ID, entry_point="r2wrap.testing.envs:TaggedEnv", kwargs={"success_at": 1, "max_episode_steps": 3})
    try:
        yield ENV_ID
    finally:
        gym.registry.pop(ENV_ID)


def _rewards(env: gym.Env[Any, Any]) -> list[float]:
    env.reset(seed=0)
    return [float(env.step(np.zeros(1, dtype=np.float32))[1]) for _ in range(3)]


def _rebuilds(spec: Any) -> dict[str, Callable[[], gym.Env[Any, Any]]]:
    return {
        "gym.make(spec)": lambda: gym.make(spec),
        "pickled": lambda: gym.make(pickle.loads(pickle.dumps(spec))),
        "to_json": lambda: gym.make(gym.envs.registration.EnvSpec.from_json(spec.to_json())),
    }


def test_rebuilt_env_keeps_an_importable_success_fn(env_id: str) -> None:
    env = RewardRelabelWrapper(gym.make(env_id), terminate_on_success=False, success_fn=succeeds_on_step_3, bonus=1.0)
    assert _rewards(env) == [0.0, 0.0, 100.0]
    for how, rebuild in _rebuilds(env.spec).items():
        rebuilt = rebuild()
        assert rebuilt.success_fn is succeeds_on_step_3, how
        assert _rewards(rebuilt) == [0.0, 0.0, 100.0], how  # not info["success"]'s [100, 0, 0]


def test_success_fn_given_by_import_path() -> None:
    env = RewardRelabelWrapper(
        TaggedEnv(success_at=1, max_episode_steps=3),
        terminate_on_success=False,
        success_fn=f"{succeeds_on_step_3.__module__}:succeeds_on_step_3",
        bonus=1.0,
    )
    assert env.success_fn is succeeds_on_step_3 and _rewards(env) == [0.0, 0.0, 100.0]
    with pytest.raises(InvalidParameterError, match=r"`success_fn` 'r2wrap:no_such_fn' does not import"):
        RewardRelabelWrapper(TaggedEnv(), success_fn="r2wrap:no_such_fn")
    with pytest.raises(InvalidParameterError, match=r"import path 'module:function'. Received 'nocolon'"):
        RewardRelabelWrapper(TaggedEnv(), success_fn="nocolon")


def test_rebuild_of_a_lambda_success_fn_is_refused_by_name(env_id: str) -> None:
    env = RewardRelabelWrapper(
        gym.make(env_id), terminate_on_success=False, success_fn=lambda o, r, te, tr, i: o[2] == 3, bonus=1.0
    )
    assert _rewards(env) == [0.0, 0.0, 100.0]
    spec = env.spec
    for how, rebuild in _rebuilds(spec).items():  # the spec still pickles and serialises
        with pytest.raises(InvalidParameterError, match=r"`success_fn` was not recorded.*another success signal"):
            rebuild()
        assert how


def test_rebuild_of_an_env_reading_a_learners_schedule_is_refused_by_name(env_id: str) -> None:
    env = RewardRelabelWrapper(gym.make(env_id), schedule=BonusSchedule(5.0))
    for how, rebuild in _rebuilds(env.spec).items():
        with pytest.raises(InvalidParameterError, match=r"`schedule` was not recorded.*schedule=<the learner's"):
            rebuild()
        assert how


def test_rebuild_keeps_the_private_schedule_settings(env_id: str) -> None:
    env = RewardRelabelWrapper(gym.make(env_id), success_reward=50.0, horizon=3, bonus=2.0, gamma=0.9)
    for how, rebuild in _rebuilds(env.spec).items():
        rebuilt = rebuild()
        assert rebuilt.owns_schedule and rebuilt.schedule.bonus == 2.0 and rebuilt.gamma == 0.9, how


def test_allow_above_bound_is_accepted_and_warns() -> None:
    with pytest.raises(BonusAboveBoundError, match="pass allow_above_bound=True"):
        RewardRelabelWrapper(TaggedEnv(), bonus=30.0, gamma=0.95)
    with pytest.warns(UserWarning, match=r"above the bound of eq. \(1\).*allow_above_bound=True"):
        env = RewardRelabelWrapper(TaggedEnv(), bonus=30.0, gamma=0.95, allow_above_bound=True)
    assert env.schedule.bonus == 30.0 and env.schedule.value == 30.0


def test_allow_above_bound_is_recorded_in_the_spec(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        env = RewardRelabelWrapper(gym.make(env_id), bonus=30.0, gamma=0.95, allow_above_bound=True)
        rebuilt = gym.make(env.spec)
    assert rebuilt.schedule.bonus == 30.0


def test_allow_above_bound_bad_value_or_beside_a_schedule_is_refused() -> None:
    with pytest.raises(InvalidParameterError, match=r"`allow_above_bound` should be True or False. Received 'yes'"):
        RewardRelabelWrapper(TaggedEnv(), allow_above_bound="yes")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match=r"either `schedule` or `bonus`/schedule options"):
        RewardRelabelWrapper(TaggedEnv(), schedule=BonusSchedule(5.0), allow_above_bound=True)


def test_spec_of_an_env_without_the_new_arguments_is_unchanged(env_id: str) -> None:
    # a shipped dataset's env_spec was written without them; a rebuild compares equal to it
    env = RewardRelabelWrapper(gym.make(env_id), bonus=1.0)
    assert set(env.spec.additional_wrappers[-1].kwargs) == {
        "success_reward",
        "terminate_on_success",
        "success_key",
        "keep_env_reward",
        "horizon",
        "bonus",
        "gamma",
        "mode",
    }
