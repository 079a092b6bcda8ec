"""How the SB3 adapters read an episode's end from a step's infos: a time-limit cut needs no success signal."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import r2wrap
from r2wrap import MissingSuccessSignalError
from r2wrap.episodes import EpisodeEnd
from r2wrap.sb3 import R2ReplayBuffer
from r2wrap.sb3._success import step_end

SPACE = gym.spaces.Box(-9.0, 9.0, (1,))


def episode_buffer(done_info: dict) -> R2ReplayBuffer:
    """An R² buffer fed one 3-step episode whose last step has ``done_info``; the steps before have none."""
    buf = R2ReplayBuffer(10, SPACE, SPACE, device="cpu", horizon=2, bonus=5.0, gamma=0.9)
    for t in range(3):
        done = t == 2
        obs, next_obs = np.full((1, 1), t, np.float32), np.full((1, 1), t + 1, np.float32)
        buf.add(obs, next_obs, np.zeros((1, 1)), np.ones(1), np.array([done]), [done_info if done else {}])
    return buf


@pytest.mark.parametrize("success", [None, True, False], ids=["no key", "success on", "success off"])
def test_time_limit_truncation_reads_as_truncated_with_or_without_a_success_key(success) -> None:
    info = {"TimeLimit.truncated": True} | ({} if success is None else {"is_success": success})
    assert step_end(info, 0) is EpisodeEnd.TRUNCATED


def test_r2_buffer_stores_a_truncation_without_success_key_as_a_failure_with_no_bonus() -> None:
    buf = episode_buffer({"TimeLimit.truncated": True, "terminal_observation": np.zeros(1)})
    assert buf.rewards[:3, 0].tolist() == [1.0, 1.0, 1.0]  # raw rewards: no bonus
    assert buf.timeouts[2, 0] == 1.0 and buf.dones[2, 0] == 1.0  # SB3's own record of the cut
    assert (buf.schedule.episodes, buf.relabelled_episodes) == (1, 0)  # ζ counts it, as a failure


@pytest.mark.parametrize("info", [{}, {"TimeLimit.truncated": False}], ids=["no flag", "flag off"])
def test_terminated_step_without_success_key_still_raises(info) -> None:
    with pytest.raises(MissingSuccessSignalError, match=r"sub-env 3 .*keys \[.*\].*RewardRelabelWrapper"):
        step_end(info, 3)
    with pytest.raises(MissingSuccessSignalError, match="sub-env 0"):
        episode_buffer(info)


def test_terminated_step_without_success_key_is_a_failure_for_an_env_without_success_signal() -> None:
    assert step_end({}, 0, success_signal=False) is EpisodeEnd.FAILURE
    assert step_end({"TimeLimit.truncated": False}, 0, success_signal=False) is EpisodeEnd.FAILURE
    # a key that is there is still read
    assert step_end({"success": True}, 0, success_signal=False) is EpisodeEnd.SUCCESS


def test_callback_learns_through_time_limit_truncations_without_success_key() -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    from r2wrap.sb3 import R2Callback
    from r2wrap.testing.envs import TaggedEnv

    env = DummyVecEnv([lambda: TaggedEnv(success_key=None, max_episode_steps=3)])
    model = SAC("MlpPolicy", env, learning_starts=10_000, policy_kwargs={"net_arch": [8]}, seed=0)
    callback = R2Callback(horizon=2, bonus=1.0)
    model.learn(7, callback=callback)
    assert (callback.schedule.episodes, callback.relabelled_episodes) == (2, 0)


def test_buffer_declared_without_success_signal_stores_a_terminal_step_as_a_failure() -> None:
    buf = R2ReplayBuffer(10, SPACE, SPACE, device="cpu", horizon=2, bonus=5.0, gamma=0.9, success_signal=False)
    for t in range(3):
        done = t == 2
        buf.add(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), np.ones(1), np.array([done]), [{}])
    assert buf.rewards[:3, 0].tolist() == [1.0, 1.0, 1.0]  # no bonus: a failure
    assert (buf.schedule.episodes, buf.relabelled_episodes) == (1, 0)
    with pytest.raises(r2wrap.InvalidParameterError, match="success_signal"):
        R2ReplayBuffer(10, SPACE, SPACE, device="cpu", bonus=5.0, success_signal="no")


def test_callback_declared_without_success_signal_learns_through_terminal_steps_without_a_key() -> None:
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    from r2wrap.sb3 import R2Callback
    from r2wrap.testing.envs import TaggedEnv

    env = DummyVecEnv([lambda: TaggedEnv(success_key=None, success_at=2, terminate_on_success=True)])
    model = SAC("MlpPolicy", env, learning_starts=100, buffer_size=50, gamma=0.9, seed=0)
    cb = R2Callback(horizon=1, bonus=1.0, success_signal=False, adaptive=False, decay=False)
    model.learn(6, callback=cb)
    assert cb.schedule.episodes == 3 and cb.schedule.success_rate == 0.0
