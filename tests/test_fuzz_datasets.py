"""Hypothesis fuzzing of the demonstration path: tagged episodes -> ``to_transitions`` ->
``add_demonstrations`` into SB3's ``ReplayBuffer`` and ``R2ReplayBuffer``, each checked with
``assert_relabelled`` against the slow reference (rewards, and ``steps_to_end`` / ``success``).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from r2wrap import RewardRelabelWrapper
from r2wrap.testing import TaggedEnv, assert_relabelled

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.buffers import ReplayBuffer

from r2wrap.datasets import to_transitions
from r2wrap.sb3 import R2ReplayBuffer, add_demonstrations

FUZZ = settings(
    deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow], max_examples=150
)
success_steps = st.one_of(st.integers(2, 5), st.none(), st.integers(1, 9))


def record_episodes(env: TaggedEnv, n_episodes: int) -> list[SimpleNamespace]:
    """Run the tagged env in R² form and keep Minari-like episodes (T+1 observations)."""
    wrapped = RewardRelabelWrapper(env, terminate_on_success=True)
    episodes = []
    for k in range(n_episodes):
        obs, _ = wrapped.reset(seed=k)
        fields: dict[str, list[Any]] = {"observations": [obs], "actions": [], "rewards": [], "terminations": []}
        fields |= {"truncations": [], "success": []}
        done = False
        while not done:
            action = np.zeros(1, dtype=np.float32)
            obs, reward, terminated, truncated, info = wrapped.step(action)
            for name, value in zip(
                ("observations", "actions", "rewards", "terminations", "truncations", "success"),
                (obs, action, reward, terminated, truncated, info["is_success"]),
                strict=True,
            ):
                fields[name].append(value)
            done = terminated or truncated
        success = fields.pop("success")
        episodes.append(SimpleNamespace(**{k: np.asarray(v) for k, v in fields.items()}, infos={"success": success}))
    return episodes


@FUZZ
@given(
    pattern=st.lists(success_steps, min_size=1, max_size=4),
    limit=st.one_of(st.integers(4, 8), st.integers(1, 8)),
    n_episodes=st.integers(1, 6),
    horizon=st.integers(1, 6),
    frac=st.floats(0.0, 1.0),
    mode=st.sampled_from(["add", "replace"]),
    n_envs=st.integers(1, 3),
    r2_buffer=st.booleans(),
)
def test_demonstrations_against_reference(
    pattern: list[int | None],
    limit: int,
    n_episodes: int,
    horizon: int,
    frac: float,
    mode: Any,
    n_envs: int,
    r2_buffer: bool,
) -> None:
    env = TaggedEnv(success_at=pattern, max_episode_steps=limit)
    bonus = frac * 100.0 / horizon
    episodes = record_episodes(env, n_episodes)
    demos = to_transitions(episodes, horizon=horizon, bonus=bonus, mode=mode)
    checked = assert_relabelled(demos, env=env, horizon=horizon, bonus=bonus, mode=mode)
    assert checked.running == 0 and checked.episodes == n_episodes
    event("bonus transitions checked" if checked.bonus_transitions and bonus > 0 else "no bonus written")
    # add_demonstrations labels what it is given: hand it the raw rewards (as it does for a dataset).
    raw = to_transitions(episodes, horizon=horizon, bonus=0.0)
    spaces = (env.observation_space, env.action_space)
    if r2_buffer:
        kwargs = {"horizon": horizon, "bonus": bonus, "mode": mode, "schedule_kwargs": {"adaptive": False}}
        buffer: Any = R2ReplayBuffer(64, *spaces, n_envs=n_envs, **kwargs)
        add_demonstrations(buffer, raw)
    else:
        buffer = ReplayBuffer(64, *spaces, n_envs=n_envs)
        add_demonstrations(buffer, raw, horizon=horizon, bonus=bonus, mode=mode)
    assert_relabelled(buffer, env=env, horizon=horizon, bonus=bonus, mode=mode)


def test_record_episodes_shape() -> None:
    (ep,) = record_episodes(TaggedEnv(success_at=2, max_episode_steps=4), 1)
    assert ep.observations.shape == (3, 3) and ep.rewards.tolist() == [0.0, 100.0] and ep.infos["success"][-1]
    assert isinstance(TaggedEnv().observation_space, gym.spaces.Box)
