"""IBRL: action selection by the critics, the TD target by hand, the frozen BC actor, save/load, a tiny run.

The stubs have known outputs: Q1(s, a) = s₀·a, Q2(s, a) = s₀·a + 1 (min = s₀·a), the RL actor's
deterministic action s₁ (sampled: 0.5 with log π = −1) and the BC actor's action −0.5.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from torch import nn

import r2wrap
from r2wrap.baselines import IBRL, build, defaults
from r2wrap.baselines._sac import Batch
from r2wrap.baselines._toy import toy_demos
from r2wrap.baselines.ibrl import IBRLLayerNormPolicy, IBRLPolicy
from r2wrap.errors import InvalidParameterError, NoDemonstrationsError
from r2wrap.sb3.demo_mix import R2DemoMixReplayBuffer
from r2wrap.testing.envs import TaggedEnv

ALPHA = 0.2
T = th.tensor
TINY = {"net_arch": [8], "batch_size": 16, "learning_starts": 30, "buffer_size": 500, "bc_updates": 50}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


class _Stub(nn.Module):
    def set_training_mode(self, mode: bool) -> None:
        self.train(mode)


class StubCritic(_Stub):
    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return obs[:, :1] * actions, obs[:, :1] * actions + 1


class StubActor(_Stub):
    def action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return th.full((len(obs), 1), 0.5), th.full((len(obs),), -1.0)

    def forward(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return obs[:, 1:2] if deterministic else th.full((len(obs), 1), 0.5)


class StubBC(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("trained", th.ones((), dtype=th.bool))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        return th.full((len(obs), 1), -0.5)


def _env():
    return r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=[3, None, 5], max_episode_steps=8), gamma=0.95)


def _model(**hyper):
    model, _ = build("ibrl", _env(), demos=toy_demos(4, 5), seed=0, hyper={**TINY, **hyper})
    return model


def _stub(model):
    model.policy.actor, model.policy.critic, model.policy.bc_actor = StubActor(), StubCritic(), StubBC()
    model.actor, model.critic, model.critic_target = model.policy.actor, model.policy.critic, StubCritic()
    return model


def test_acting_takes_the_proposal_the_critics_rate_higher() -> None:
    model = _stub(_model(ent_coef=ALPHA))
    # deterministic: a_RL = s₁, a_BC = −.5, min Q = s₀·a
    obs = np.array([[1.0, 0.3, 0], [-1.0, 0.3, 0], [2.0, -0.9, 0], [0.0, 0.7, 0]], np.float32)
    # row 0: .3 > −.5 (RL); row 1: −.3 < .5 (BC); row 2: −1.8 < −1 (BC); row 3: 0 = 0, a tie (RL)
    actions, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(actions[:, 0], [0.3, -0.5, -0.5, 0.7], rtol=1e-6)
    assert model.policy.reset_bc_counts() == (0, 0)  # evaluation is not counted
    # collection: a_RL = .5 (sampled); BC wins where s₀ < 0
    actions, _ = model.predict(obs, deterministic=False)
    np.testing.assert_allclose(actions[:, 0], [0.5, -0.5, 0.5, 0.5], rtol=1e-6)
    assert model.policy.reset_bc_counts() == (1, 4)
    model.policy.bc_actor.trained.fill_(False)  # an untrained BC actor is never asked
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0][:, 0], obs[:, 1], rtol=1e-6)


def test_td_target_by_hand() -> None:
    model = _stub(_model(ent_coef=ALPHA, gamma=0.5))
    next_obs = T([[2.0, 0, 0], [-2.0, 0, 0], [-2.0, 0, 0], [1.0, 0, 0]])
    rewards, dones = T([[1.0], [1.0], [0.0], [3.0]]), T([[0.0], [0.0], [1.0], [0.0]])
    batch = Batch(next_obs, th.zeros(4, 1), next_obs, dones, rewards)
    # RL branch: min Q̄(s', .5) − α·(−1) = .5·s₀ + .2; BC branch: min Q̄(s', −.5) = −.5·s₀ (no entropy term)
    # row 0: max(1.2, −1) = 1.2 → 1 + .5·1.2; row 1: max(−.8, 1) = 1 → 1 + .5; row 2: done → 0;
    # row 3: max(.7, −.5) → 3 + .5·.7
    want = [1.6, 1.5, 0.0, 3.35]
    got = model._critic_target(batch, T(ALPHA)).flatten().numpy()
    np.testing.assert_allclose(got, want, rtol=1e-6)
    assert model._logs["bc_chosen_target"][-1] == pytest.approx(0.5)  # rows 1 and 2


def test_bc_actor_is_pretrained_once_then_frozen() -> None:
    model = _model()
    bc = model.policy.bc_actor
    before = {k: v.clone() for k, v in bc.state_dict().items()}
    assert not bool(bc.trained)
    model.learn(1)  # pretrains (50 updates) before any env step
    trained = {k: v.clone() for k, v in bc.state_dict().items()}
    assert bool(bc.trained) and any(not th.equal(before[k], trained[k]) for k in before if k != "trained")
    assert not any(p.requires_grad for p in bc.parameters())
    # the BC actor fits the demo actions better than at initialisation
    store = model.replay_buffer.demo_buffer
    obs, acts = th.as_tensor(store.observations[:, 0]), th.as_tensor(store.actions[:, 0])
    assert ((bc(obs) - acts) ** 2).mean() < ((model.policy.actor(obs, deterministic=True) - acts) ** 2).mean()
    actor_before = [p.clone() for p in model.actor.parameters()]
    model.learn(80, reset_num_timesteps=False)  # 50 updates of SAC: the actor moves, the BC actor does not
    assert model._n_updates > 0
    assert any(not th.equal(a, b) for a, b in zip(actor_before, model.actor.parameters(), strict=True))
    for k, v in bc.state_dict().items():
        assert th.equal(v, trained[k]), k


def test_save_load_keeps_the_bc_actor_and_the_actions(tmp_path) -> None:
    model = _model()
    model.learn(60)
    model.save(tmp_path / "m")
    loaded = IBRL.load(tmp_path / "m", env=_env())
    assert isinstance(loaded.policy, IBRLPolicy) and bool(loaded.policy.bc_actor.trained)
    for k, v in model.policy.bc_actor.state_dict().items():
        assert th.equal(v, loaded.policy.bc_actor.state_dict()[k]), k
    obs = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 2.0], [1.0, 1.0, 4.0]], np.float32)
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])

    def no_retrain() -> float:
        raise AssertionError("a loaded model trained its BC actor again")

    loaded.pretrain_bc = no_retrain  # type: ignore[method-assign]
    loaded.learn(20, reset_num_timesteps=False)


def test_ibrl_takes_r2s_buffer_and_the_recipe() -> None:
    model = _model(n_critics=3, critic_layer_norm=True, gradient_steps=2, learning_rate=5e-3)
    assert isinstance(model.replay_buffer, R2DemoMixReplayBuffer) and model.replay_buffer.demo_fraction == 0.5
    assert isinstance(model.policy, IBRLLayerNormPolicy) and model.critic.n_critics == 3
    assert model.gradient_steps == 2 and model.learning_rate == 5e-3
    assert (model.replay_buffer.demo_buffer.rewards[:20, 0] > 0).sum() == 20  # R² labels: 4 bonus steps + success
    flat = _model(demo_fraction=0.0)
    assert type(flat.replay_buffer).__name__ == "R2ReplayBuffer" and flat.replay_buffer.size() == 20
    flat.learn(40)  # pretrains on the main buffer, which holds only the demos before the first step
    assert bool(flat.policy.bc_actor.trained)
    d = defaults("ibrl")
    assert (d["bc_updates"], d["demo_batch_size"], d["demo_fraction"], d["horizon"]) == (2000, 64, 0.5, 5)


def test_bad_input_and_no_demos_are_refused() -> None:
    with pytest.raises(InvalidParameterError, match="needs demonstrations"):
        build("ibrl", _env(), demos=None, seed=0, hyper={})
    with pytest.raises(InvalidParameterError, match="`bc_updates` should be an integer >= 1. Received None"):
        build("ibrl", _env(), demos=toy_demos(), seed=0, hyper={"bc_updates": None})
    with pytest.raises(InvalidParameterError, match="`demo_fraction` should be a number in"):
        build("ibrl", _env(), demos=toy_demos(), seed=0, hyper={"demo_fraction": None})
    with pytest.raises(InvalidParameterError, match="`policy` should be"):
        IBRL("CnnPolicy", TaggedEnv())
    bare = IBRL("MlpPolicy", TaggedEnv(), policy_kwargs={"net_arch": [8]}, seed=0)
    with pytest.raises(NoDemonstrationsError, match="pretrains its BC policy"):
        bare.learn(5)


def test_tiny_end_to_end_run_logs_the_bc_share(tmp_path) -> None:
    from stable_baselines3.common.logger import configure

    model = _model()
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(150)
    model.logger.dump(model.num_timesteps)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("train/bc_chosen", "train/bc_chosen_target", "train/bc_pretrain_loss", "train/critic_loss"):
        assert key in header, key
    assert model.replay_buffer.size() == 150 and model._n_updates == 120


# -- the options lambda_bc (a BC term on the RL actor) and select_margin (acting) ----------------------------
def test_select_margin_hands_near_ties_to_the_bc_proposal() -> None:
    model = _stub(_model(ent_coef=ALPHA, select_margin=1.0))
    assert model.policy.select_margin == 1.0
    # deterministic: a_RL = s₁, a_BC = −.5, min Q = s₀·a. Row 0: RL better by .3+.5 = .8 < 1 → BC (the plain
    # rule takes RL); row 1: BC better already; row 2: RL better by 2·(.9+.5) = 2.8 ≥ 1 → RL; row 3: a tie → BC
    obs = np.array([[1.0, 0.3, 0], [-1.0, 0.3, 0], [2.0, 0.9, 0], [0.0, 0.7, 0]], np.float32)
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0][:, 0], [-0.5, -0.5, 0.9, -0.5], rtol=1e-6)
    model.policy.select_margin = 0.0
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0][:, 0], [0.3, -0.5, 0.9, 0.7], rtol=1e-6)


def test_select_margin_leaves_the_td_target_alone_and_survives_save_load(tmp_path) -> None:
    model = _stub(_model(ent_coef=ALPHA, gamma=0.5, select_margin=5.0))
    next_obs = T([[2.0, 0, 0], [-2.0, 0, 0], [-2.0, 0, 0], [1.0, 0, 0]])
    batch = Batch(next_obs, th.zeros(4, 1), next_obs, T([[0.0], [0.0], [1.0], [0.0]]), T([[1.0], [1.0], [0.0], [3.0]]))
    np.testing.assert_allclose(
        model._critic_target(batch, T(ALPHA)).flatten().numpy(), [1.6, 1.5, 0.0, 3.35], rtol=1e-6
    )
    real = _model(select_margin=0.25, lambda_bc=0.5)
    real.learn(40)
    real.save(tmp_path / "m")
    loaded = IBRL.load(tmp_path / "m", env=_env())
    assert (loaded.select_margin, loaded.policy.select_margin, loaded.lambda_bc) == (0.25, 0.25, 0.5)


def test_lambda_bc_term_by_hand() -> None:
    model = _stub(_model(lambda_bc=2.0))
    obs = T([[0.0, 0.3, 0], [0.0, -0.2, 0], [0.0, 0.9, 0], [0.0, 0.1, 0]])
    actions = T([[1.0], [0.0], [0.4], [-1.0]])
    is_demo = T([[False], [True], [False], [True]])
    batch = Batch(obs, actions, obs, th.zeros(4, 1), th.zeros(4, 1), is_demo=is_demo)
    # the stub actor's mean is s₁: demo rows 1 and 3 give (−.2 − 0)² + (.1 + 1)² = .04 + 1.21; λ = 2
    extra = model._extra_actor_losses(batch)
    assert extra["bc_term"].item() == pytest.approx(2 * 1.25)
    assert model._logs["bc_loss"][-1] == pytest.approx(1.25)
    assert _stub(_model())._extra_actor_losses(batch) == {}  # lambda_bc=0: no term


def test_lambda_bc_marks_the_demo_mix_rows_and_adds_its_term_to_the_actor_loss() -> None:
    # batch_size 16, demo_fraction .5: rows 8..15 from the demo store. Demo seed 1: toy_demos(seed=0) draws
    # the very actions of the env's seed-0 random warm-up (the same PCG64 stream).
    demos = toy_demos(4, 5, seed=1)
    model, _ = build("ibrl", _env(), demos=demos, seed=0, hyper={**TINY, "lambda_bc": 0.5})
    model.learn(40)
    batch = model._sample(16)
    assert batch.is_demo is not None and batch.is_demo.reshape(-1).tolist() == [False] * 8 + [True] * 8
    demo_actions = {round(float(a), 5) for a in demos.actions[:, 0]}
    rows = [round(float(a), 5) in demo_actions for a in batch.actions[:, 0]]
    assert rows == [False] * 8 + [True] * 8
    keys = ("actor_sac_loss", "bc_term", "actor_loss")
    for lam in (0.0, 0.5):
        model.lambda_bc = lam
        model._logs.clear()
        a_pi, log_prob = model.actor.action_log_prob(batch.observations)
        before = [p.clone() for p in model.actor.parameters()]
        model._actor_step(batch, a_pi, log_prob.reshape(-1, 1), T(ALPHA))
        for p, b in zip(model.actor.parameters(), before, strict=True):  # undo the step: the same actor twice
            p.data.copy_(b)
        sac, term, total = (model._logs[k][-1] if model._logs[k] else None for k in keys)
        if lam == 0:  # today's loss: SAC's alone, no term
            assert term is None and total == sac
        else:
            with th.no_grad():
                mu = model.actor(batch.observations[8:], deterministic=True)
            want = 0.5 * float(((mu - batch.actions[8:]) ** 2).sum())
            assert term == pytest.approx(want, rel=1e-5) and total == pytest.approx(sac + want, rel=1e-5)


def test_lambda_bc_needs_the_demo_mix() -> None:
    with pytest.raises(InvalidParameterError, match="`demo_fraction` should be > 0"):
        build("ibrl", _env(), demos=toy_demos(), seed=0, hyper={**TINY, "lambda_bc": 1.0, "demo_fraction": 0.0})
    for key in ("lambda_bc", "select_margin"):
        with pytest.raises(InvalidParameterError, match=f"`{key}` should be a finite number >= 0. Received -1"):
            build("ibrl", _env(), demos=toy_demos(), seed=0, hyper={key: -1.0})
        with pytest.raises(InvalidParameterError, match=f"`{key}` should be a finite number >= 0"):
            IBRL("MlpPolicy", TaggedEnv(), **{key: float("nan")})
    d = defaults("ibrl")
    assert (d["lambda_bc"], d["select_margin"]) == (0.0, 0.0)
    flat = IBRL("MlpPolicy", TaggedEnv(), lambda_bc=1.0, policy_kwargs={"net_arch": [8]}, learning_starts=0)
    flat.add_demonstrations(toy_demos(2, 3))
    with pytest.raises(InvalidParameterError, match="draws none"):
        flat._sample(8)
