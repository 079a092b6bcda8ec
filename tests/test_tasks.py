"""The task registry: every Meta-World v3 task builds and steps, and each Meta-World 3.1.1 trap is handled."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import InvalidParameterError, RewardRelabelWrapper
from r2wrap.tasks import (
    EPISODE_LIMITS,
    METAWORLD,
    METAWORLD_V3,
    SUITES,
    TASKS,
    episode_limit,
    for_task,
    gym_id,
    make_env,
    resolve_task,
    suite_of,
)
from r2wrap.tasks.metaworld.env import MetaWorldTask

metaworld = pytest.importorskip("metaworld")
policies = pytest.importorskip("metaworld.policies")
pytestmark = pytest.mark.filterwarnings("ignore:Constant")


def _goals(env: gym.Env, n: int, seed: int | None = None) -> np.ndarray:
    goals = [env.reset(seed=seed)[0][-3:]]
    goals += [env.reset()[0][-3:] for _ in range(n - 1)]
    return np.array(goals)


def test_names_are_metaworld_v3() -> None:
    assert set(METAWORLD_V3) == set(metaworld.env_dict.ALL_V3_ENVIRONMENTS)
    assert set(METAWORLD_V3) == set(policies.ENV_POLICY_MAP)
    assert len(METAWORLD.tasks) == 50 and all(t.startswith("metaworld/") for t in METAWORLD.tasks)
    assert TASKS[:50] == METAWORLD.tasks
    assert set(EPISODE_LIMITS) == set(METAWORLD_V3)
    assert all(150 <= v <= 500 for v in EPISODE_LIMITS.values())


@pytest.mark.parametrize("task", METAWORLD.tasks)
def test_every_task_builds_and_steps(task: str) -> None:
    env = make_env(task, seed=0)
    assert env.spec is not None and env.spec.id == gym_id(task)
    assert env.spec.max_episode_steps == episode_limit(task)
    obs, _ = env.reset()
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    for _ in range(3):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs), "goal dims outside the declared space"
        assert reward in (0.0, 100.0) and "is_success" in info and "env_reward" in info
    env.close()


def test_string_entry_point_spec_round_trip() -> None:
    env = make_env("metaworld/reach-v3", seed=0)
    spec = gym.envs.registration.EnvSpec.from_json(env.spec.to_json())
    assert isinstance(spec.entry_point, str)
    assert [w.name for w in spec.additional_wrappers] == ["RewardRelabelWrapper"]
    rebuilt = gym.make(spec)
    assert isinstance(rebuilt, RewardRelabelWrapper) and rebuilt.spec.max_episode_steps == 150
    bare = gym.make("r2wrap/MetaWorld-reach-v3")
    assert isinstance(bare.unwrapped, MetaWorldTask) and not isinstance(bare, RewardRelabelWrapper)


def test_stock_mt1_spec_cannot_be_serialized() -> None:
    # Why the registry exists: Meta-World's own registration has a lambda entry point.
    with pytest.raises((TypeError, ValueError)):
        json.loads(gym.spec("Meta-World/MT1").to_json())


def test_goals_resampled_every_reset() -> None:
    goals = _goals(make_env("metaworld/reach-v3", seed=0), 6)
    assert len(np.unique(goals, axis=0)) == 6


def test_same_seed_same_goals_and_observations() -> None:
    a, b = make_env("metaworld/push-v3", seed=7), make_env("metaworld/push-v3", seed=7)
    np.testing.assert_array_equal(_goals(a, 4), _goals(b, 4))
    actions = np.random.default_rng(0).uniform(-1, 1, size=(5, 4)).astype(np.float32)
    obs_a = [a.reset()[0]] + [a.step(x)[0] for x in actions]
    obs_b = [b.reset()[0]] + [b.step(x)[0] for x in actions]
    np.testing.assert_array_equal(obs_a, obs_b)
    assert not np.array_equal(_goals(make_env("metaworld/push-v3", seed=8), 4), _goals(a, 4, seed=7))


def test_reset_seed_is_honoured() -> None:
    # Meta-World 3.1.1 ignores reset(seed=); here it reseeds, and equals make_env(seed=).
    env = make_env("metaworld/reach-v3")
    first = _goals(env, 3, seed=3)
    np.testing.assert_array_equal(first, _goals(env, 3, seed=3))
    np.testing.assert_array_equal(first, _goals(make_env("metaworld/reach-v3", seed=3), 3))


def test_metaworld_declared_space_is_wrong_ours_is_right() -> None:
    raw = MetaWorldTask("metaworld/reach-v3")
    obs, _ = raw.reset(seed=0)
    stale = raw.sawyer.observation_space  # cached by Meta-World while the goal was hidden
    assert (stale.high[-3:] == 0).all() and not stale.contains(obs.astype(np.float64))
    for _ in range(20):
        assert raw.observation_space.contains(raw.reset()[0])


def test_num_goals_does_not_leak_into_metaworld_global() -> None:
    before = metaworld._N_GOALS
    env = make_env("metaworld/reach-v3", seed=0, num_goals=3)
    goals = _goals(env, 15)
    assert metaworld._N_GOALS == before
    assert len(np.unique(goals, axis=0)) <= 3
    np.testing.assert_array_equal(goals, _goals(make_env("metaworld/reach-v3", seed=0, num_goals=3), 15))


def test_stock_mt1_num_goals_leaks() -> None:
    before = metaworld._N_GOALS
    try:
        gym.make("Meta-World/MT1", env_name="reach-v3", num_goals=3)
        assert metaworld._N_GOALS == 3  # the trap: every later MT1 env gets 3 goals
    finally:
        metaworld._N_GOALS = before


def test_time_limit_truncates_before_metaworld_raises() -> None:
    env = make_env("metaworld/reach-v3", seed=0, max_episode_steps=505)
    env.reset()
    still = np.zeros(4, dtype=np.float32)
    for t in range(1, 506):
        _, _, terminated, truncated, info = env.step(still)  # Meta-World raises at step 501
        if terminated:
            pytest.skip("the goal was reached without moving")
        assert truncated == (t == 505)
    assert info["r2"]["success"] is False


def test_default_limit_truncates_at_episode_limit() -> None:
    env = make_env("metaworld/drawer-close-v3", seed=1)
    env.reset()
    steps = 0
    truncated = terminated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.zeros(4, dtype=np.float32))
        steps += 1
    assert truncated and not terminated and steps == episode_limit("metaworld/drawer-close-v3") == 150


def test_sweep_into_success_does_not_persist_so_episode_ends_on_it() -> None:
    raw, expert = MetaWorldTask("metaworld/sweep-into-v3"), for_task("metaworld/sweep-into-v3")
    obs, _ = raw.reset(seed=0)
    flags = []
    for _ in range(150):
        obs, _, _, _, info = raw.step(expert(obs))
        flags.append(bool(info["success"]))
    first = flags.index(True)
    assert not all(flags[first:]), "Meta-World kept success; the trap is gone"

    env = make_env("metaworld/sweep-into-v3")
    obs, _ = env.reset(seed=0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(expert(obs))
        steps += 1
    assert terminated and steps == first + 1 and reward == 100.0 and info["r2"]["length"] == first + 1


def test_unknown_task_lists_close_matches_first() -> None:
    with pytest.raises(InvalidParameterError, match=r"closest: metaworld/reach-v3.*valid tasks: metaworld/assembly"):
        make_env("metaworld/rech-v3")
    with pytest.raises(InvalidParameterError, match="unknown task"):
        resolve_task(3)
    assert resolve_task("reach-v3") == "metaworld/reach-v3"


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"colour": 1}, "unknown option"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"num_goals": 0}, "num_goals"),
    ],
)
def test_bad_options(options: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        make_env("metaworld/reach-v3", **options)


def test_wrapper_options_pass_through() -> None:
    env = make_env("metaworld/reach-v3", seed=0, success_reward=10.0, horizon=3, gamma=0.9)
    assert env.success_reward == 10.0 and env.horizon == 3


def test_import_r2wrap_without_metaworld() -> None:
    code = (
        "import sys; sys.modules['metaworld'] = None\n"
        "import r2wrap, r2wrap.tasks, r2wrap.experts, r2wrap.datasets\n"
        "assert 'r2wrap/MetaWorld-reach-v3' in __import__('gymnasium').registry\n"
        "try:\n    r2wrap.make_env('metaworld/reach-v3')\n"
        "except r2wrap.DependencyNotInstalled as e:\n    print('hint:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'pip install "r2wrap[metaworld]"' in out.stdout


def test_suites_dispatch_on_the_prefix() -> None:
    assert next(iter(SUITES)) == "metaworld" and set(TASKS) == {t for s in SUITES.values() for t in s.tasks}
    assert len(set(TASKS)) == len(TASKS)
    for task in TASKS:
        suite = suite_of(task)
        assert task.startswith(f"{suite.prefix}/") and gym_id(task).startswith(suite.gym_prefix)
        assert gym.spec(gym_id(task)).entry_point == suite.entry_point
        assert gym.spec(gym_id(task)).max_episode_steps == episode_limit(task)
    with pytest.raises(InvalidParameterError, match="unknown task 'nosuite/reach-v3'; closest: metaworld/reach-v3"):
        suite_of("nosuite/reach-v3")


def test_metaworld_spec_unchanged() -> None:
    # The shipped datasets store this spec; a change would change their metadata.json bytes.
    assert json.loads(gym.spec("r2wrap/MetaWorld-reach-v3").to_json()) == {
        "id": "r2wrap/MetaWorld-reach-v3",
        "entry_point": "r2wrap.tasks.metaworld_env:MetaWorldTask",
        "reward_threshold": None,
        "nondeterministic": False,
        "max_episode_steps": 150,
        "order_enforce": True,
        "disable_env_checker": False,
        "kwargs": {"task": "reach-v3"},
        "additional_wrappers": [],
        "vector_entry_point": None,
    }
