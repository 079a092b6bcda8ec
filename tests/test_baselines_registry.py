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


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One torch thread, as ``r2wrap train`` uses: small nets on a shared CPU run fastest so."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _env(n_envs: int = 1):
    def make(e: int):
        return lambda: r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8, env_id=e))

    return DummyVecEnv([make(e) for e in range(n_envs)])


def _hyper(method: str) -> dict:
    keys = set(defaults(method))
    small = {"gradient_steps": 1, "n_critics": 3} if method == "rlpd" else {}  # the recipe's cost, kept small
    return {**{k: v for k, v in TINY.items() if k in keys}, **small}


def _demo_store(model):
    """Where a built model keeps its demonstrations: its own demo buffer, the mix buffer's store, or the buffer."""
    return (
        getattr(model, "demo_buffer", None) or getattr(model.replay_buffer, "demo_buffer", None) or model.replay_buffer
    )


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
    if demos is not None:  # model.save keeps the demos, for every learner
        a, b = _demo_store(model), _demo_store(loaded)
        assert b is not loaded.replay_buffer or method in ("demo", "fd", "sail")  # those: demos in the main buffer
        if b is not loaded.replay_buffer:
            assert b.size() == a.size() > 0
            # R² stores: the bonus follows each model's own schedule (a loaded model's starts afresh)
            for key in ("observations", "actions", "raw_rewards" if hasattr(a, "raw_rewards") else "rewards", "dones"):
                np.testing.assert_array_equal(getattr(b, key), getattr(a, key))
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
    assert (_demo_store(r2).rewards[:12, 0] > 0).sum() == 2 * 6  # 5 bonus steps + the success step each
    r2_flat, _ = build("r2", _env(), demos=demos, seed=0, hyper={"net_arch": [8], "demo_fraction": 0})
    np.testing.assert_array_equal(r2_flat.replay_buffer.rewards[:12, 0], _demo_store(r2).rewards[:12, 0])
    st, _ = build("stir2", _env(), demos=demos, seed=0, hyper={"net_arch": [8]})
    np.testing.assert_allclose(st.demo_buffer.rewards[:12, 0], _demo_store(r2).rewards[:12, 0])
    for method in ("demo", "fd", "sail", "bc", "rlpd"):
        for fraction in (0.0, 0.5):
            hyper = {"net_arch": [8]} if method == "bc" else {"net_arch": [8], "demo_fraction": fraction}
            model, _ = build(method, _env(), demos=demos, seed=0, hyper=hyper)
            np.testing.assert_array_equal(_demo_store(model).rewards[:12, 0], demos.rewards)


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
        ("r2", {"demo_fraction": 1.5}, r"`demo_fraction` should be a number in \[0, 1\]. Received 1.5"),
        ("demo", {"demo_fraction": -0.1}, r"`demo_fraction` should be a number in \[0, 1\]. Received -0.1"),
        ("r2", {"demo_fraction": True}, "`demo_fraction` should be a number"),
        ("r2", {"demo_fraction": None}, r"None only for \['bc', 'bconly', 'stir2'\]"),
        ("sac", {"demo_fraction": 0.5}, "method 'sac' learns without demonstrations"),
        ("bc", {"demo_fraction": 2}, "`demo_fraction` should be a number in"),
        ("r2", {"critic_layer_norm": "yes"}, "`critic_layer_norm` should be true or false. Received 'yes'"),
        ("fd", {"n_critics": 0}, "`n_critics` should be an integer >= 1. Received 0"),
        ("sail", {"gradient_steps": 0}, "`gradient_steps` should be an integer >= 1"),
        ("stir2", {"learning_rate": -5e-3}, "`learning_rate` should be a finite number > 0"),
        ("rlpd", {"target_critics": 11}, r"`target_critics` should be None or an integer in \[1, n_critics=10\]"),
        ("rlpd", {"target_critics": 0}, "`target_critics`"),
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
        np.testing.assert_array_equal(_demo_store(a).rewards[:12], _demo_store(b).rewards[:12])


RECIPE = ("demo_fraction", "critic_layer_norm", "n_critics", "gradient_steps", "learning_rate")


def test_every_method_takes_the_recipe_settings_each_its_own_key() -> None:
    for method in METHODS:
        d = defaults(method)
        assert all(key in d for key in RECIPE), method
        # the default recipe ("best") gives r2 a LayerNorm critic; the paper's has none
        expected = {"rlpd": (10, True), "r2": (2, True)}.get(method, (2, False))
        assert (d["n_critics"], d["critic_layer_norm"]) == expected, method
        paper = defaults(method, recipe="paper")
        assert (paper["n_critics"], paper["critic_layer_norm"]) == ((10, True) if method == "rlpd" else (2, False))
    assert defaults("r2")["demo_fraction"] == 0.5 and defaults("rlpd")["gradient_steps"] == 2
    assert [defaults(m)["demo_fraction"] for m in ("sac", "demo", "fd", "sail")] == [0.0] * 4


def test_recipe_settings_reach_the_model() -> None:
    from stable_baselines3.common.buffers import ReplayBuffer
    from torch import nn

    from r2wrap.baselines.rlpd import EnsembleLayerNorm, LayerNormContinuousCritic
    from r2wrap.sb3.demo_mix import DemoMixMixin

    hyper = {"net_arch": [8], "critic_layer_norm": True, "n_critics": 3, "gradient_steps": 4, "learning_rate": 5e-3}
    for method in ("sac", "demo", "fd", "sail", "r2", "bc", "stir2", "rlpd"):
        model, _ = build(method, _env(), demos=None if method == "sac" else toy_demos(2, 5), seed=0, hyper=hyper)
        assert model.critic.n_critics == 3 and model.gradient_steps == 4 and model.learning_rate == 5e-3
        assert isinstance(model.critic, LayerNormContinuousCritic), method
        assert isinstance(model.critic_target, LayerNormContinuousCritic), method
        assert not any(isinstance(m, nn.LayerNorm | EnsembleLayerNorm) for m in model.actor.modules())
        mixed = isinstance(model.replay_buffer, DemoMixMixin)
        assert mixed == (method in ("r2", "rlpd")), method  # the others keep demo_fraction 0 / their own batch
    plain, _ = build("demo", _env(), demos=toy_demos(2, 5), seed=0, hyper={"net_arch": [8]})
    assert type(plain.replay_buffer) is ReplayBuffer and plain.critic.n_critics == 2
    assert type(plain.critic).__name__ == "ContinuousCritic"  # SB3's own


def test_r2_without_demos_and_an_explicit_fraction_without_demos() -> None:
    from r2wrap.sb3 import R2ReplayBuffer

    model, _ = build("r2", _env(), demos=None, seed=0, hyper={"net_arch": [8]})  # the default fraction: no mix
    assert type(model.replay_buffer) is R2ReplayBuffer
    for method in ("r2", "fd"):
        with pytest.raises(InvalidParameterError, match="pass demonstrations .* or set demo_fraction=0"):
            build(method, _env(), demos=None, seed=0, hyper={"net_arch": [8], "demo_fraction": 0.5})


def test_r2_with_demo_fraction_zero_is_the_previous_r2_exactly() -> None:
    """demo_fraction=0: SAC + R2ReplayBuffer with the demos in it, as before the demo mix, update for update."""
    import torch as th
    from stable_baselines3 import SAC

    from r2wrap.sb3 import R2ReplayBuffer, add_demonstrations

    demos = toy_demos(3, 5)
    hyper = {"net_arch": [8], "learning_starts": 30, "batch_size": 16}
    # the paper's recipe: no LayerNorm in the critic, SB3's own MlpPolicy
    new, _ = build("r2", _env(), demos=demos, seed=4, hyper={**hyper, "demo_fraction": 0}, recipe="paper")
    new.learn(90)  # before the next model reseeds the global generators
    d = defaults("r2", recipe="paper")
    rb = dict(horizon=5, bonus=None, success_reward=100.0, mode="add", gamma=0.95,
              schedule_kwargs={"adaptive": True, "decay": True})  # fmt: skip
    old = SAC("MlpPolicy", _env(), learning_rate=d["learning_rate"], buffer_size=d["buffer_size"], learning_starts=30,
              batch_size=16, tau=d["tau"], gamma=0.95, train_freq=1, gradient_steps=1, ent_coef="auto_0.2",
              policy_kwargs={"net_arch": [8], "n_critics": 2, "optimizer_kwargs": {"weight_decay": 1e-4}},
              replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=rb, seed=4)  # fmt: skip
    add_demonstrations(old.replay_buffer, demos, horizon=5, relabel=True)
    old.learn(90)
    for a, b in zip(new.policy.parameters(), old.policy.parameters(), strict=True):
        th.testing.assert_close(a, b)
    np.testing.assert_array_equal(new.replay_buffer.rewards, old.replay_buffer.rewards)


def test_bc_demo_fraction_splits_one_batch() -> None:
    model, _ = build("bc", _env(), demos=toy_demos(2, 5), seed=0, hyper={"net_arch": [8], "demo_fraction": 0.25})
    model.learn(60)
    np.random.seed(0)
    batch = model._sample(16)
    assert len(batch.rewards) == 16 and int(batch.is_demo.sum()) == 4
    default, _ = build("bc", _env(), demos=toy_demos(2, 5), seed=0, hyper={"net_arch": [8], "batch_size": 16})
    default.learn(60)
    batch = default._sample(16)
    assert len(batch.rewards) == 16 + 64 and int(batch.is_demo.sum()) == 64  # None: batch_size + demo_batch_size
