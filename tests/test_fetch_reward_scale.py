"""Every registered Fetch id rewards a step as its ``compute_reward`` (what HER calls) rewards the same transition."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.tasks import for_task, gym_id, make_env
from r2wrap.tasks.robotics import ROBOTICS

pytest.importorskip("gymnasium_robotics")


def _transitions(env: gym.Env, task: str, steps: int, seed: int) -> list[tuple[dict, float, dict]]:
    """(obs, reward, info) of ``steps`` steps, the expert's and random actions in turn: successes and failures."""
    expert, rng = for_task(task), np.random.default_rng(seed)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = []
    for i in range(steps):
        action = expert(obs) if (i // 10) % 2 == 0 else env.action_space.sample()
        obs, reward, terminated, truncated, info = env.step(action)
        out.append((obs, float(reward), info))
        if terminated or truncated or rng.random() < 0.02:
            obs, _ = env.reset()
    return out


@pytest.mark.parametrize("task", ROBOTICS.tasks)
def test_registered_fetch_id_steps_on_the_scale_of_compute_reward(task: str) -> None:
    env = gym.make(gym_id(task), success_reward=50.0)
    compute_reward = env.get_wrapper_attr("compute_reward")  # as SB3's HerReplayBuffer reaches it
    steps = _transitions(env, task, 80, seed=0)
    for obs, reward, info in steps:
        assert reward == compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert reward == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert reward == (50.0 if info["is_success"] else 0.0)
    # HER's batched call gives the same numbers
    achieved = np.stack([o["achieved_goal"] for o, _, _ in steps])
    desired = np.stack([o["desired_goal"] for o, _, _ in steps])
    np.testing.assert_array_equal(compute_reward(achieved, desired, [i for _, _, i in steps]), [r for _, r, _ in steps])
    env.close()


def test_reach_id_rewards_success_with_r_and_failure_with_zero() -> None:
    env = gym.make(gym_id("robotics/FetchReach-v4"))
    rewards = {reward for _, reward, _ in _transitions(env, "robotics/FetchReach-v4", 40, seed=1)}
    assert rewards == {0.0, 100.0}  # never Fetch's -1


@pytest.mark.parametrize("task", ROBOTICS.tasks)
def test_make_env_reward_env_reward_and_compute_reward_agree(task: str) -> None:
    env = make_env(task, seed=0, gamma=0.95, success_reward=20.0)
    compute_reward = env.get_wrapper_attr("compute_reward")
    for obs, reward, info in _transitions(env, task, 40, seed=2):
        relabelled = compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert reward == info["env_reward"] == relabelled
    env.close()
