"""The default bonus follows the learner's γ; the undiscounted bound is never used silently."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC

import r2wrap
from r2wrap.errors import UndiscountedBoundWarning
from r2wrap.sb3 import (
    EpisodeCutCallback,
    GammaMismatchError,
    MissingGammaError,
    R2NStepReplayBuffer,
    R2ReplayBuffer,
    add_demonstrations,
)
from r2wrap.testing.envs import TaggedEnv

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)


def sac(model_gamma: float, buffer_class: type, **rb_kwargs: object) -> SAC:
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=model_gamma)
    return SAC(
        "MlpPolicy",
        env,
        gamma=model_gamma,
        learning_starts=100,
        buffer_size=100,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs={"horizon": 5, **rb_kwargs},
        seed=0,
    )


@pytest.mark.parametrize("gamma", [0.99, 0.95])
def test_r2_buffer_built_by_sb3_takes_the_gamma_handed_over(gamma: float) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        model = sac(gamma, R2ReplayBuffer, gamma=gamma)
    assert model.replay_buffer.schedule.bonus == pytest.approx(r2wrap.max_bonus(100.0, 5, gamma))
    assert model.replay_buffer.schedule.bonus < 20.0


def test_r2_buffer_built_by_sb3_without_gamma_is_refused_with_the_kwargs_to_write() -> None:
    with pytest.raises(MissingGammaError, match=r"replay_buffer_kwargs=dict\(horizon=5, gamma="):
        sac(0.95, R2ReplayBuffer)


def test_r2_nstep_buffer_discounts_with_the_models_gamma() -> None:
    model = sac(0.95, R2NStepReplayBuffer, n_steps=3, gamma=0.95)
    buf = model.replay_buffer
    assert buf.gamma == 0.95  # not SB3's n-step default 0.99
    assert buf.schedule.bonus == pytest.approx(r2wrap.max_bonus(100.0, 5, 0.95))
    with pytest.raises(MissingGammaError, match="n-step discount"):
        sac(0.95, R2NStepReplayBuffer, n_steps=3, bonus=1.0)  # an explicit bonus leaves the discount unknown


def test_r2_buffer_gamma_other_than_the_models_is_refused() -> None:
    model = sac(0.95, R2ReplayBuffer, **{"gamma": 0.99})
    with pytest.raises(GammaMismatchError, match=r"gamma=0\.99.*model's gamma is 0\.95.*gamma=0\.95"):
        model.learn(1, callback=EpisodeCutCallback())


def test_r2_buffer_built_by_hand_without_gamma_is_refused() -> None:
    with pytest.raises(MissingGammaError, match=r"R2ReplayBuffer needs `gamma`"):
        R2ReplayBuffer(10, OBS, ACT, horizon=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        assert R2ReplayBuffer(10, OBS, ACT, horizon=5, gamma=0.95).schedule.bonus == pytest.approx(17.1, abs=0.01)
        R2ReplayBuffer(10, OBS, ACT, horizon=5, bonus=3.0)  # an explicit bonus needs no gamma


def test_free_functions_warn_without_gamma() -> None:
    from tests.test_sb3_demos import make_demos

    t = make_demos([4])
    buf = __import__("stable_baselines3").common.buffers.ReplayBuffer(10, OBS, gym.spaces.Box(-1, 1, (2,)))
    with pytest.warns(UndiscountedBoundWarning, match="add_demonstrations"):
        add_demonstrations(buf, t, horizon=2)
    with pytest.warns(UndiscountedBoundWarning, match="EpisodeRelabeler"):
        r2wrap.EpisodeRelabeler(1, horizon=5)
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=2))
    env.reset(seed=0)
    with pytest.warns(UndiscountedBoundWarning, match="RewardRelabelWrapper"):
        for _ in range(2):
            env.step(env.action_space.sample())
    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        add_demonstrations(buf, t, horizon=2, gamma=0.95)
        r2wrap.EpisodeRelabeler(1, horizon=5, gamma=1.0)  # gamma=1 asks for the undiscounted bound on purpose
        add_demonstrations(buf, t, horizon=2, relabel=False)  # no bonus, no bound


def test_to_transitions_warns_without_gamma(r2_minari_path: object) -> None:
    ds = r2wrap.datasets.load("r2wrap/metaworld-reach-v3/expert-v0")
    with pytest.warns(UndiscountedBoundWarning, match="to_transitions"):
        t = r2wrap.datasets.to_transitions(ds, horizon=5)
    assert t.rewards.max() == 100.0 and np.isclose(t.rewards, 20.0).any()
    with warnings.catch_warnings():
        warnings.simplefilter("error", UndiscountedBoundWarning)
        r2wrap.datasets.to_transitions(ds, horizon=5, gamma=0.95)
        r2wrap.datasets.to_transitions(ds, bonus=0)
