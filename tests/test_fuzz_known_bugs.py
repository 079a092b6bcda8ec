"""Regression tests for bugs the fuzz and bad-input suites found (all fixed).

The shrunk examples come from tests/test_fuzz_sb3.py and tests/test_fuzz_bad_input.py: a
same-step stale bonus in R2ReplayBuffer, an episode across two learn() calls losing its bonus in
R2Callback, add_demonstrations not checking eq. (1) or R, numpy scalars refused, gamma unchecked
a Transitions relabelled by to_transitions labelled again by add_demonstrations (from
tests/test_fuzz_datasets.py), RewardRelabelWrapper's info["r2"] breaking gymnasium's SyncVectorEnv (from
tests/test_testing_relabelled.py). All fixed.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

from r2wrap import (
    BonusAboveBoundError,
    BonusSchedule,
    EpisodeRelabeler,
    InvalidParameterError,
    RewardRelabelWrapper,
)
from r2wrap.sb3 import R2Callback, R2ReplayBuffer, add_demonstrations
from r2wrap.testing import TaggedEnv, assert_relabelled, make_tagged_vec_env
from r2wrap.transitions import Transitions


def small_sac(venv, **kwargs):
    return SAC("MlpPolicy", venv, learning_starts=10**6, policy_kwargs={"net_arch": [4]}, seed=0, **kwargs)


def test_r2_replay_buffer_same_step_bonus_is_stale() -> None:
    # window 2. Step 3 leaves zeta = .5 (S, F). Step 4: env 0 fails (zeta 0, value 10), env 1's episode
    # succeeds and is marked with 10, then recorded (zeta .5, value 5 = the written value: no refresh).
    fns = [
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=None, max_episode_steps=1, env_id=0)),
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=2, max_episode_steps=5, env_id=1)),
    ]
    venv = DummyVecEnv(fns)
    kwargs = {"horizon": 1, "bonus": 10.0, "schedule_kwargs": {"window": 2, "decay": False}}
    model = small_sac(venv, buffer_size=200, replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=kwargs)
    model.learn(8)
    buf = model.replay_buffer
    assert buf.schedule.value == 5.0
    assert_relabelled(buf, env=venv, horizon=1, bonus=5.0)  # buffer[2, env 1] holds 10


def test_r2_callback_episode_across_two_learn_calls() -> None:
    venv = make_tagged_vec_env(1, success_at=7, max_episode_steps=10)
    model = small_sac(venv, buffer_size=100)
    callback = R2Callback(horizon=5, bonus=10.0, adaptive=False, decay=False)
    model.learn(5, callback=callback)
    model.learn(5, callback=callback, reset_num_timesteps=False)
    assert_relabelled(model.replay_buffer, env=venv, horizon=5, bonus=10.0)  # steps 1-4 of episode 0 lack b


def _demos() -> Transitions:
    ends = np.array([2, 1, 0])
    z = np.zeros((3, 2))
    return Transitions(z, np.zeros((3, 1)), np.array([0, 0, 100.0]), z, ends == 0, ends < 0, ends, ends >= 0, ends >= 0)


def _plain_buffer() -> ReplayBuffer:
    return ReplayBuffer(8, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)))


def test_add_demonstrations_refuses_bonus_above_bound() -> None:
    buf = _plain_buffer()
    with pytest.raises(BonusAboveBoundError, match="80.0"):
        add_demonstrations(buf, _demos(), horizon=2, bonus=80.0)
    assert buf.pos == 0


def test_add_demonstrations_refuses_zero_success_reward() -> None:
    buf = _plain_buffer()
    with pytest.raises(InvalidParameterError, match="Received 0.0"):
        add_demonstrations(buf, _demos(), horizon=2, success_reward=0.0)
    assert buf.pos == 0


def test_add_demonstrations_nan_message_names_the_value() -> None:
    t = _demos()
    bad = Transitions(t.observations, t.actions, np.array([0, np.nan, 100.0]), *list(vars(t).values())[3:])
    with pytest.raises(InvalidParameterError, match=r"`rewards`.*nan"):
        add_demonstrations(_plain_buffer(), bad, horizon=2, bonus=1.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda: EpisodeRelabeler(1, horizon=np.int64(5)),
        lambda: EpisodeRelabeler(1, bonus=np.float32(1.0)),
        lambda: EpisodeRelabeler(1, success_reward=np.float32(100.0)),
    ],
    ids=["horizon np.int64", "bonus np.float32", "success_reward np.float32"],
)
def test_numpy_scalars_are_accepted(make) -> None:
    make()


def test_bonus_schedule_refuses_bad_gamma_alone() -> None:
    with pytest.raises(InvalidParameterError, match="Received 1.5"):
        BonusSchedule(5.0, gamma=1.5)


def test_r2_callback_validates_bonus_at_construction() -> None:
    with pytest.raises(InvalidParameterError, match="Received -1.0"):
        R2Callback(bonus=-1.0)


def test_to_transitions_then_add_demonstrations_gives_one_bonus() -> None:
    from r2wrap.datasets import to_transitions

    t = _demos()
    episode = type("Episode", (), {})()
    episode.observations = np.zeros((4, 2))
    episode.actions, episode.rewards = t.actions, t.rewards
    episode.terminations, episode.truncations = t.terminations, t.truncations
    episode.infos = {"success": [False, False, True]}
    buf = _plain_buffer()
    add_demonstrations(buf, to_transitions([episode], horizon=5), horizon=5)
    assert buf.rewards[:3, 0].tolist() == [20.0, 20.0, 100.0]


def test_wrapper_info_survives_gymnasium_vector_env() -> None:
    # Step 3 ends sub-env 0's 3-step episode and sub-env 1's 2-step one (after a 1-step episode).
    venv = make_tagged_vec_env(
        2, patterns=[3, [1, 2]], max_episode_steps=5, backend="gymnasium", autoreset_mode="SameStep"
    )
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(venv.action_space.sample())
