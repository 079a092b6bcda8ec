"""RewardRelabelWrapper semantics on the tagged test env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import r2wrap
from r2wrap import BonusSchedule, InvalidParameterError, MissingSuccessSignalError, RewardRelabelWrapper
from r2wrap.testing.envs import TaggedEnv


def run_episode(env: gym.Env) -> tuple[list[float], bool, bool, dict]:
    env.reset(seed=0)
    rewards = []
    while True:
        _, r, term, trunc, info = env.step(env.action_space.sample())
        rewards.append(float(r))
        if term or trunc:
            return rewards, term, trunc, info


def test_sparse_reward_and_terminate_on_success() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=10), horizon=2, bonus=5.0)
    rewards, term, trunc, info = run_episode(env)
    assert rewards == [0.0, 0.0, 0.0, 100.0] and term and not trunc
    report = info["r2"]
    assert report["success"] and report["length"] == 4 and report["bonus"] == 5.0
    np.testing.assert_array_equal(report["rewards"], [0, 5, 5, 100])
    assert info["env_reward"] == 1.0 and info["is_success"] is True


def test_without_terminate_on_success_episode_runs_on() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=2, max_episode_steps=4), terminate_on_success=False, bonus=1.0)
    rewards, term, trunc, info = run_episode(env)
    assert rewards == [0.0, 100.0, 0.0, 0.0] and trunc and not term
    assert info["r2"]["success"] is False  # the final step is not a success


def test_truncation_is_never_success() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=None, max_episode_steps=5), bonus=5.0, horizon=2)
    rewards, term, trunc, info = run_episode(env)
    assert rewards == [0.0] * 5 and trunc and not term
    assert info["r2"]["success"] is False and info["r2"]["bonus"] == 0.0
    np.testing.assert_array_equal(info["r2"]["rewards"], np.zeros(5))


def test_keep_env_reward_and_custom_success() -> None:
    env = RewardRelabelWrapper(
        TaggedEnv(success_at=3, success_key="done_ok"), keep_env_reward=True, success_key="done_ok", bonus=1.0
    )
    rewards, term, _, _ = run_episode(env)
    assert rewards == [0.0, 0.0, 1.0] and term
    env2 = RewardRelabelWrapper(
        TaggedEnv(success_key=None, max_episode_steps=9),
        success_fn=lambda obs, r, te, tr, info: obs[2] == 2,
        bonus=1.0,
    )
    rewards, term, _, _ = run_episode(env2)
    assert rewards == [0.0, 100.0] and term


def test_is_success_key_is_read() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=2, success_key="is_success"), bonus=1.0)
    assert run_episode(env)[0] == [0.0, 100.0]


def test_env_without_success_signal_errors_on_first_step() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_key=None), bonus=1.0)
    env.reset(seed=0)
    with pytest.raises(MissingSuccessSignalError, match=r"success_key=.*success_fn="):
        env.step(env.action_space.sample())


def test_private_schedule_counts_episodes() -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=[2, None], max_episode_steps=3), bonus=10.0)
    infos = [run_episode(env)[3]["r2"] for _ in range(4)]
    # zeta over the window of 100: the episodes not played yet count as failures
    assert [i["success_rate"] for i in infos] == pytest.approx([0.0, 0.01, 0.01, 0.02])
    assert [i["bonus"] for i in infos] == pytest.approx([10.0, 0.0, 9.9, 0.0])
    assert env.owns_schedule and env.schedule.episodes == 4


def test_shared_schedule_is_read_not_updated() -> None:
    shared = BonusSchedule(8.0)
    env = RewardRelabelWrapper(TaggedEnv(success_at=2), schedule=shared)
    info = run_episode(env)[3]
    assert info["r2"]["bonus"] == 8.0 and shared.episodes == 0 and not env.owns_schedule


def test_default_bonus_is_the_bound() -> None:
    env = RewardRelabelWrapper(TaggedEnv(), horizon=5, gamma=0.95)
    assert env.schedule.bonus == pytest.approx(r2wrap.max_bonus(100.0, 5, 0.95))


def test_spec_is_recreatable() -> None:
    gym.register("r2wrap-test/Tagged-v0", entry_point="r2wrap.testing.envs:TaggedEnv", max_episode_steps=10)
    try:
        env = RewardRelabelWrapper(gym.make("r2wrap-test/Tagged-v0"), success_reward=50.0, horizon=3, bonus=2.0)
        spec = env.spec
        assert spec is not None
        rebuilt = gym.make(gym.envs.registration.EnvSpec.from_json(spec.to_json()))
        assert isinstance(rebuilt, RewardRelabelWrapper)
        assert rebuilt.success_reward == 50.0 and rebuilt.horizon == 3
    finally:
        gym.registry.pop("r2wrap-test/Tagged-v0")


def test_inside_gymnasium_vector_env() -> None:
    shared = BonusSchedule(6.0, adaptive=False)
    envs = gym.vector.SyncVectorEnv(
        [lambda i=i: RewardRelabelWrapper(TaggedEnv(success_at=2 + i, env_id=i), schedule=shared) for i in range(2)]
    )
    envs.reset(seed=0)
    seen = {}
    for _ in range(3):
        info = envs.step(envs.action_space.sample())[4]
        if "r2" in info:
            for i in np.flatnonzero(info["_r2"]):
                seen[i] = info["r2"]["rewards"][i]
    np.testing.assert_array_equal(seen[0], [6, 100])
    np.testing.assert_array_equal(seen[1], [6, 6, 100])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"success_reward": 0.0}, r"`success_reward` \(R\) should be a finite number > 0. Received 0.0"),
        ({"horizon": 0}, r"`horizon` \(L\) should be an integer >= 1. Received 0"),
        ({"bonus": -2.0}, r"`bonus` \(b\) should be a finite number >= 0. Received -2.0"),
        ({"bonus": 30.0, "gamma": 0.95}, r"above the bound of eq. \(1\), 17.1025"),
        ({"gamma": 2.0}, r"`gamma` should be a number in \(0, 1\]. Received 2.0"),
        ({"mode": "x"}, r"`mode` should be one of"),
        ({"success_fn": 3}, r"`success_fn` should be callable or an import path 'module:function'. Received 3"),
    ],
)
def test_bad_inputs(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        RewardRelabelWrapper(TaggedEnv(), **kwargs)


class NaNRewardEnv(TaggedEnv):
    def step(self, action):
        obs, _, term, trunc, info = super().step(action)
        return obs, float("nan"), term, trunc, info


def test_non_finite_env_reward_is_an_error_with_keep_env_reward() -> None:
    env = RewardRelabelWrapper(NaNRewardEnv(), keep_env_reward=True, bonus=1.0)
    env.reset(seed=0)
    with pytest.raises(InvalidParameterError, match="non-finite reward nan at step 0"):
        env.step(env.action_space.sample())


def test_the_r2_report_survives_gymnasium_sync_vector_env() -> None:
    from r2wrap.testing import make_tagged_vec_env

    # Step 3 ends sub-env 0's 3-step episode and sub-env 1's 2-step one (after a 1-step episode).
    venv = make_tagged_vec_env(
        2, patterns=[3, [1, 2]], max_episode_steps=5, backend="gymnasium", autoreset_mode="SameStep", gamma=0.95
    )
    venv.reset(seed=0)
    for _ in range(3):
        *_, info = venv.step(venv.action_space.sample())
    report = info["final_info"]["r2"]
    assert report["length"].tolist() == [3, 2] and report["success"].all()
