"""The Fetch tasks in R² form: Dict spaces, seeding, success ends the episode, truncation is no success,
``compute_reward`` on the R² scale (for HER), the scripted experts, and bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from r2wrap.errors import InvalidParameterError
from r2wrap.tasks import TASKS, episode_limit, for_task, gym_id, make_env
from r2wrap.tasks.robotics import FETCH_TASKS, ROBOTICS
from r2wrap.tasks.robotics.env import FetchTask
from r2wrap.tasks.robotics.experts import FetchExpert

pytest.importorskip("gymnasium_robotics")

FETCH = ROBOTICS.tasks
OBS_DIM = {"FetchReach-v4": 10, "FetchPush-v4": 25, "FetchSlide-v4": 25, "FetchPickAndPlace-v4": 25}


def _equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_registered_as_a_suite() -> None:
    assert set(FETCH) <= set(TASKS)
    assert FETCH == tuple(f"robotics/{n}" for n in FETCH_TASKS)
    for task in FETCH:
        name = task.removeprefix("robotics/")
        assert gym_id(task) == f"r2wrap/Robotics-{name}" and gym_id(task) in gym.registry
        assert episode_limit(task) == 50


@pytest.mark.parametrize("task", FETCH)
def test_make_env_r2_form_and_dict_spaces(task: str) -> None:
    env = make_env(task, seed=0, gamma=0.95)
    name = task.removeprefix("robotics/")
    assert env.spec is not None and env.spec.id == f"r2wrap/Robotics-{name}" and env.spec.max_episode_steps == 50
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    assert {k: s.shape for k, s in space.spaces.items()} == {
        "achieved_goal": (3,),
        "desired_goal": (3,),
        "observation": (OBS_DIM[name],),
    }
    assert env.action_space.shape == (4,)
    obs, info = env.reset()
    assert space.contains(obs) and info["is_success"] is False
    obs, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert space.contains(obs)
    # R² form: 0 before the success, in the env's own reward (env_reward) too: one scale with compute_reward.
    assert (reward, terminated, truncated, info["is_success"], info["env_reward"]) == (0.0, False, False, False, 0.0)
    env.close()


@pytest.mark.parametrize("task", FETCH)
def test_same_seed_same_first_observations(task: str) -> None:
    a, _ = make_env(task, seed=7).reset()
    b, _ = make_env(task).reset(seed=7)
    c, _ = make_env(task).reset(seed=8)
    assert _equal(a, b)
    assert not np.array_equal(a["desired_goal"], c["desired_goal"])


@pytest.mark.parametrize("task", FETCH)
def test_time_limit_is_a_truncation_never_a_success(task: str) -> None:
    # Holding still never reaches these seeds' goals (checked: the goal lies > 5 cm from the start).
    env = make_env(task, gamma=0.95)
    obs, _ = env.reset(seed=1)
    assert np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]) > 0.05
    rewards, steps = [], 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
        rewards.append(reward)
        steps += 1
    assert steps == 50 and truncated and not terminated
    assert info["is_success"] is False and info["r2"]["success"] is False
    assert set(rewards) == {0.0}


def test_success_ends_the_episode_with_reward_r() -> None:
    env = make_env("robotics/FetchReach-v4", gamma=0.95, success_reward=50.0)
    expert = for_task("robotics/FetchReach-v4")
    obs, _ = env.reset(seed=0)
    steps = 0
    terminated = truncated = False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(expert(obs))
        steps += 1
    assert terminated and not truncated and info["is_success"] is True
    assert (reward, info["env_reward"], info["r2"]["success"]) == (50.0, 50.0, True)
    assert steps < 10


def test_compute_reward_is_the_r2_reward_for_her() -> None:
    # HER rewards relabelled goals with compute_reward: it must give what a real step gives.
    env = make_env("robotics/FetchPush-v4", gamma=0.95, success_reward=50.0)
    compute_reward = env.get_wrapper_attr("compute_reward")
    obs, _ = env.reset(seed=0)
    goal = obs["desired_goal"]
    assert compute_reward(goal, goal, {}) == 50.0
    assert compute_reward(obs["achieved_goal"], goal, {}) == 0.0
    achieved = goal + np.array([[0.0, 0.0, 0.049], [0.0, 0.051, 0.0], [0.3, 0.0, 0.0]])
    np.testing.assert_array_equal(compute_reward(achieved, np.tile(goal, (3, 1)), [{}] * 3), [50.0, 0.0, 0.0])
    assert FetchTask("FetchPush-v4").compute_reward(goal, goal, {}) == 100.0  # R = 100 by default


@pytest.mark.parametrize("task", ["robotics/FetchReach-v4", "robotics/FetchPush-v4", "robotics/FetchPickAndPlace-v4"])
def test_expert_succeeds_on_seeded_episodes(task: str) -> None:
    # The measured rates over 100 seeds are in datasets/robotics_experts.json; here three seeds each.
    env = make_env(task, gamma=0.95)
    expert = for_task(task, seed=0)
    assert isinstance(expert, FetchExpert)
    for seed in (0, 1, 2):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            action = expert(obs)
            assert action.dtype == np.float32 and env.action_space.contains(action)
            obs, _, terminated, truncated, info = env.step(action)
        assert terminated and info["is_success"], f"{task} seed {seed}"


def test_slide_expert_succeeds_sometimes() -> None:
    # The weakest expert (about half of the episodes, datasets/robotics_experts.json): 3 of 10 at least.
    env = make_env("robotics/FetchSlide-v4", gamma=0.95)
    expert = for_task("robotics/FetchSlide-v4")
    wins = 0
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert(obs))
        wins += bool(info["is_success"])
    assert wins >= 3


def test_expert_noise_is_seeded_and_clipped() -> None:
    obs, _ = make_env("robotics/FetchPush-v4").reset(seed=0)
    a = FetchExpert("robotics/FetchPush-v4", noise=0.5, seed=3)(obs)
    b = FetchExpert("robotics/FetchPush-v4", noise=0.5, seed=3)(obs)
    clean = FetchExpert("robotics/FetchPush-v4")(obs)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, clean) and np.abs(a).max() <= 1.0


def test_bad_input_is_named() -> None:
    with pytest.raises(InvalidParameterError, match="closest: robotics/FetchPush-v4"):
        make_env("robotics/FetchPushh-v4")
    with pytest.raises(InvalidParameterError, match="unknown option"):
        make_env("robotics/FetchPush-v4", num_goals=3)
    with pytest.raises(InvalidParameterError, match="unknown Fetch task"):
        FetchTask("FetchCatch-v4")
    with pytest.raises(InvalidParameterError, match="unknown Fetch task"):
        FetchExpert("metaworld/reach-v3")
    with pytest.raises(InvalidParameterError, match="`noise` should be a finite number >= 0. Received -0.1"):
        FetchExpert("robotics/FetchReach-v4", noise=-0.1)
    with pytest.raises(InvalidParameterError, match="success_reward"):
        FetchTask("FetchReach-v4", success_reward=0.0)


def test_check_cli_passes_with_the_expert(capsys: pytest.CaptureFixture[str]) -> None:
    from r2wrap.cli.main import main

    assert main(["check", "robotics/FetchPush-v4", "--expert", "--episodes", "2"]) == 0
    assert "ready for R²" in capsys.readouterr().out
