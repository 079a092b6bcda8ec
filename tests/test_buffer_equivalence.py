"""The R² buffers store the same thing however the transitions reach them.

SB3's ``learn()`` with ``DummyVecEnv`` (observations cast to the space's float32) or
``SubprocVecEnv`` (the env's float64 handed on), and a loop of one's own handing float32 or float64
observations to ``add``: over random success patterns, episode limits, ring sizes (wrapping
mid-episode), ``learn()`` calls that reset the envs and ``buffer.reset()``, the rewards, dones,
timeouts, ``steps_to_end`` and observations agree row for row, and they are the R² truth.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from r2wrap.sb3 import R2DictReplayBuffer, R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.sb3.demo_mix import R2DemoMixReplayBuffer
from r2wrap.testing import assert_relabelled, tagged_envs
from tests._episode_runs import GAMMA, assert_same_contents, factories, run_loop, run_sb3, sac, stored, vec_env

OBS = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)
BONUS = 5.0
CLASSES = {"R2ReplayBuffer": R2ReplayBuffer, "R2NStepReplayBuffer": R2NStepReplayBuffer}
CLASSES["R2DemoMixReplayBuffer"] = R2DemoMixReplayBuffer

FUZZ = settings(deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])

success_steps = st.one_of(st.none(), st.integers(1, 5))
runs = st.fixed_dictionaries(
    {
        "patterns": st.lists(
            st.lists(st.one_of(st.none(), st.integers(1, 5)), min_size=1, max_size=3), min_size=1, max_size=2
        ),
        "limit": st.integers(2, 5),
        "rows": st.integers(2, 9),
        "first": st.integers(1, 8),
        "more": st.lists(
            st.tuples(st.integers(1, 8), st.sampled_from(["continue", "learn_reset", "buffer_reset"])), max_size=3
        ),
        "adaptive": st.booleans(),
        "horizon": st.integers(1, 3),
    }
)


def _options(run: dict[str, Any], name: str) -> dict[str, Any]:
    kw: dict[str, Any] = {
        "horizon": run["horizon"],
        "bonus": BONUS,
        "schedule_kwargs": {"adaptive": run["adaptive"], "decay": False, "window": 4},
    }
    if name == "R2NStepReplayBuffer":
        kw["n_steps"] = 2
    if name == "R2DemoMixReplayBuffer":
        kw["demo_fraction"] = 0.0
    return kw


def _chunks(run: dict[str, Any]) -> list[tuple[int, str]]:
    return [(run["first"], "continue"), *run["more"]]


def _by_hand(run: dict[str, Any], name: str, dtype: Any, cls: Any = None, key: str | None = None) -> Any:
    n_envs = len(run["patterns"])
    space: Any = OBS if key is None else gym.spaces.Dict({key: OBS})
    buf = (cls or CLASSES[name])(run["rows"] * n_envs, space, ACT, n_envs=n_envs, gamma=GAMMA, **_options(run, name))
    return run_loop(buf, run["patterns"], run["limit"], _chunks(run), dtype, key=key)


def _check_truth(buf: Any, run: dict[str, Any]) -> None:
    """The stored rewards against the slow reference (a fixed bonus: the schedule's value now, if adaptive)."""
    envs = tagged_envs([make().unwrapped for make in factories(run["patterns"], run["limit"])])
    assert_relabelled(buf, env=envs, horizon=run["horizon"], bonus=buf.schedule.value)


@settings(FUZZ, max_examples=40)
@given(run=runs, name=st.sampled_from(sorted(CLASSES)))
def test_stored_contents_do_not_depend_on_the_observation_dtype_or_the_vec_env(run: dict[str, Any], name: str) -> None:
    reference = _by_hand(run, name, np.float32)
    assert_same_contents(_by_hand(run, name, np.float64), reference, "float64 loop vs float32 loop")
    venv = vec_env(run["patterns"], run["limit"])
    model = sac(venv, CLASSES[name], run["rows"], **_options(run, name))
    assert_same_contents(run_sb3(model, _chunks(run)), reference, "DummyVecEnv vs float32 loop")
    _check_truth(reference, run)


@settings(FUZZ, max_examples=15)
@given(run=runs)
def test_dict_buffer_stores_the_same_for_float32_and_float64_observations(run: dict[str, Any]) -> None:
    reference = _by_hand(run, "R2ReplayBuffer", np.float32, R2DictReplayBuffer, key="obs")
    got = _by_hand(run, "R2ReplayBuffer", np.float64, R2DictReplayBuffer, key="obs")
    assert_same_contents(got, reference, "float64 loop vs float32 loop (dict)")
    as_dict, flat = stored(reference), stored(_by_hand(run, "R2ReplayBuffer", np.float32))
    for name, want in flat.items():  # the dict buffer's one key holds what the flat buffer does
        np.testing.assert_array_equal(as_dict.get(name, as_dict.get(f"{name}[obs]")), want, err_msg=name)


@pytest.mark.parametrize("name", sorted(CLASSES))
@settings(FUZZ, max_examples=6)
@given(run=runs)
def test_subproc_vecenv_stores_the_same_as_a_float64_loop(name: str, run: dict[str, Any]) -> None:
    venv = vec_env(run["patterns"], run["limit"], subproc=True)
    try:
        model = sac(venv, CLASSES[name], run["rows"], **_options(run, name))
        assert_same_contents(run_sb3(model, _chunks(run)), _by_hand(run, name, np.float64), "SubprocVecEnv vs loop")
    finally:
        venv.close()
