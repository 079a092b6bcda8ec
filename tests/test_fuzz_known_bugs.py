"""Bugs found by the fuzz and bad-input suites in code owned by others, pinned as strict xfails.

Each test passes once the bug is fixed, and then ``strict=True`` turns the xfail into a failure:
remove the marker then. The shrunk examples come from tests/test_fuzz_sb3.py and
tests/test_fuzz_bad_input.py.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

from r2wrap import (
    BonusAboveBoundError,
    BonusSchedule,
    EpisodeRelabeler,
    InvalidParameterError,
    RewardRelabelWrapper,
)
from r2wrap.sb3 import R2Callback, R2ReplayBuffer, add_demonstrations
from r2wrap.testing import RelabelAssertionError, TaggedEnv, assert_relabelled, make_tagged_vec_env
from r2wrap.transitions import Transitions


def small_sac(venv, **kwargs):
    return SAC("MlpPolicy", venv, learning_starts=10**6, policy_kwargs={"net_arch": [4]}, seed=0, **kwargs)


@pytest.mark.xfail(
    strict=True,
    raises=RelabelAssertionError,
    reason="R2ReplayBuffer.add marks a success with the schedule value after the records of lower sub-env "
    "indices of the same step, then refreshes only if the value differs from the last written one; when the "
    "step's records leave the value where it was, that episode keeps a stale bonus (r2wrap/sb3/buffer.py, add)",
)
def test_r2_replay_buffer_same_step_bonus_is_stale() -> None:
    # window 2. Step 3 leaves zeta = .5 (S, F). Step 4: env 0 fails (zeta 0, value 10), env 1's episode
    # succeeds and is marked with 10, then recorded (zeta .5, value 5 = the written value: no refresh).
    fns = [
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=None, max_episode_steps=1, env_id=0)),
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=2, max_episode_steps=5, env_id=1)),
    ]
    venv = DummyVecEnv(fns)
    kwargs = {"horizon": 1, "bonus": 10.0, "schedule_kwargs": {"window": 2, "decay": False}}
    model = small_sac(venv, buffer_size=200, replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=kwargs)
    model.learn(8)
    buf = model.replay_buffer
    assert buf.schedule.value == 5.0
    assert_relabelled(buf, env=venv, horizon=1, bonus=5.0)  # buffer[2, env 1] holds 10


@pytest.mark.xfail(
    strict=True,
    raises=RelabelAssertionError,
    reason="R2Callback._init_callback rebuilds the per-env row memory on every learn() call, so the steps an "
    "episode took before model.learn(..., reset_num_timesteps=False) never get the bonus when it succeeds "
    "after it (a resumed or chunked run; r2wrap/sb3/callback.py)",
)
def test_r2_callback_episode_across_two_learn_calls() -> None:
    venv = make_tagged_vec_env(1, success_at=7, max_episode_steps=10)
    model = small_sac(venv, buffer_size=100)
    callback = R2Callback(horizon=5, bonus=10.0, adaptive=False, decay=False)
    model.learn(5, callback=callback)
    model.learn(5, callback=callback, reset_num_timesteps=False)
    assert_relabelled(model.replay_buffer, env=venv, horizon=5, bonus=10.0)  # steps 1-4 of episode 0 lack b


def _demos() -> Transitions:
    ends = np.array([2, 1, 0])
    z = np.zeros((3, 2))
    return Transitions(z, np.zeros((3, 1)), np.array([0, 0, 100.0]), z, ends == 0, ends < 0, ends, ends >= 0, ends >= 0)


def _plain_buffer() -> ReplayBuffer:
    return ReplayBuffer(8, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)))


@pytest.mark.xfail(
    strict=True,
    raises=pytest.fail.Exception,
    reason="add_demonstrations checks a plain buffer's bonus with validate_bonus only, not against eq. (1) "
    "(every other entry point raises BonusAboveBoundError); b=80 > R/L=50 is written (r2wrap/sb3/demos.py)",
)
def test_add_demonstrations_refuses_bonus_above_bound() -> None:
    buf = _plain_buffer()
    with pytest.raises(BonusAboveBoundError, match="80.0"):
        add_demonstrations(buf, _demos(), horizon=2, bonus=80.0)
    assert buf.pos == 0


@pytest.mark.xfail(
    strict=True,
    raises=pytest.fail.Exception,
    reason="add_demonstrations computes the default bonus from `success_reward or 100.0`, so R=0.0 is silently "
    "taken as 100 instead of raising (r2wrap/sb3/demos.py)",
)
def test_add_demonstrations_refuses_zero_success_reward() -> None:
    buf = _plain_buffer()
    with pytest.raises(InvalidParameterError, match="Received 0.0"):
        add_demonstrations(buf, _demos(), horizon=2, success_reward=0.0)
    assert buf.pos == 0


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="add_demonstrations' non-finite reward error says neither where nor what: "
    "'demonstration rewards should be finite; nothing was written' (r2wrap/sb3/demos.py)",
)
def test_add_demonstrations_nan_message_names_the_value() -> None:
    t = _demos()
    bad = Transitions(t.observations, t.actions, np.array([0, np.nan, 100.0]), *list(vars(t).values())[3:])
    with pytest.raises(InvalidParameterError, match=r"`rewards`.*nan"):
        add_demonstrations(_plain_buffer(), bad, horizon=2, bonus=1.0)


@pytest.mark.xfail(
    strict=True,
    raises=InvalidParameterError,
    reason="validate_horizon / validate_bonus / validate_success_reward accept only Python int/float: "
    "np.int64(5) or np.float32(1.0) (from a config, an array, a sweep) is refused as invalid (r2wrap/bound.py)",
)
@pytest.mark.parametrize(
    "make",
    [
        lambda: EpisodeRelabeler(1, horizon=np.int64(5)),
        lambda: EpisodeRelabeler(1, bonus=np.float32(1.0)),
        lambda: EpisodeRelabeler(1, success_reward=np.float32(100.0)),
    ],
    ids=["horizon np.int64", "bonus np.float32", "success_reward np.float32"],
)
def test_numpy_scalars_are_accepted(make) -> None:
    make()


@pytest.mark.xfail(
    strict=True,
    raises=pytest.fail.Exception,
    reason="BonusSchedule validates gamma only when success_reward and horizon are given: "
    "BonusSchedule(5.0, gamma=1.5) is accepted silently (r2wrap/schedule.py)",
)
def test_bonus_schedule_refuses_bad_gamma_alone() -> None:
    with pytest.raises(InvalidParameterError, match="Received 1.5"):
        BonusSchedule(5.0, gamma=1.5)


@pytest.mark.xfail(
    strict=True,
    raises=pytest.fail.Exception,
    reason="R2Callback validates bonus and success_reward only in _init_callback (at learn()), not in __init__ "
    "as STYLE.md asks; the error then comes far from the line that caused it (r2wrap/sb3/callback.py)",
)
def test_r2_callback_validates_bonus_at_construction() -> None:
    with pytest.raises(InvalidParameterError, match="Received -1.0"):
        R2Callback(bonus=-1.0)
