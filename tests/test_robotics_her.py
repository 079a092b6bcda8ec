"""R² + HER on a Fetch task: the bonus lands on the real transitions only; HER's relabelled goals get
``compute_reward``'s reward (R on a reached goal, 0 elsewhere) and no bonus."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.tasks import for_task, make_env

pytest.importorskip("gymnasium_robotics")
sb3 = pytest.importorskip("stable_baselines3")

TASK = "robotics/FetchReach-v4"


class _ExpertActs(gym.Wrapper[Any, Any, Any, Any]):
    """Applies the scripted expert's action whatever the learner chose, so every episode succeeds."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.expert = for_task(TASK)
        self._obs: Any = None

    def reset(self, **kwargs: Any) -> Any:
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action: Any) -> Any:
        out = self.env.step(self.expert(self._obs))
        self._obs = out[0]
        return out


def test_bonus_on_real_transitions_her_goals_untouched() -> None:
    from stable_baselines3 import SAC, HerReplayBuffer

    from r2wrap.sb3 import R2Callback

    env = _ExpertActs(make_env(TASK, seed=0, gamma=0.95))
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=10_000,  # collect only: the test is about what the buffer holds
        gamma=0.95,
        policy_kwargs={"net_arch": [8]},
        seed=0,
    )
    model.learn(40, callback=R2Callback(horizon=2, bonus=10.0, adaptive=False, decay=False))
    buf = model.replay_buffer
    n = buf.pos
    rewards, dones = buf.rewards[:n, 0], buf.dones[:n, 0].astype(bool)
    ends = np.flatnonzero(dones)
    assert len(ends) >= 5  # the expert reaches within a few steps
    # Real transitions: R = 100 on each success step, 0 + b = 10 on the L = 2 steps before it.
    expected = np.zeros(n, dtype=np.float32)
    start = 0
    for end in ends:
        expected[end] = 100.0
        expected[max(start, end - 2) : end] = 10.0
        start = end + 1
    np.testing.assert_array_equal(rewards[: ends[-1] + 1], expected[: ends[-1] + 1])
    # HER's virtual transitions: reward from compute_reward on the new goal, never the bonus.
    rows = np.arange(ends[-1] + 1)
    virtual = buf._get_virtual_samples(rows, np.zeros_like(rows))
    assert set(np.unique(virtual.rewards.numpy())) <= {0.0, 100.0}
    real = buf._get_real_samples(rows, np.zeros_like(rows))
    np.testing.assert_array_equal(real.rewards.numpy().ravel(), expected[: ends[-1] + 1])
