"""Scripted experts: every v3 task, actions clipped to [-1, 1], seeded noise."""

from __future__ import annotations

import numpy as np
import pytest

from r2wrap import InvalidParameterError
from r2wrap.tasks import METAWORLD, for_task, make_env
from r2wrap.tasks.metaworld.experts import Expert

policies = pytest.importorskip("metaworld.policies")
pytestmark = pytest.mark.filterwarnings("ignore:Constant")


@pytest.mark.parametrize("task", METAWORLD.tasks)
def test_every_task_has_an_expert(task: str) -> None:
    action = for_task(task)(np.zeros(39, dtype=np.float32))
    assert action.shape == (4,) and action.dtype == np.float32
    assert (np.abs(action) <= 1).all()


def test_raw_policy_leaves_action_space_expert_clips() -> None:
    env = make_env("metaworld/handle-pull-side-v3", seed=0)
    raw, expert = policies.ENV_POLICY_MAP["handle-pull-side-v3"](), for_task("metaworld/handle-pull-side-v3")
    obs, _ = env.reset()
    peak = 0.0
    for _ in range(30):
        peak = max(peak, float(np.abs(raw.get_action(obs)).max()))
        action = expert(obs)
        assert env.action_space.contains(action)
        np.testing.assert_array_equal(action, np.clip(raw.get_action(obs), -1, 1).astype(np.float32))
        obs, *_ = env.step(action)
    assert peak > 1.0, "Meta-World's policy stayed inside [-1, 1]; the trap is gone"


def test_noise_is_seeded_and_clipped() -> None:
    obs = make_env("metaworld/reach-v3", seed=0).reset()[0]
    a = [for_task("metaworld/reach-v3", noise=0.5, seed=1)(obs) for _ in range(2)]
    b = for_task("metaworld/reach-v3", noise=0.5, seed=1)
    np.testing.assert_array_equal(a[0], b(obs))
    assert not np.array_equal(b(obs), a[0])  # the stream moves on
    clean = for_task("metaworld/reach-v3")(obs)
    assert not np.array_equal(clean, a[0])
    loud = for_task("metaworld/reach-v3", noise=100.0, seed=0)
    assert all((np.abs(loud(obs)) <= 1).all() for _ in range(20))


def test_expert_solves_reach_within_the_limit() -> None:
    env, expert = make_env("metaworld/reach-v3", seed=0), for_task("metaworld/reach-v3")
    for _ in range(3):
        obs, _ = env.reset()
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert(obs))
        assert terminated and info["r2"]["success"]


@pytest.mark.parametrize(
    ("kwargs", "match"), [({"task": "metaworld/nope-v3"}, "unknown task"), ({"noise": -1}, "noise")]
)
def test_bad_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        Expert(**{"task": "metaworld/reach-v3", **kwargs})
