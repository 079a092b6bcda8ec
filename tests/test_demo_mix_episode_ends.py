"""The plain demo-mixing buffers: an episode abandoned by a reset is a cut there too."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from stable_baselines3 import SAC

import r2wrap
from r2wrap.sb3 import EpisodeCutCallback
from r2wrap.sb3.demo_mix import DemoMixNStepReplayBuffer, DemoMixReplayBuffer
from r2wrap.testing import TaggedEnv

GAMMA = 0.9


def _model(buffer_class: Any, **kw: Any) -> SAC:
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=10), gamma=GAMMA)
    return SAC(
        "MlpPolicy",
        env,
        gamma=GAMMA,
        learning_starts=10**6,
        buffer_size=100,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs={"demo_fraction": 0.0, **kw},
        seed=0,
    )


@pytest.mark.parametrize("buffer_class", [DemoMixReplayBuffer, DemoMixNStepReplayBuffer])
def test_second_learn_that_resets_cuts_the_abandoned_episode(buffer_class: Any) -> None:
    kw = {"n_steps": 5, "gamma": GAMMA} if buffer_class is DemoMixNStepReplayBuffer else {}
    model = _model(buffer_class, **kw)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, callback=EpisodeCutCallback())  # resets the envs: episode 0 is abandoned after 2 steps
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.observations[:6, 0, 1], [0, 0, 1, 1, 1, 1])  # episode tags
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 1  # the abandoned end reads as a timeout
    assert buf.dones[0, 0] == 0 and buf.timeouts[5, 0] == 0 and buf.dones[5, 0] == 1  # the real end stays
    if buffer_class is DemoMixNStepReplayBuffer:
        s = buf._get_samples(np.array([0]))
        assert s.rewards.item() == 0.0  # no γ^k·100 from the next episode's success
        assert s.discounts.item() == pytest.approx(GAMMA**2)


def test_learn_that_continues_keeps_the_episode() -> None:
    model = _model(DemoMixReplayBuffer)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, reset_num_timesteps=False, callback=EpisodeCutCallback())
    assert model.replay_buffer.timeouts[:6, 0].sum() == 0
