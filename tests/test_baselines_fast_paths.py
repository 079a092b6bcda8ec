"""HookedSAC's faster forms of SB3's computations give SB3's values bit for bit (and the one loop's order).

Each fast path is checked against the computation it replaces, on the same inputs and torch seed:
the action sampling without distribution objects, the critic targets' values in one pass, the
stacked loss of many critics, the entropy coefficient's gradient without autograd, the foreach
Polyak update, the actor loss without the critic's weight gradients, the flat training-mode pass,
RLPD's target over the drawn critics only, and the order of critic and actor updates.
"""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import SACPolicy
from torch import nn
from torch.nn import functional as F

from r2wrap.baselines import RLPD, STIR2
from r2wrap.baselines._fast import flat_training_mode, sac_training_mode, sample_actions
from r2wrap.baselines._sac import Batch, HookedSAC, td_loss
from r2wrap.baselines._toy import toy_demos
from r2wrap.baselines.rlpd import LayerNormContinuousCritic, LayerNormSACPolicy
from r2wrap.testing.envs import TaggedEnv

OBS = gym.spaces.Box(-np.inf, np.inf, (5,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)


def _env(**kw):
    env = TaggedEnv(obs_dim=5, **kw)
    env.action_space = ACT
    return env


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


@pytest.mark.parametrize("rows", [1, 7, 16, 64])
def test_sample_actions_is_sb3s_sampling_values_and_gradients(rows: int) -> None:
    actor = SAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8, 8]), seed=0).actor
    obs = th.randn(rows, 5)
    out = []
    for sample in (actor.action_log_prob, lambda o: sample_actions(actor, o)):
        th.manual_seed(3)
        actions, log_prob = sample(obs)
        actor.zero_grad()
        (actions.sum() + log_prob.sum()).backward()
        out.append((actions, log_prob, [p.grad.clone() for p in actor.parameters()], th.rand(1)))
    (a, lp, g, after), (b, lq, h, after2) = out
    assert th.equal(a, b) and th.equal(lp, lq) and th.equal(after, after2)  # same draws from the generator
    assert all(th.equal(x, y) for x, y in zip(g, h, strict=True))


def test_sample_actions_refuses_invalid_parameters_as_torch_does(monkeypatch: pytest.MonkeyPatch) -> None:
    # torch validates a distribution's parameters unless someone turned that off for the process
    # (TorchRL's modules do, on import): this test asks for torch's default.
    monkeypatch.setattr(th.distributions.Distribution, "_validate_args", True)
    actor = SAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8]), seed=0).actor
    with th.no_grad():
        actor.mu.bias.fill_(float("nan"))
    with pytest.raises(ValueError, match="loc"):
        actor.action_log_prob(th.zeros(2, 5))
    with pytest.raises(ValueError, match="loc"):
        sample_actions(actor, th.zeros(2, 5))


def test_sample_actions_calls_any_other_actor() -> None:
    class Stub:
        def action_log_prob(self, obs):
            return obs[:, :1], obs[:, 0]

    obs = th.randn(3, 5)
    a, lp = sample_actions(Stub(), obs)
    assert th.equal(a, obs[:, :1]) and th.equal(lp, obs[:, 0])


def _stir2_and_batch(seed: int = 0):
    import r2wrap

    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8), gamma=0.95)
    model = STIR2(
        "MlpPolicy", env, gamma=0.95, learning_starts=10, demo_batch_size=8, batch_size=16,
        replay_buffer_kwargs=dict(horizon=2), policy_kwargs=dict(net_arch=[8, 8]), seed=seed,
    )  # fmt: skip
    model.add_demonstrations(toy_demos(4, 5))
    model.learn(60)
    np.random.seed(1)
    return model, model._sample(16)


def test_targets_in_one_pass_equal_each_term_computed_alone() -> None:
    model, batch = _stir2_and_batch()
    ent = model._current_ent_coef()
    with th.no_grad():
        th.manual_seed(5)
        model._target_values = None
        alone = model._critic_target(batch, ent), model._nstep_target(batch, ent), th.rand(1)
        th.manual_seed(5)
        model._target_values = model._prepare_targets(batch, ent)
        assert model._target_values is not None and len(model._target_values.states) == 3
        together = model._critic_target(batch, ent), model._nstep_target(batch, ent), th.rand(1)
    model._target_values = None
    for x, y in zip(alone, together, strict=True):
        assert th.equal(x, y)


def test_targets_in_one_pass_reuse_the_policys_own_forward_pass() -> None:
    model, batch = _stir2_and_batch()
    ent = model._current_ent_coef()
    th.manual_seed(9)
    model._policy_params = None
    ref = model._policy_sample(batch)[0].detach(), model._prepare_targets(batch, ent)
    th.manual_seed(9)
    got = model._policy_sample(batch)[0].detach(), model._prepare_targets(batch, ent)
    assert th.equal(ref[0], got[0])
    for (_, v), (_, w) in zip(ref[1].states, got[1].states, strict=True):
        assert th.equal(v, w)
    model._policy_params = None
    th.manual_seed(9)
    model._policy_sample(batch)
    model._policy_params = None  # without the reuse: the same values
    again = model._prepare_targets(batch, ent)
    for (_, v), (_, w) in zip(ref[1].states, again.states, strict=True):
        assert th.equal(v, w)


@pytest.mark.parametrize("rows", [64, 48, 5])
def test_stacked_loss_of_many_critics_has_sb3s_gradients(rows: int) -> None:
    target = th.randn(rows, 1)
    base = th.randn(10, rows, 1)
    grads = []
    for loss_of in (lambda q: 0.5 * sum(F.mse_loss(x, target) for x in q), lambda q: td_loss(q, target)):
        leaf = base.clone().requires_grad_(True)
        loss = loss_of(tuple(leaf.unbind(0)))
        loss.backward()
        grads.append((leaf.grad, loss.detach()))
    assert th.equal(grads[0][0], grads[1][0])
    th.testing.assert_close(grads[0][1], grads[1][1], rtol=1e-6, atol=0)


@pytest.mark.parametrize("rows", [64, 100, 1])
def test_entropy_coefficient_step_is_autograds(rows: int) -> None:
    model = HookedSAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8]), seed=0)
    model.set_logger(configure(None, [""]))
    ref = copy.deepcopy(model)
    log_prob = th.randn(rows, 1) * 3
    for _ in range(3):
        model._logs.clear()
        model._ent_coef_step(log_prob)
        # SB3's lines
        loss = -(ref.log_ent_coef * (log_prob + ref.target_entropy).detach()).mean()
        ref.ent_coef_optimizer.zero_grad()
        loss.backward()
        ref.ent_coef_optimizer.step()
        assert th.equal(model.log_ent_coef, ref.log_ent_coef)
        assert model._logs["ent_coef_loss"] == [loss.item()]


def test_target_update_is_polyak_update() -> None:
    model = HookedSAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8]), seed=0, tau=0.05)
    with th.no_grad():
        for p in model.critic.parameters():
            p.add_(th.randn_like(p))
    ref = copy.deepcopy(model.critic_target)
    for _ in range(3):
        model._target_update()
        polyak_update(model.critic.parameters(), ref.parameters(), 0.05)
    assert all(th.equal(a, b) for a, b in zip(model.critic_target.parameters(), ref.parameters(), strict=True))


def test_optimizers_run_foreach_unless_the_user_chose() -> None:
    model = HookedSAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8]), seed=0, learning_starts=0)
    model.learn(5)
    assert all(g["foreach"] is True for g in model.actor.optimizer.param_groups)
    chosen = HookedSAC(
        "MlpPolicy", _env(), seed=0, learning_starts=0,
        policy_kwargs=dict(net_arch=[8], optimizer_kwargs=dict(foreach=False)),
    )  # fmt: skip
    chosen.learn(5)
    assert all(g["foreach"] is False for g in chosen.critic.optimizer.param_groups)
    ln = SAC(LayerNormSACPolicy, _env(), policy_kwargs=dict(net_arch=[8]), seed=0)
    assert all(g["foreach"] is True for g in ln.critic.optimizer.param_groups)


@pytest.mark.parametrize("policy", ["MlpPolicy", LayerNormSACPolicy])
def test_actor_step_gives_sb3s_actor_update_and_leaves_the_critic_trainable(policy) -> None:
    model = HookedSAC(policy, _env(), policy_kwargs=dict(net_arch=[8, 8], n_critics=3), seed=0)
    model.set_logger(configure(None, [""]))
    ref = copy.deepcopy(model)
    batch = Batch(th.randn(16, 5), th.rand(16, 2), th.randn(16, 5), th.zeros(16, 1), th.randn(16, 1))
    ent = model._current_ent_coef()
    th.manual_seed(0)
    a, lp = model._policy_sample(batch)
    model._actor_step(batch, a, lp, ent)
    # SB3's lines, on the copy
    th.manual_seed(0)
    actions_pi, log_prob = ref.actor.action_log_prob(batch.observations)
    q = th.cat(ref.critic(batch.observations, actions_pi), dim=1)
    loss = (ent * log_prob.reshape(-1, 1) - th.min(q, dim=1, keepdim=True)[0]).mean()
    ref.actor.optimizer.zero_grad()
    loss.backward()
    ref.actor.optimizer.step()
    assert all(th.equal(x, y) for x, y in zip(model.actor.parameters(), ref.actor.parameters(), strict=True))
    assert all(p.requires_grad for p in model.critic.parameters())
    assert all(p.grad is None for p in model.critic.parameters())  # no gradient reached the critic


class _OwnTrain(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def train(self, mode: bool = True):
        self.calls += 1
        return super().train(mode)


def test_flat_training_mode_sets_the_flags_train_sets() -> None:
    net = nn.Sequential(nn.Linear(2, 2), nn.Sequential(nn.Dropout(), nn.BatchNorm1d(2)))
    shared = nn.Linear(2, 2)
    net.append(shared)
    net.append(nn.Sequential(shared))
    for mode in (False, True, False):
        flat_training_mode(net, mode)
        assert all(m.training is mode for m in net.modules())
    own = nn.Sequential(nn.Linear(2, 2), _OwnTrain())
    flat_training_mode(own, False)  # a module with its own train(): torch's recursion calls it
    assert own[1].calls == 1 and not any(m.training for m in own.modules())
    with pytest.raises(ValueError, match="boolean"):
        flat_training_mode(net, 1)  # type: ignore[arg-type]


def test_rlpd_target_computes_the_drawn_critics_only_with_the_same_values() -> None:
    obs_space, act_space = gym.spaces.Box(-1, 1, (3,)), gym.spaces.Box(-1, 1, (2,))
    from stable_baselines3.common.torch_layers import FlattenExtractor

    critic = LayerNormContinuousCritic(obs_space, act_space, [8, 8], FlattenExtractor(obs_space), 3, n_critics=10)
    s, a = th.randn(33, 3), th.randn(33, 2)
    members = th.randperm(10)[:2]
    with th.no_grad():
        assert th.equal(critic.member_values(s, a, members), th.cat(critic(s, a), dim=1)[:, members])
    model = RLPD(LayerNormSACPolicy, _env(), policy_kwargs=dict(net_arch=[8], n_critics=6), seed=0)
    obs, ent = th.randn(12, 5), th.tensor(0.3)
    with th.no_grad():
        th.manual_seed(2)
        got = model._soft_value(obs, ent), th.rand(1)
        th.manual_seed(2)  # RLPD's earlier form: all critics, then the random pair
        actions, log_prob = model.actor.action_log_prob(obs)
        q = th.cat(model.critic_target(obs, actions), dim=1)
        q = q[:, th.randperm(q.shape[1])[:2]]
        want = th.min(q, dim=1, keepdim=True)[0] - ent * log_prob.reshape(-1, 1), th.rand(1)
    assert th.equal(got[0], want[0]) and th.equal(got[1], want[1])


def test_critic_and_actor_updates_come_in_the_hooks_order() -> None:
    class EveryOther(HookedSAC):
        def _critic_updates_per_actor_update(self, gradient_steps: int) -> int:
            return 2

    model = EveryOther("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8]), seed=0, learning_starts=0, batch_size=4)
    model.set_logger(configure(None, [""]))
    model.learn(20)
    calls: list[str] = []
    critic_step, actor_step = model._critic_step, model._actor_step
    model._critic_step = lambda *a: (calls.append("critic"), critic_step(*a))  # type: ignore[method-assign]
    model._actor_step = lambda *a: (calls.append("actor"), actor_step(*a))  # type: ignore[method-assign]
    model.train(gradient_steps=5, batch_size=4)
    assert calls == ["critic", "critic", "actor", "critic", "critic", "actor", "critic"]


def test_critic_values_and_actor_parameters_are_sb3s_forward_passes() -> None:
    from r2wrap.baselines._fast import critic_values, dist_params

    model = SAC("MlpPolicy", _env(), policy_kwargs=dict(net_arch=[8, 8], n_critics=3), seed=0)
    obs, act = th.randn(9, 5), th.rand(9, 2)
    got, want = critic_values(model.critic, obs, act), model.critic(obs, act)
    assert len(got) == 3 and all(th.equal(x, y) for x, y in zip(got, want, strict=True))
    mean, log_std = dist_params(model.actor, obs)
    ref_mean, ref_log_std, _ = model.actor.get_action_dist_params(obs)
    assert th.equal(mean, ref_mean) and th.equal(log_std, ref_log_std)
    seen = []
    handle = model.critic.q_networks[0][0].register_forward_hook(lambda *a: seen.append(1))
    critic_values(model.critic, obs, act)  # a hook on a layer: torch's call, so that it runs
    handle.remove()
    assert seen == [1]


def test_bc_term_from_the_policy_samples_forward_pass_is_the_separate_pass_up_to_rounding() -> None:
    model, batch = _stir2_and_batch()
    ref = copy.deepcopy(model)
    ent = model._current_ent_coef()
    for m, reuse in ((model, True), (ref, False)):
        th.manual_seed(4)
        a, lp = m._policy_sample(batch)
        if not reuse:
            m._policy_mean = None  # the actor's own deterministic forward pass for the BC term
        m._logs.clear()
        m._actor_step(batch, a, lp, ent)
    assert model._logs["bc_loss"] == pytest.approx(ref._logs["bc_loss"], rel=1e-6)
    for p, q in zip(model.actor.parameters(), ref.actor.parameters(), strict=True):
        th.testing.assert_close(p, q, rtol=1e-6, atol=1e-7)
    rows = batch.is_demo.reshape(-1)
    with th.no_grad():
        th.manual_seed(4)
        model._policy_sample(batch)
        assert th.equal(model._mean_action(batch.observations, rows), model.actor(batch.observations[rows], True))


@pytest.mark.parametrize("policy", ["MlpPolicy", LayerNormSACPolicy])
@pytest.mark.parametrize("deterministic", [False, True])
def test_predict_gives_sb3s_actions_and_draws(policy, deterministic: bool) -> None:
    import types

    from stable_baselines3.common.policies import BasePolicy
    from stable_baselines3.sac.policies import SACPolicy

    env = _env()
    env.action_space = gym.spaces.Box(np.array([-2.0, 0.0], np.float32), np.array([2.0, 1.0], np.float32))
    model = HookedSAC(policy, env, policy_kwargs=dict(net_arch=[8]), seed=0)
    for obs in (np.random.default_rng(0).normal(size=5).astype(np.float32), np.ones((3, 5), np.float32)):
        th.manual_seed(6)
        got = model.predict(obs, deterministic=deterministic)[0], th.rand(1)
        th.manual_seed(6)
        model.policy._predict = types.MethodType(SACPolicy._predict, model.policy)  # SB3's own, for the reference
        want = BasePolicy.predict(model.policy, obs, deterministic=deterministic)[0], th.rand(1)
        del model.policy._predict
        assert got[0].shape == want[0].shape and np.array_equal(got[0], want[0]) and th.equal(got[1], want[1])
    assert not model.policy.training and not model.actor.training
    with pytest.raises(ValueError, match="tuple"):
        model.predict((np.zeros(5, np.float32), {}))


@pytest.mark.parametrize("policy", ["MlpPolicy", LayerNormSACPolicy])
def test_training_mode_switches_sb3s_modules_and_leaves_the_target_critic_in_evaluation(policy) -> None:
    model = HookedSAC(policy, _env(), policy_kwargs=dict(net_arch=[8]), seed=0, learning_starts=0)
    ref = copy.deepcopy(model.policy)
    for mode in (True, False, True):
        sac_training_mode(model.policy, mode)
        SACPolicy.set_training_mode(ref, mode)
        got = [m.training for m in model.policy.modules()]
        assert got == [m.training for m in ref.modules()]
        assert not any(m.training for m in model.policy.critic_target.modules())
    model.learn(3)  # acting switches the actor and the critic off, each update on; the target stays off
    assert model.actor.training and model.critic.training and not model.critic_target.training
    model.predict(np.zeros(5, np.float32))
    assert not model.actor.training and not model.critic.training and not model.critic_target.training
