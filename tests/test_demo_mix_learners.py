"""The demo mix inside the comparison learners: SAC-Demo, SAC-fD, SAC-SAIL, RLPD; the BC learners' own demo buffer."""

from __future__ import annotations

import numpy as np
import pytest

import r2wrap
from r2wrap.baselines import build
from r2wrap.baselines._toy import toy_demos
from r2wrap.sb3.demo_mix import DemoMixMixin
from r2wrap.testing.envs import TaggedEnv

TINY = {"net_arch": [8], "batch_size": 16, "learning_starts": 40, "buffer_size": 60}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One torch thread, as ``r2wrap train`` uses: small nets on a shared CPU run fastest so."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _env():
    return r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8), gamma=0.95)


@pytest.mark.parametrize("method", ["demo", "fd", "sail", "rlpd"])
def test_demo_in_buffer_learners_mix_and_keep_the_demos_apart(method: str) -> None:
    demos = toy_demos(4, 5)
    hyper = {**TINY, "demo_fraction": 0.5, **({"n_critics": 3, "gradient_steps": 1} if method == "rlpd" else {})}
    model, _ = build(method, _env(), demos=demos, seed=0, hyper=hyper)
    buf = model.replay_buffer
    assert isinstance(buf, DemoMixMixin) and buf.demo_size() == 20
    model.learn(150)  # the online ring (60 rows) wraps
    assert buf.full and buf.demo_size() == 20
    np.testing.assert_array_equal(buf.demo_buffer.observations[:, 0], demos.observations)
    np.random.seed(0)
    batch = model._sample(16)
    assert len(batch.rewards) == 16
    demo_rows = (batch.observations[:, 2] == 0).numpy()  # toy demos carry 0 in column 2, TaggedEnv's obs its step
    assert demo_rows[8:].all()
    if method == "fd":
        assert batch.nstep is not None and len(batch.nstep.rewards) == 16  # both views of both parts
    if method == "sail":
        # the demos' returns-to-go were written in the store (not in the online ring): G = 100·0.95^(4 − step)
        store = buf.demo_buffer
        want = 100 * 0.95 ** (4 - demos.observations[:, 1])
        np.testing.assert_allclose(store.returns_base[:, 0], want, rtol=1e-6)
        assert batch.returns is not None and np.isfinite(batch.returns[8:].numpy()).all()
    if batch.is_demo is not None:
        assert batch.is_demo.flatten().tolist() == [False] * 8 + [True] * 8


def test_stir2_demo_buffer_survives_save_and_follows_the_loaded_schedule(tmp_path) -> None:
    from r2wrap.baselines import STIR2

    model, _ = build("stir2", _env(), demos=toy_demos(4, 5), seed=0, hyper={**TINY, "demo_batch_size": 8})
    model.learn(120)
    model.save(tmp_path / "m")
    loaded = STIR2.load(tmp_path / "m", env=_env())
    assert loaded.demo_buffer is not None and loaded.demo_buffer.size() == 20
    np.testing.assert_array_equal(loaded.demo_buffer.raw_rewards, model.demo_buffer.raw_rewards)
    assert loaded.demo_buffer.schedule is not loaded.replay_buffer.schedule  # a pickled copy, until sampled
    loaded.replay_buffer.schedule.record_many([True] * 30)  # the loaded model's own schedule moves
    loaded._sample_demos(4)
    assert loaded.demo_buffer.schedule is loaded.replay_buffer.schedule
    bonus_rows = loaded.demo_buffer.bonus_mask
    np.testing.assert_allclose(loaded.demo_buffer.rewards[bonus_rows], loaded.replay_buffer.schedule.value)
    loaded.learn(30, reset_num_timesteps=False)


def test_the_batched_layernorm_critic_is_n_separate_layernorm_critics() -> None:
    """Same function as SB3-style critics (Linear → LayerNorm → ReLU per hidden layer), weights copied over."""
    import gymnasium as gym
    import torch as th
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn

    from r2wrap.baselines.rlpd import LayerNormContinuousCritic

    obs_space, act_space = gym.spaces.Box(-1, 1, (3,)), gym.spaces.Box(-1, 1, (2,))
    th.manual_seed(0)
    critic = LayerNormContinuousCritic(obs_space, act_space, [6, 4], FlattenExtractor(obs_space), 3, n_critics=3)
    ens = list(critic.ensemble)
    with th.no_grad():
        for ln in (ens[1], ens[4]):  # non-trivial scales and shifts
            ln.weight.uniform_(0.5, 1.5)
            ln.bias.uniform_(-0.5, 0.5)
    obs, act = th.randn(7, 3), th.randn(7, 2)
    got = critic(obs, act)
    assert len(got) == 3
    for j in range(3):
        ref = nn.Sequential(
            nn.Linear(5, 6), nn.LayerNorm(6), nn.ReLU(), nn.Linear(6, 4), nn.LayerNorm(4), nn.ReLU(), nn.Linear(4, 1)
        )
        with th.no_grad():
            for k_ref, k_ens in ((0, 0), (3, 3), (6, 6)):
                ref[k_ref].weight.copy_(ens[k_ens].weight[j].T)
                ref[k_ref].bias.copy_(ens[k_ens].bias[j, 0])
            for k in (1, 4):
                ref[k].weight.copy_(ens[k].weight[j, 0])
                ref[k].bias.copy_(ens[k].bias[j, 0])
        th.testing.assert_close(got[j], ref(th.cat([obs, act], dim=1)))
    th.testing.assert_close(critic.q1_forward(obs, act), got[0])
    w = ens[0].weight
    assert not th.equal(w[0], w[1]) and w.abs().max() <= 1 / np.sqrt(5)  # own init per member, nn.Linear's bound


def test_td3_and_ddpg_take_the_layernorm_critic_and_the_mix(tmp_path) -> None:
    from stable_baselines3 import DDPG, TD3

    from r2wrap.baselines.rlpd import LayerNormContinuousCritic, LayerNormTD3Policy
    from r2wrap.sb3.demo_mix import DemoMixReplayBuffer

    for algo in (TD3, DDPG):
        model = algo(LayerNormTD3Policy, TaggedEnv(success_at=3, max_episode_steps=6), learning_starts=30,
                     batch_size=8, policy_kwargs={"net_arch": [8], "n_critics": 3},
                     replay_buffer_class=DemoMixReplayBuffer,
                     replay_buffer_kwargs={"demos": toy_demos(2, 3), "demo_options": {"relabel": False}},
                     seed=0)  # fmt: skip
        assert isinstance(model.critic, LayerNormContinuousCritic) and model.critic.n_critics == 3
        model.learn(80)
        model.save(tmp_path / algo.__name__)
        loaded = algo.load(tmp_path / algo.__name__, env=TaggedEnv(success_at=3, max_episode_steps=6))
        assert isinstance(loaded.critic, LayerNormContinuousCritic) and loaded.replay_buffer.demo_size() == 6
        for a, b in zip(model.critic.parameters(), loaded.critic.parameters(), strict=True):
            np.testing.assert_array_equal(a.detach().numpy(), b.detach().numpy())


def test_sail_store_grows_with_its_returns() -> None:
    from r2wrap.sb3 import add_demonstrations

    model, _ = build("sail", _env(), demos=toy_demos(2, 5), seed=0, hyper={**TINY, "demo_fraction": 0.5})
    add_demonstrations(model.replay_buffer, toy_demos(1, 3, reward=50.0), relabel=False)  # SAIL: raw rewards
    store = model.replay_buffer.demo_buffer
    assert store.buffer_size == 13 and model.replay_buffer.demo_size() == 13
    want = [100 * 0.95 ** (4 - k) for k in range(5)] * 2 + [50 * 0.95 ** (2 - k) for k in range(3)]
    np.testing.assert_allclose(store.returns_base[:, 0], want, rtol=1e-6)


def test_rlpd_on_r2_labels_uses_the_r2_buffer_and_its_schedule() -> None:
    from r2wrap.baselines import RLPD
    from r2wrap.sb3.demo_mix import R2DemoMixReplayBuffer

    demos = toy_demos(4, 5)
    small = {**TINY, "n_critics": 3, "gradient_steps": 1}
    raw, _ = build("rlpd", _env(), demos=demos, seed=0, hyper=small)
    labelled, _ = build("rlpd", _env(), demos=demos, seed=0, hyper={**small, "r2_labels": True, "bonus": 3.0})
    assert isinstance(labelled, RLPD) and labelled.target_critics == 2
    assert isinstance(labelled.replay_buffer, R2DemoMixReplayBuffer)
    assert not isinstance(raw.replay_buffer, R2DemoMixReplayBuffer)
    store = labelled.replay_buffer.demo_buffer
    # R²'s labels on the demos: the last 5 non-final transitions of each 5-step demo get the bonus (3),
    # the final one R; the raw store keeps the env's 0 / R
    rewards = store.rewards[: store.size(), 0]
    assert sorted(set(np.round(rewards, 4).tolist())) == [3.0, 100.0]
    raw_rewards = raw.replay_buffer.demo_buffer.rewards[:20, 0]
    assert sorted(set(raw_rewards.tolist())) == [0.0, 100.0]
    labelled.learn(60)


def test_rlpd_refuses_r2_options_without_r2_labels() -> None:
    from r2wrap.errors import InvalidParameterError

    with pytest.raises(
        InvalidParameterError, match=r"\['bonus'\] are R²'s options; method 'rlpd' uses them only with r2_labels=true"
    ):
        build("rlpd", _env(), demos=toy_demos(4, 5), seed=0, hyper={**TINY, "bonus": 3.0})
    with pytest.raises(InvalidParameterError, match="`r2_labels` should be true or false. Received 'yes'"):
        build("rlpd", _env(), demos=toy_demos(4, 5), seed=0, hyper={**TINY, "r2_labels": "yes"})
