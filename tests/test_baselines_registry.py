"""build()/defaults(): every method trains a few hundred steps, saves and loads; bad input is refused."""

from __future__ import annotations

import time

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import r2wrap
from r2wrap.baselines import METHODS, build, defaults
from r2wrap.baselines._toy import toy_demos
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.testing.envs import TaggedEnv

TINY = dict(net_arch=[8], batch_size=16, demo_batch_size=8, learning_starts=50, buffer_size=2000)


def _env(n_envs: int = 1):
    def make(e: int):
        return lambda: r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8, env_id=e))

    return DummyVecEnv([make(e) for e in range(n_envs)])


def _hyper(method: str) -> dict:
    keys = set(defaults(method))
    return {k: v for k, v in TINY.items() if k in keys}


@pytest.mark.parametrize("method", METHODS)
def test_each_method_trains_saves_and_loads_with_two_envs(method: str, tmp_path) -> None:
    """n_envs = 2 here; tests/test_baselines_metaworld.py runs every method with one env."""
    n_envs = 2
    env = _env(n_envs)
    demos = None if method == "sac" else toy_demos(episodes=4, length=5)
    model, callbacks = build(method, env, demos=demos, seed=0, hyper=_hyper(method))
    t0 = time.perf_counter()
    model.learn(300 if n_envs == 1 else 150, callback=callbacks)
    assert time.perf_counter() - t0 < 20
    if method != "bconly":
        assert model.replay_buffer.size() > 0
    model.save(tmp_path / "m")
    loaded = type(model).load(tmp_path / "m", env=env)
    obs = env.reset()
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    for key in ("lambda_n", "lambda_bc", "q_filter", "sail_alpha", "sail_clip"):
        if hasattr(model, key):
            assert getattr(loaded, key) == getattr(model, key)
    if hasattr(loaded, "demo_buffer"):
        assert loaded.demo_buffer is None  # not saved: write the demos again to go on
        loaded.add_demonstrations(demos)
    loaded.learn(20, reset_num_timesteps=False)


def test_extra_losses_are_logged(tmp_path) -> None:
    from stable_baselines3.common.logger import configure

    model, _ = build("stir2", _env(), demos=toy_demos(4, 5), seed=0, hyper={**_hyper("stir2"), "q_filter": True})
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(120)
    model.logger.dump(model.num_timesteps)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("train/bc_loss", "train/q_filter_pass", "train/sail_bonus", "train/nstep_loss", "train/critic_loss"):
        assert key in header


def test_bconly_takes_no_env_step() -> None:
    model, _ = build("bconly", _env(), demos=toy_demos(4, 5), seed=0, hyper={"net_arch": [8], "bc_updates": 30})
    model.learn(1000)
    assert model.num_timesteps == 30 and model.replay_buffer.size() == 0


def test_r2_and_stir2_label_demos_and_demo_does_not() -> None:
    demos = toy_demos(2, 6)
    r2, _ = build("r2", _env(), demos=demos, seed=0, hyper={"net_arch": [8]})
    assert (r2.replay_buffer.rewards[:12, 0] > 0).sum() == 2 * 6  # 5 bonus steps + the success step each
    st, _ = build("stir2", _env(), demos=demos, seed=0, hyper={"net_arch": [8]})
    np.testing.assert_allclose(st.demo_buffer.rewards[:12, 0], r2.replay_buffer.rewards[:12, 0])
    for method in ("demo", "fd", "sail", "bc"):
        model, _ = build(method, _env(), demos=demos, seed=0, hyper={"net_arch": [8]})
        buf = getattr(model, "demo_buffer", None) or model.replay_buffer
        np.testing.assert_array_equal(buf.rewards[:12, 0], demos.rewards)


def test_defaults_are_the_authors() -> None:
    d = defaults("stir2")
    assert (d["batch_size"], d["gamma"], d["tau"], d["buffer_size"], d["learning_starts"]) == (
        64,
        0.95,
        0.005,
        100_000,
        1000,
    )
    assert (d["lambda_bc"], d["q_filter"], d["lambda_n"], d["sail_alpha"], d["sail_clip"]) == (
        2.0,
        False,
        1.0,
        0.9,
        1.0,
    )
    assert defaults("bc")["q_filter"] is False
    d["gamma"] = 0.5
    assert defaults("stir2")["gamma"] == 0.95  # a copy


@pytest.mark.parametrize(
    ("method", "hyper", "match"),
    [
        ("ddpg", {}, r"`method` should be one of \('sac', 'demo'"),
        ("bc", {"lambda_bc": -2.0}, "`lambda_bc` should be a finite number >= 0. Received -2.0"),
        ("fd", {"lambda_n": -1}, "`lambda_n`"),
        ("sail", {"sail_alpha": -0.1}, "`sail_alpha`"),
        ("stir2", {"sail_clip": float("nan")}, "`sail_clip`"),
        ("fd", {"n_steps": 0}, "`n_steps` should be an integer >= 1"),
        ("sac", {"lambda_bc": 2.0}, r"does not know: \['lambda_bc'\]. Valid keys"),
    ],
)
def test_bad_input_is_refused_by_name(method, hyper, match) -> None:
    with pytest.raises(InvalidParameterError, match=match):
        build(method, _env(), demos=toy_demos(), seed=0, hyper=hyper)


def test_demos_needed_and_shapes_checked() -> None:
    with pytest.raises(InvalidParameterError, match="needs demonstrations"):
        build("bc", _env(), demos=None, seed=0, hyper={})
    with pytest.raises(SpaceMismatchError, match=r"shape \(5,\), the env's \(3,\)"):
        build("demo", _env(), demos=toy_demos(obs_dim=5), seed=0, hyper={})
    with pytest.warns(UserWarning, match="ignored"):
        build("sac", _env(), demos=toy_demos(), seed=0, hyper={"net_arch": [8]})


def test_labelled_demos_are_written_from_their_raw_rewards() -> None:
    """Transitions that already carry R² labels (raw_rewards set) are not labelled twice, nor kept by demo."""
    from dataclasses import replace

    raw = toy_demos(2, 6)
    labelled = replace(raw, rewards=np.where(raw.steps_to_end >= 1, 17.1, raw.rewards), raw_rewards=raw.rewards)
    for method in ("demo", "r2"):
        a, _ = build(method, _env(), demos=raw, seed=0, hyper={"net_arch": [8]})
        b, _ = build(method, _env(), demos=labelled, seed=0, hyper={"net_arch": [8]})
        np.testing.assert_array_equal(a.replay_buffer.rewards[:12], b.replay_buffer.rewards[:12])
