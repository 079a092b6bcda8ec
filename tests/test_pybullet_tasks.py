"""The PyBullet suite: spaces, seeding, success thresholds, time limits, rendering, experts, errors."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import InvalidParameterError, RewardRelabelWrapper
from r2wrap.tasks import PYBULLET, episode_limit, for_task, gym_id, make_env, resolve_task
from r2wrap.tasks.pybullet.env import PyBulletTask
from r2wrap.tasks.pybullet.experts import WaypointExpert
from r2wrap.tasks.pybullet.robot import MAX_STEP
from r2wrap.testing import check_env

pytest.importorskip("pybullet")

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")

OBJECTS = {"reach-target-v0": 3, "push-button-v0": 3, "flip-switch-v0": 6, "slide-block-v0": 6}


@pytest.fixture(scope="module")
def envs() -> dict[str, gym.Env]:
    """One R²-form env per task, shared: loading the Panda takes ~0.1 s, and episodes do not depend on history."""
    return {task: make_env(task, gamma=0.99) for task in PYBULLET.tasks}


def _rollout(env: gym.Env, seed: int | None, actions: np.ndarray) -> np.ndarray:
    obs = [env.reset(seed=seed)[0]]
    obs += [env.step(a)[0] for a in actions]
    return np.array(obs)


def _actions(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, size=(n, 4)).astype(np.float32)


def test_suite_names_and_registration() -> None:
    assert PYBULLET.tasks == tuple(f"pybullet/{n}" for n in OBJECTS)
    for task in PYBULLET.tasks:
        assert resolve_task(task) == task and gym_id(task) == f"r2wrap/PyBullet-{task.split('/')[1]}"
        assert gym.spec(gym_id(task)).entry_point == "r2wrap.tasks.pybullet.env:PyBulletTask"
    with pytest.raises(InvalidParameterError, match="closest: pybullet/push-button-v0"):
        resolve_task("pybullet/push-buton-v0")


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_spaces_reset_step(task: str, envs: dict[str, gym.Env]) -> None:
    env = envs[task]
    assert isinstance(env, RewardRelabelWrapper) and env.spec.max_episode_steps == episode_limit(task)
    dim = 25 + OBJECTS[task.split("/")[1]]
    assert env.observation_space.shape == (dim,) and env.action_space.shape == (4,)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs) and info["is_success"] is False
    np.testing.assert_allclose(obs[21:25], [1, 0, 0, 0], atol=1e-3)  # the gripper points down
    for action in _actions(3):
        obs, reward, terminated, truncated, info = env.step(action)
        assert env.observation_space.contains(obs) and reward == 0.0 and not (terminated or truncated)
        assert info["is_success"] is False and info["env_reward"] == 0.0


def test_action_moves_the_gripper() -> None:
    env = PyBulletTask("pybullet/reach-target-v0")
    obs, _ = env.reset(seed=0)
    start = obs[18:21].copy()
    for _ in range(5):
        obs, *_ = env.step(np.array([1.0, 0.0, 0.0, -1.0], dtype=np.float32))
    moved = obs[18:21] - start
    # five steps of at most MAX_STEP each along +x (the arm lags the target a little), no drift elsewhere
    assert 3 * MAX_STEP < moved[0] <= 5 * MAX_STEP and np.abs(moved[1:]).max() < 0.005


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_same_seed_same_observations_and_history_does_not_matter(task: str, envs: dict[str, gym.Env]) -> None:
    actions = _actions(20)
    fresh = make_env(task, seed=3, gamma=0.99)
    first = _rollout(fresh, None, actions)  # make_env(seed=3): the first reset() is reset(seed=3)
    shared = envs[task]
    _rollout(shared, 11, _actions(20, seed=1))  # another episode before
    np.testing.assert_array_equal(first, _rollout(shared, 3, actions))
    other = shared.reset(seed=4)[0]
    assert not np.array_equal(other[25:], first[0][25:])


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_placement_randomized_every_reset(task: str) -> None:
    env = PyBulletTask(task)
    env.seed_next_reset(0)
    objects = np.array([env.reset()[0][25:] for _ in range(5)])
    assert len(np.unique(objects, axis=0)) == 5


def test_reach_success_threshold() -> None:
    env = PyBulletTask("reach-target-v0")
    env.reset(seed=0)
    ee = env.robot.ee_position()
    env.scene.pos = ee + np.array([0.0, 0.039, 0.0])
    assert env._success()
    env.scene.pos = ee + np.array([0.0, 0.0, 0.041])
    assert not env._success()


def test_button_success_threshold() -> None:
    env = PyBulletTask("push-button-v0")
    env.reset(seed=0)
    c, body = env.client, env.scene.body
    z0 = env.scene.observe(c)[2]
    c.resetJointState(body, 0, -0.011)
    assert not env._success() and env.scene.observe(c)[2] == pytest.approx(z0 - 0.011)
    c.resetJointState(body, 0, -0.0125)
    assert env._success()
    c.resetJointState(body, 0, 0.0)
    for _ in range(50):  # the spring holds the cap up on its own
        c.stepSimulation()
    assert env.scene.travel(c) < 0.002


def test_switch_success_threshold() -> None:
    env = PyBulletTask("flip-switch-v0")
    env.reset(seed=0)
    c = env.client
    hinge, tip = env.scene.observe(c)[:3], env.scene.observe(c)[3:]
    np.testing.assert_allclose(tip - hinge, 0.08 * np.array([np.sin(0.5), 0, np.cos(0.5)]), atol=1e-9)
    c.resetJointState(env.scene.body, 0, -0.19)
    assert not env._success()
    c.resetJointState(env.scene.body, 0, -0.21)
    assert env._success()
    c.resetJointState(env.scene.body, 0, 0.5)
    for _ in range(100):  # friction holds the lever where it is
        c.stepSimulation()
    assert env.scene.angle(c) > 0.45


def test_block_success_threshold() -> None:
    env = PyBulletTask("slide-block-v0")
    env.reset(seed=0)
    c, scene = env.client, env.scene
    target = scene.target
    assert np.linalg.norm(scene.block_position(c)[:2] - target[:2]) >= 0.12 - 1e-9
    for offset, solved in ((0.029, True), (0.031, False)):
        c.resetBasePositionAndOrientation(scene.block, [target[0] + offset, target[1], 0.025], (0, 0, 0, 1))
        assert env._success() is solved


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_time_limit_is_a_truncation_not_a_success(task: str, envs: dict[str, gym.Env]) -> None:
    env = envs[task]
    env.reset(seed=0)
    still = np.array([0.0, 0.0, 0.0, -1.0], dtype=np.float32)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, reward, terminated, truncated, info = env.step(still)
        steps += 1
    assert truncated and not terminated and steps == episode_limit(task)
    assert reward == 0.0 and info["is_success"] is False and info["r2"]["success"] is False


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_expert_solves_seeded_episodes(task: str, envs: dict[str, gym.Env]) -> None:
    env, expert = envs[task], for_task(task)
    assert isinstance(expert, WaypointExpert)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            action = expert(obs)
            assert env.action_space.contains(action)
            obs, reward, terminated, truncated, info = env.step(action)
        assert terminated and not truncated and reward == 100.0 and info["r2"]["success"], (task, seed)


@pytest.mark.parametrize("task", PYBULLET.tasks)
def test_check_env_passes(task: str) -> None:
    report = check_env(lambda: make_env(task, gamma=0.99), seed=0, n_episodes=2, policy=for_task(task))
    assert report.ok, str(report)


def test_render_returns_the_scene() -> None:
    env = make_env("pybullet/push-button-v0", seed=0, render_mode="rgb_array", width=64, height=48, gamma=0.99)
    env.reset()
    image = env.render()
    assert image.shape == (48, 64, 3) and image.dtype == np.uint8 and image.std() > 10
    plain = PyBulletTask("push-button-v0")
    plain.reset(seed=0)
    assert plain.render() is None


def test_expert_noise_is_seeded_and_clipped() -> None:
    obs = make_env("pybullet/slide-block-v0", seed=0, gamma=0.99).reset()[0]
    a, b = (for_task("pybullet/slide-block-v0", noise=0.3, seed=1) for _ in range(2))
    np.testing.assert_array_equal(a(obs), b(obs))
    assert not np.array_equal(a(obs), for_task("pybullet/slide-block-v0")(obs))
    loud = for_task("pybullet/slide-block-v0", noise=100.0, seed=0)
    assert all((np.abs(loud(obs)) <= 1).all() for _ in range(20))


def test_spec_round_trip_rebuilds_the_env() -> None:
    env = make_env("pybullet/flip-switch-v0", seed=0, gamma=0.99)
    rebuilt = gym.make(gym.envs.registration.EnvSpec.from_json(env.spec.to_json()))
    assert isinstance(rebuilt, RewardRelabelWrapper) and isinstance(rebuilt.unwrapped, PyBulletTask)
    np.testing.assert_array_equal(rebuilt.reset(seed=2)[0], env.reset(seed=2)[0])


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: PyBulletTask("pybullet/nope-v0"), "unknown PyBullet task"),
        (lambda: PyBulletTask("reach-target-v0", render_mode="human"), "render_mode"),
        (lambda: PyBulletTask("reach-target-v0", width=0), "width"),
        (lambda: make_env("pybullet/reach-target-v0", num_goals=3), "unknown option"),
        (lambda: make_env("pybullet/reach-target-v0", max_episode_steps=0), "max_episode_steps"),
        (lambda: WaypointExpert("pybullet/nope-v0"), "unknown PyBullet task"),
        (lambda: for_task("pybullet/reach-target-v0", noise=-1.0), "noise"),
        (lambda: for_task("pybullet/reach-targt-v0"), "closest: pybullet/reach-target-v0"),
    ],
)
def test_bad_arguments(make: object, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        make()  # type: ignore[operator]


def test_import_without_pybullet_gives_install_hint() -> None:
    code = (
        "import sys; sys.modules['pybullet'] = None\n"
        "import r2wrap, r2wrap.tasks, r2wrap.experts\n"
        "assert 'r2wrap/PyBullet-reach-target-v0' in __import__('gymnasium').registry\n"
        "try:\n    r2wrap.make_env('pybullet/reach-target-v0')\n"
        "except r2wrap.DependencyNotInstalled as e:\n    print('hint:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'pip install "r2wrap[pybullet]"' in out.stdout
