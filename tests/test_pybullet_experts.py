"""The PyBullet scripted experts over 100 seeded episodes each (slow: ~15 s a task on one free core)."""

from __future__ import annotations

import pytest

from r2wrap.tasks import PYBULLET, for_task, make_env

pytest.importorskip("pybullet")


@pytest.mark.slow
@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_expert_succeeds_in_95_of_100_seeded_episodes(task: str) -> None:
    env, expert = make_env(task, gamma=0.99), for_task(task)
    successes = 0
    for seed in range(100):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert(obs))
        successes += bool(info["is_success"])
    assert successes >= 95, f"{task}: {successes}/100"
