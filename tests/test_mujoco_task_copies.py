"""A copy of a Meta-World or Fetch task (deepcopy, pickle, cloudpickle) holds the whole simulation."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import r2wrap.tasks  # noqa: F401  (registers the ids)
from r2wrap.tasks.mujoco_copies import from_plain_state, plain_state

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def _pickle(env: gym.Env) -> gym.Env:
    return pickle.loads(pickle.dumps(env))


def _cloudpickle(env: gym.Env) -> gym.Env:
    import cloudpickle

    return cloudpickle.loads(cloudpickle.dumps(lambda: env))()  # what SubprocVecEnv sends its process


COPIES: dict[str, Callable[[gym.Env], gym.Env]] = {
    "deepcopy": copy.deepcopy,
    "pickle": _pickle,
    "cloudpickle": _cloudpickle,
}
# button-press writes the box's placement into the model at reset; Fetch's copy would be a new env
TASKS = [
    pytest.param("r2wrap/MetaWorld-button-press-v3", "metaworld", id="metaworld"),
    pytest.param("r2wrap/Robotics-FetchPush-v4", "gymnasium_robotics", id="robotics"),
]


def _inner(env: gym.Env) -> Any:
    u = env.unwrapped
    return u.sawyer if hasattr(u, "sawyer") else u._env


def _flat(obs: Any) -> np.ndarray:
    return np.concatenate([obs[k] for k in sorted(obs)]) if isinstance(obs, dict) else np.asarray(obs)


def _physics(env: gym.Env) -> np.ndarray:
    data = _inner(env).data
    return np.concatenate([data.qpos, data.qvel, data.mocap_pos.ravel(), data.ctrl, [data.time]])


@pytest.mark.parametrize("how", list(COPIES))
@pytest.mark.parametrize(("env_id", "simulator"), TASKS)
def test_copy_steps_as_the_original_without_moving_it(env_id: str, simulator: str, how: str) -> None:
    pytest.importorskip(simulator)
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(2):  # an episode in, with the goal (and, in Meta-World, the model) of the second
        for action in rng.uniform(-1, 1, (6, 4)).astype(np.float32):
            env.step(action)
        env.reset()
    for action in rng.uniform(-1, 1, (6, 4)).astype(np.float32):
        env.step(action)
    twin = COPIES[how](env)
    assert _inner(twin).data is not _inner(env).data and _inner(twin).model is not _inner(env).model
    before = _physics(env)
    np.testing.assert_array_equal(_physics(twin), before)
    actions = rng.uniform(-1, 1, (8, 4)).astype(np.float32)
    twin_steps = [twin.step(a)[:2] for a in actions]
    np.testing.assert_array_equal(_physics(env), before)
    for (obs, reward), (twin_obs, twin_reward) in zip([env.step(a)[:2] for a in actions], twin_steps, strict=True):
        np.testing.assert_array_equal(_flat(obs), _flat(twin_obs))
        assert reward == twin_reward
    np.testing.assert_array_equal(_flat(env.reset()[0]), _flat(twin.reset()[0]))  # the generators travel too
    env.close()
    twin.step(actions[0])
    twin.close()


def test_plain_state_keeps_modules_by_reference_and_drops_viewers() -> None:
    class Renderer:
        def __init__(self, data: list[int]) -> None:
            self.data, self._viewers, self.viewer = data, {"rgb_array": object()}, object()

    class Sim:
        pass

    sim = Sim()
    sim.np, sim.data = np, [1, 2]
    sim.mujoco_renderer = Renderer(sim.data)
    twin = from_plain_state(copy.deepcopy(plain_state(sim)))
    assert twin.np is np and twin.data == [1, 2] and twin.data is not sim.data
    assert twin.mujoco_renderer.data is twin.data  # the renderer draws the copy's simulation
    assert twin.mujoco_renderer._viewers == {} and twin.mujoco_renderer.viewer is None
    assert sim.mujoco_renderer._viewers  # the original keeps its own
