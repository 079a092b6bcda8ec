"""γ reaches a buffer as ``gamma=`` and is checked against the model's at learning start; nothing reads the stack."""

from __future__ import annotations

import re
import types
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import NStepReplayBuffer

import r2wrap
from r2wrap.baselines._buffers import NStepPairReplayBuffer, ReturnReplayBuffer
from r2wrap.sb3 import R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.sb3.demo_mix import DemoMixNStepReplayBuffer
from r2wrap.testing import TaggedEnv

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)
PACKAGE = Path(r2wrap.__file__).parent


def _outcome(build: Any) -> tuple[str, Any]:
    """What a constructor call gives: its γ and bonus, or the error it raises."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            buf = build()
        except Exception as exc:  # the outcome compared, whatever it is
            return "error", type(exc).__name__
    schedule = getattr(buf, "schedule", None)
    gammas = {k: getattr(buf, k, None) for k in ("bound_gamma", "gamma", "return_gamma")}
    return "built", (gammas, None if schedule is None else round(schedule.bonus, 6))


CALLS = {
    "R2ReplayBuffer": lambda: R2ReplayBuffer(10, OBS, ACT, horizon=2),
    "R2NStepReplayBuffer": lambda: R2NStepReplayBuffer(10, OBS, ACT, horizon=2, bonus=1.0, n_steps=3),
    "DemoMixNStepReplayBuffer": lambda: DemoMixNStepReplayBuffer(10, OBS, ACT, demo_fraction=0.0, n_steps=3),
    "NStepPairReplayBuffer": lambda: NStepPairReplayBuffer(10, OBS, ACT, n_steps=3),
    "ReturnReplayBuffer": lambda: ReturnReplayBuffer(10, OBS, ACT),
    "R2ReplayBuffer with gamma": lambda: R2ReplayBuffer(10, OBS, ACT, horizon=2, gamma=0.9),
}


@pytest.mark.parametrize("name", list(CALLS))
def test_equal_calls_give_equal_buffers_whoever_calls(name: str) -> None:
    call = CALLS[name]
    model = SAC("MlpPolicy", TaggedEnv(), gamma=0.5, policy_kwargs={"net_arch": [4]})
    model.build_here = types.MethodType(lambda self: call(), model)  # a call from inside a method of a SAC
    assert _outcome(model.build_here) == _outcome(call)


def test_no_code_reads_stack_frames() -> None:
    pattern = re.compile(r"_getframe|\.f_back|\.f_locals|inspect\.stack|inspect\.currentframe")
    found = [
        f"{path.relative_to(PACKAGE)}:{i}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if pattern.search(line)
    ]
    assert found == []


def test_missing_gamma_error_shows_the_replay_buffer_kwargs_to_write() -> None:
    from r2wrap.sb3 import MissingGammaError

    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=0.95)
    with pytest.raises(MissingGammaError) as info:
        SAC("MlpPolicy", env, gamma=0.95, replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs={"horizon": 3})
    message = str(info.value)
    assert "R2ReplayBuffer needs `gamma`" in message
    assert "replay_buffer_kwargs=dict(horizon=3, gamma=<the model's gamma>)" in message
    with pytest.raises(MissingGammaError, match=r"n-step discount.*dict\(horizon=5, bonus=1.0, n_steps=3, gamma="):
        R2NStepReplayBuffer(10, OBS, ACT, bonus=1.0, n_steps=3)


def _sac(model_gamma: float, buffer_class: Any, **rb: Any) -> SAC:
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=model_gamma)
    return SAC(
        "MlpPolicy",
        env,
        gamma=model_gamma,
        learning_starts=100,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=rb,
        seed=0,
    )


def test_learn_start_refuses_a_buffer_gamma_other_than_the_models() -> None:
    from r2wrap.sb3 import EpisodeCutCallback, GammaMismatchError, R2Callback, check_buffer_gamma

    model = _sac(0.95, R2ReplayBuffer, horizon=3, gamma=0.99)
    with pytest.raises(GammaMismatchError, match=r"R2ReplayBuffer\) holds bound_gamma=0\.99.*gamma=0\.95"):
        model.learn(1, callback=EpisodeCutCallback())
    plain = _sac(0.95, NStepReplayBuffer)  # SB3 gives a replay_buffer_class no gamma: its n-step default 0.99
    with pytest.raises(GammaMismatchError, match=r"NStepReplayBuffer\) holds gamma=0\.99"):
        plain.learn(1, callback=R2Callback(horizon=2))
    check_buffer_gamma(_sac(0.95, NStepReplayBuffer, gamma=0.95))  # the same gamma: fine
    check_buffer_gamma(_sac(0.95, R2ReplayBuffer, horizon=3, gamma=0.95))


def test_learn_start_checks_a_gamma_free_bonus_against_the_models_bound() -> None:
    from r2wrap.errors import BonusAboveBoundError
    from r2wrap.sb3 import EpisodeCutCallback

    model = _sac(0.95, R2ReplayBuffer, horizon=5, bonus=19.0)  # under R/L = 20, above 17.1 at gamma 0.95
    with pytest.raises(BonusAboveBoundError):
        model.learn(1, callback=EpisodeCutCallback())
    _sac(0.99, R2ReplayBuffer, horizon=5, bonus=19.0).learn(1, callback=EpisodeCutCallback())  # 19.4 at 0.99


def test_trainer_refuses_a_buffer_gamma_other_than_the_models(tmp_path: Path, monkeypatch: Any) -> None:
    from r2wrap.sb3 import GammaMismatchError
    from r2wrap.training import TrainConfig, train

    registry = __import__("r2wrap.baselines", fromlist=["build"])
    real_build = registry.build

    def build(method: str, env: Any, **kw: Any) -> Any:
        model, callbacks = real_build(method, env, **kw)
        model.replay_buffer.bound_gamma = 0.5  # a buffer built for another learner
        return model, callbacks

    monkeypatch.setattr(registry, "build", build)
    cfg = TrainConfig(
        task="r2wrap.testing.envs:TaggedEnv",
        method="r2",
        steps=4,
        seed=0,
        eval_every=1000,
        eval_episodes=1,
        checkpoint_every=1000,
        run_dir=str(tmp_path / "run"),
        hyper={"learning_starts": 100, "net_arch": [4], "buffer_size": 100},
        progress=False,
    )
    with pytest.raises(GammaMismatchError, match=r"bound_gamma=0\.5 but the model's gamma is 0\.95"):
        train(cfg)
