"""TD3 learns a Meta-World task with the demo mix and R² (slow: a real learning check)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

pytest.importorskip("metaworld")

from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise

from r2wrap.datasets import load, to_transitions
from r2wrap.sb3.demo_mix import R2DemoMixReplayBuffer
from r2wrap.tasks import make_env
from r2wrap.training.evaluation import evaluate_success


@pytest.mark.slow
def test_td3_with_the_demo_mix_learns_button_press() -> None:
    """Measured at commit 47f2bbb (examples/td3_demo_mix.py, seed 0): 0.00 / 0.08 / 1.00 at 2k / 4k / 6k
    steps, about 90 s on one core of a 2-core x86 CPU; with demo_fraction=0 the same run ends at 0.60."""
    import torch

    warnings.filterwarnings("ignore")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as r2wrap train and the example: small nets train fastest on one thread
    try:
        rate = _train_and_evaluate()
    finally:
        torch.set_num_threads(threads)
    assert rate >= 0.5, rate


def _train_and_evaluate() -> float:
    demos = to_transitions(load("r2wrap/metaworld-button-press-v3/expert-v0"), bonus=0)
    env = make_env("metaworld/button-press-v3", seed=0)
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-3,
        learning_starts=1000,
        batch_size=64,
        gamma=0.95,
        action_noise=NormalActionNoise(np.zeros(4), 0.1 * np.ones(4)),
        policy_kwargs={"net_arch": [64, 64]},
        replay_buffer_class=R2DemoMixReplayBuffer,
        replay_buffer_kwargs={"demo_fraction": 0.5, "demos": demos, "horizon": 5, "gamma": 0.95},
        seed=0,
    )
    model.learn(6000)
    r = evaluate_success(
        lambda obs: model.predict(obs, deterministic=True)[0], make_env("metaworld/button-press-v3", seed=1_000_000), 20
    )
    return float(r["success_rate"])
