"""Gymnasium's ``check_env`` passes on a raw task env of every suite, with no warning about r2wrap's code."""

from __future__ import annotations

import warnings

import gymnasium as gym
import pytest
from gymnasium.utils.env_checker import check_env

import r2wrap.tasks  # noqa: F401  (registers the ids)
from r2wrap.tasks import make_env

#: check_env's heuristic on infinite Box bounds: joint speeds, a pushed block's position (it can fall
#: off the table) and Meta-World's and Fetch's own object coordinates have no bound, and declaring a
#: finite one would make observations fall outside the space.
UNBOUNDED = ("observation space minimum value is -infinity", "observation space maximum value is infinity")

SUITE_ENVS = [
    pytest.param("r2wrap/MetaWorld-reach-v3", "metaworld", id="metaworld"),
    pytest.param("r2wrap/PyBullet-push-button-v0", "pybullet", id="pybullet"),
    pytest.param("r2wrap/Robotics-FetchPush-v4", "gymnasium_robotics", id="robotics"),
]


@pytest.mark.parametrize(("env_id", "simulator"), SUITE_ENVS)
def test_check_env_passes_without_warnings_on_each_suite(env_id: str, simulator: str) -> None:
    pytest.importorskip(simulator)
    env = gym.make(env_id).unwrapped
    # Meta-World's and Fetch's render modes include "human", which needs a display: the render check
    # (it builds every declared mode) runs on the PyBullet suite only.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=simulator != "pybullet")
    messages = [str(w.message) for w in caught if not any(text in str(w.message) for text in UNBOUNDED)]
    assert messages == []
    assert not hasattr(env, "seed")  # seeding is reset(seed=) (and seed_next_reset for make_env)
    env.close()


@pytest.mark.parametrize(("env_id", "simulator"), SUITE_ENVS)
def test_make_env_seed_still_seeds_the_first_reset(env_id: str, simulator: str) -> None:
    pytest.importorskip(simulator)
    task = {"metaworld": "metaworld/reach-v3", "pybullet": "pybullet/push-button-v0"}.get(
        simulator, "robotics/FetchPush-v4"
    )
    env = make_env(task, seed=5, gamma=0.99)
    seeded, _ = env.reset()
    explicit, _ = make_env(task, gamma=0.99).reset(seed=5)
    space = env.observation_space
    assert (gym.spaces.flatten(space, seeded) == gym.spaces.flatten(space, explicit)).all()
