"""A copy of a PyBullet task (deepcopy, pickle, SubprocVecEnv's cloudpickle) is an independent env in the same state."""

from __future__ import annotations

import copy
import pickle

import gymnasium as gym
import numpy as np
import pytest

import r2wrap.tasks  # noqa: F401  (registers the ids)
from r2wrap.tasks import make_env

pytest.importorskip("pybullet")

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

TASK_ID = "r2wrap/PyBullet-slide-block-v0"  # a free body: its state is more than the arm's


def _actions(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, 4)).astype(np.float32)


def _mid_episode(env: gym.Env) -> gym.Env:
    """``env`` two episodes in, 15 steps into the second."""
    env.reset(seed=3)
    for action in _actions(5, seed=1):
        env.step(action)
    env.reset()
    for action in _actions(15, seed=2):
        env.step(action)
    return env


def _state(env: gym.Env) -> np.ndarray:
    """The observation now, read from the simulation (without stepping it)."""
    return env.unwrapped._obs()


def test_deepcopy_steps_without_moving_the_original() -> None:
    env = _mid_episode(gym.make(TASK_ID))
    before = _state(env)
    ee_before = env.unwrapped.robot.ee_position()
    twin = copy.deepcopy(env)
    assert twin.unwrapped.client is not env.unwrapped.client
    np.testing.assert_array_equal(_state(twin), before)  # the copy starts where the original is
    twin_obs = [twin.step(a)[0] for a in _actions(10, seed=5)]
    np.testing.assert_array_equal(_state(env), before)
    np.testing.assert_array_equal(env.unwrapped.robot.ee_position(), ee_before)
    # the original, stepped the same way afterwards, goes where the copy went: same state, same physics
    np.testing.assert_array_equal([env.step(a)[0] for a in _actions(10, seed=5)], twin_obs)


def test_closing_one_copy_leaves_the_other_running() -> None:
    env = _mid_episode(gym.make(TASK_ID))
    twin = copy.deepcopy(env)
    twin.close()
    env.step(_actions(1)[0])
    env.reset()
    third = copy.deepcopy(env)
    env.close()
    third.step(_actions(1)[0])
    assert third.observation_space.contains(third.reset()[0])
    third.close()


def test_pickle_round_trip_gives_the_same_env_state_and_generator() -> None:
    env = _mid_episode(make_env("pybullet/slide-block-v0", seed=0, gamma=0.99))
    back = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(_state(back), _state(env))
    assert back.spec == env.spec and back.unwrapped.spec == env.unwrapped.spec
    for action in _actions(5, seed=7):
        np.testing.assert_array_equal(back.step(action)[0], env.step(action)[0])
    # the placement generator travels too: the next episodes are the same
    np.testing.assert_array_equal(back.reset()[0], env.reset()[0])
    env.close()
    back.step(_actions(1)[0])


def test_copy_before_any_reset_and_of_a_closed_env() -> None:
    env = gym.make(TASK_ID)
    env.unwrapped.seed_next_reset(4)
    fresh = pickle.loads(pickle.dumps(env.unwrapped))
    np.testing.assert_array_equal(fresh.reset()[0], env.unwrapped.reset()[0])
    env.close()
    closed = copy.deepcopy(env.unwrapped)
    assert closed.client is None
    closed.close()  # closing twice is allowed


def test_cloudpickled_env_factory_builds_an_independent_env() -> None:
    import cloudpickle

    # What SubprocVecEnv sends its process: the factory, pickled with what it closes over.
    here = _mid_episode(gym.make(TASK_ID))
    there = cloudpickle.loads(cloudpickle.dumps(lambda: here))()
    state = _state(here)
    np.testing.assert_array_equal(_state(there), state)
    there.step(_actions(1)[0])
    np.testing.assert_array_equal(_state(here), state)
    here.close()
    there.step(_actions(1)[0])


@pytest.mark.slow  # starts two processes that import SB3 and PyBullet (~20 s on 2 cores)
def test_subproc_vec_env_runs_the_registered_id_and_a_pickled_env() -> None:
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # A process of its own imports nothing of r2wrap: the id names the module that registers it.
    vec = make_vec_env(f"r2wrap.tasks:{TASK_ID}", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv)
    here = _mid_episode(gym.make(TASK_ID))
    # An env built here, sent by cloudpickle: rebuilt there with a client of its own, in the same state.
    sent = SubprocVecEnv([lambda: here])
    try:
        obs = vec.reset()
        assert obs.shape == (2, 31) and not np.array_equal(obs[0], obs[1])
        vec.step(_actions(2))
        state = _state(here)
        remote = sent.env_method("_obs")[0]
        np.testing.assert_array_equal(remote, state)
        action = _actions(1, seed=9)
        stepped = sent.step(action)[0][0]
        np.testing.assert_array_equal(_state(here), state)  # the remote copy moved, not this one
        np.testing.assert_array_equal(stepped, here.step(action[0])[0])
    finally:
        vec.close()
        sent.close()
