"""Fetch demonstrations (Dict observations) into SB3 buffers: R2DictReplayBuffer, DictReplayBuffer and
HerReplayBuffer, where each demo episode becomes a HER episode whose relabelled goals get no bonus."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.datasets import build_dataset, iter_episodes, load, to_transitions
from r2wrap.errors import SpaceMismatchError
from r2wrap.tasks import make_env

pytest.importorskip("gymnasium_robotics")
pytest.importorskip("minari")
sb3 = pytest.importorskip("stable_baselines3")

TASK = "robotics/FetchReach-v4"
DS = "r2wrap/robotics-FetchReach-v4/expert-v0"


@pytest.fixture
def fetch_demos(r2_minari_path: Path) -> object:
    build_dataset(TASK, episodes=4, seed=0, progress=False)
    return load(DS)


def _expected(lengths: list[int], horizon: int, bonus: float) -> np.ndarray:
    """Slow reference: per episode, 0 ... 0, b on the L steps before the success, R on it."""
    out = []
    for n in lengths:
        for i in range(n):
            to_end = n - 1 - i
            out.append(100.0 if to_end == 0 else (bonus if to_end <= horizon else 0.0))
    return np.array(out, dtype=np.float32)


def test_dict_demos_into_r2_dict_buffer(fetch_demos: object) -> None:
    from r2wrap.sb3 import R2DictReplayBuffer, add_demonstrations

    env = make_env(TASK, gamma=0.95)
    buf = R2DictReplayBuffer(
        200, env.observation_space, env.action_space, horizon=2, bonus=10.0, gamma=0.95, schedule_kwargs={}
    )
    n = add_demonstrations(buf, fetch_demos)
    episodes = list(iter_episodes(fetch_demos))
    assert n == sum(len(ep.rewards) for ep in episodes) == buf.pos
    start = 0
    for ep in episodes:
        T = len(ep.rewards)
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(buf.observations[key][start : start + T, 0], ep.observations[key][:-1])
            np.testing.assert_array_equal(buf.next_observations[key][start : start + T, 0], ep.observations[key][1:])
        start += T
    want = _expected([len(ep.rewards) for ep in episodes], horizon=2, bonus=buf.schedule.value)
    np.testing.assert_allclose(buf.rewards[:n, 0], want)
    assert buf.is_demo[:n, 0].all()


def test_dict_demos_into_her_buffer_are_her_episodes(fetch_demos: object) -> None:
    from stable_baselines3 import SAC, HerReplayBuffer

    from r2wrap.sb3 import add_demonstrations

    env = make_env(TASK, seed=0, gamma=0.95)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
        learning_starts=10_000,
        gamma=0.95,
        policy_kwargs={"net_arch": [8]},
        seed=0,
    )
    buf = model.replay_buffer
    n = add_demonstrations(buf, fetch_demos, horizon=2, bonus=10.0, gamma=0.95)
    episodes = list(iter_episodes(fetch_demos))
    lengths = [len(ep.rewards) for ep in episodes]
    # Real demo rows: R² labels written once (a plain buffer), R on each success.
    np.testing.assert_array_equal(buf.rewards[:n, 0], _expected(lengths, horizon=2, bonus=10.0))
    # Each row knows its episode (tagged by index: rows of episode k start at sum(lengths[:k])).
    starts = np.repeat(np.cumsum([0, *lengths[:-1]]), lengths)
    np.testing.assert_array_equal(buf.ep_start[:n, 0], starts)
    np.testing.assert_array_equal(buf.ep_length[:n, 0], np.repeat(lengths, lengths))
    # HER's virtual demo transitions: goals achieved later in the same episode, rewards 0 or R, no bonus.
    rows = np.arange(n)
    virtual = buf._get_virtual_samples(rows, np.zeros_like(rows))
    goals = virtual.observations["desired_goal"].numpy()
    for row, goal in zip(rows, goals, strict=True):
        s, length = starts[row], buf.ep_length[row, 0]
        achieved = buf.next_observations["achieved_goal"][row : s + length, 0]
        assert np.isclose(achieved, goal, atol=1e-6).all(axis=1).any()
    assert set(np.unique(virtual.rewards.numpy())) <= {0.0, 100.0}
    # Online episodes go on after the demos, as HER episodes of their own.
    model.learn(20)
    assert buf.pos == n + 20 and buf.ep_start[n, 0] == n


def test_dict_demos_refused_by_an_array_buffer_and_back(fetch_demos: object) -> None:
    from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer

    from r2wrap.sb3 import add_demonstrations

    box = ReplayBuffer(100, gym.spaces.Box(-1, 1, (16,)), gym.spaces.Box(-1, 1, (4,)))
    with pytest.raises(SpaceMismatchError, match=r"observations \{'achieved_goal': \(3,\).*\(16,\)"):
        add_demonstrations(box, fetch_demos, gamma=0.95)
    push = make_env("robotics/FetchPush-v4")
    other = DictReplayBuffer(100, push.observation_space, push.action_space)
    with pytest.raises(SpaceMismatchError, match=r"'observation': \(10,\).*'observation': \(25,\)"):
        add_demonstrations(other, to_transitions(fetch_demos, bonus=0.0), gamma=0.95)
    assert other.pos == 0 and box.pos == 0
