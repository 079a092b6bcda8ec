"""Each learner's extra term on a fixed tiny batch equals the value worked out by hand here.

The networks are replaced by stubs with known outputs (``tests._stubs``): Q1(s, a) = s₀ + a, Q2(s, a) = s₀ + 2a
(so min Q is known), π(s) samples ã = 0.5 with log π(ã|s) = −1 and has the deterministic action s₁.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from r2wrap.baselines import SACBC, SACSAIL, STIR2, SACfD
from r2wrap.baselines._sac import Batch
from r2wrap.testing.envs import TaggedEnv
from tests._stubs import StubActor
from tests._stubs import stub as _stub

ALPHA = 0.2  # the entropy coefficient in every test
T = th.tensor


def _kw(**extra):
    return dict(policy_kwargs=dict(net_arch=[4]), ent_coef=ALPHA, seed=0, **extra)


def test_nstep_target_and_loss_by_hand() -> None:
    model = _stub(SACfD("MlpPolicy", TaggedEnv(), n_steps=3, lambda_n=2.0, gamma=0.5, **_kw()))
    buf = model.replay_buffer
    for t, r in enumerate([1.0, 2.0, 3.0, 4.0]):  # one episode, s_t = [t, 0, 0], ends at t = 3
        s, s2 = np.array([[t, 0, 0]], np.float32), np.array([[t + 1, 0, 0]], np.float32)
        buf.add(s, s2, np.zeros((1, 1)), np.array([r]), np.array([t == 3]), [{}])
    batch = buf._get_samples(np.array([0, 2]))
    # row 0: 1 + .5·2 + .25·3 = 2.75, bootstrap .5³ · V̄(s₃); V̄(s₃) = min(3 + .5, 3 + 1) + .2 = 3.7
    # row 2: 3 + .5·4 = 5, the episode ends: no bootstrap
    y = np.array([2.75 + 0.125 * 3.7, 5.0])
    np.testing.assert_allclose(model._nstep_target(batch, T(ALPHA)).flatten().numpy(), y, rtol=1e-6)
    # the 1-step view of the same rows: 1 + .5·V̄(s₁) = 1 + .5·1.7 and 3 + .5·V̄(s₃) = 3 + .5·3.7
    np.testing.assert_allclose(model._critic_target(batch, T(ALPHA)).flatten().numpy(), [1.85, 4.85], rtol=1e-6)
    q1, q2 = T([[3.0], [5.0]]), T([[4.0], [4.0]])
    mse1, mse2 = ((3 - y[0]) ** 2 + (5 - y[1]) ** 2) / 2, ((4 - y[0]) ** 2 + (4 - y[1]) ** 2) / 2
    term = model._extra_critic_losses(batch, (q1, q2), T(ALPHA))["nstep_term"]
    assert term.item() == pytest.approx(2.0 * 0.5 * (mse1 + mse2), rel=1e-6)


def _bc_batch() -> Batch:
    # one online row, then two demo rows; the demo rows' deterministic π(s) = s₁ = .5 and −.5
    obs = T([[9.0, 9.0, 0.0], [0.0, 0.5, 0.0], [1.0, -0.5, 0.0]])
    actions = T([[0.0], [0.0], [0.5]])
    zeros = th.zeros(3, 1)
    return Batch(obs, actions, obs, zeros, zeros, is_demo=T([[False], [True], [True]]))


@pytest.mark.parametrize(("q_filter", "want", "passed"), [(False, 2 * (0.25 + 1.0), None), (True, 2 * 1.0, 0.5)])
def test_bc_loss_with_and_without_q_filter_by_hand(q_filter, want, passed) -> None:
    # ‖π − a‖²: (.5 − 0)² = .25 and (−.5 − .5)² = 1, summed, times λ = 2.
    # Q-filter: row 1 min Q(s, a) = 0 < min Q(s, π) = .5 (dropped); row 2: 1.5 > 0 (kept)
    model = _stub(SACBC("MlpPolicy", TaggedEnv(), lambda_bc=2.0, q_filter=q_filter, **_kw()))
    term = model._extra_actor_losses(_bc_batch())["bc_term"]
    assert term.item() == pytest.approx(want)
    assert (model._logs["q_filter_pass"] or [None])[-1] == passed


def _sail_batch() -> Batch:
    obs = T([[1.0, 0, 0], [2.0, 0, 0], [0.0, 0, 0]])
    next_obs = T([[2.0, 0, 0], [3.0, 0, 0], [0.0, 0, 0]])
    return Batch(
        obs, T([[0.0], [1.0], [-1.0]]), next_obs, T([[0.0], [0.0], [1.0]]), T([[1.0], [0.0], [100.0]]),
        returns=T([[float("nan")], [10.0], [-5.0]]),
    )  # fmt: skip


def test_sail_bonus_with_clipping_by_hand() -> None:
    model = _stub(SACSAIL("MlpPolicy", TaggedEnv(), sail_alpha=0.9, sail_clip=1.0, gamma=0.5, **_kw()))
    # Q̄(s, a) = min(s₀ + a, s₀ + 2a): 1, 3, −2;  V̄(s) = s₀ + .5 + .2: 1.7, 2.7, .7
    # max(Q̄, G): 1 (G unknown), 10, −2;  minus V̄: −.7, 7.3, −2.7;  clipped to [−1, 1]: −.7, 1, −1
    sail = 0.9 * np.array([-0.7, 1.0, -1.0])
    # 1-step: r + .5·(1 − d)·V̄(s'): 1 + .5·2.7, 0 + .5·3.7, 100
    y = np.array([1 + 0.5 * 2.7, 0.5 * 3.7, 100.0])
    got = model._critic_target(_sail_batch(), T(ALPHA)).flatten().numpy()
    np.testing.assert_allclose(got, y + sail, rtol=1e-6)
    assert model._logs["sail_bonus"][-1] == pytest.approx(sail.mean())


def test_stir2_total_by_hand() -> None:
    model = _stub(
        STIR2(
            "MlpPolicy", TaggedEnv(), lambda_n=0.5, lambda_bc=3.0, sail_alpha=0.4, sail_clip=2.0, gamma=0.5,
            replay_buffer_kwargs=dict(horizon=1), **_kw(),
        )
    )  # fmt: skip
    obs = T([[1.0, 0.5, 0], [2.0, -0.5, 0]])
    actions = T([[0.0], [1.0]])
    nstep = ReplayBufferSamples(
        obs, actions, T([[4.0, 0, 0], [5.0, 0, 0]]), T([[0.0], [1.0]]), T([[7.0], [9.0]]), T([[0.25], [0.5]])
    )
    batch = Batch(
        obs, actions, T([[2.0, 0, 0], [3.0, 0, 0]]), T([[0.0], [0.0]]), T([[1.0], [2.0]]), None, nstep,
        returns=T([[5.0], [float("nan")]]), is_demo=T([[False], [True]]),
    )  # fmt: skip
    # 1-step target: r + .5·V̄(s'), V̄(s') = s'₀ + .7: 1 + .5·2.7 = 2.35, 2 + .5·3.7 = 3.85
    # SAIL: Q̄ = 1, 3; G = 5, none; V̄(s) = 1.7, 2.7: clip(5 − 1.7) = 2 (clip 2), clip(3 − 2.7) = .3; × .4
    y1 = np.array([2.35, 3.85]) + 0.4 * np.array([2.0, 0.3])
    # n-step target: 7 + .25·V̄(s₄) = 7 + .25·4.7; 9 (done)
    yn = np.array([7 + 0.25 * 4.7, 9.0])
    q = (T([[2.0], [3.0]]), T([[1.0], [4.0]]))
    with th.no_grad():
        target = model._critic_target(batch, T(ALPHA))
    td1 = 0.5 * sum(((qj.flatten().numpy() - y1) ** 2).mean() for qj in q)
    tdn = 0.5 * sum(((qj.flatten().numpy() - yn) ** 2).mean() for qj in q)
    np.testing.assert_allclose(target.flatten().numpy(), y1, rtol=1e-6)
    extra = model._extra_critic_losses(batch, q, T(ALPHA))
    critic_total = 0.5 * sum(th.nn.functional.mse_loss(qj, target) for qj in q) + sum(extra.values())
    assert critic_total.item() == pytest.approx(td1 + 0.5 * tdn, rel=1e-6)
    # BC on the demo row only: π(s) = s₁ = −.5 vs a = 1: 2.25, × 3
    actor_extra = model._extra_actor_losses(batch)
    assert sum(actor_extra.values()).item() == pytest.approx(3.0 * 2.25)


class StubEnsemble:
    """Q_j(s, a) = s₀ + j·a for j = 1..4."""

    n_critics = 4

    def __call__(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        return tuple(obs[:, :1] + j * actions for j in range(1, 5))


def test_rlpd_target_takes_the_min_over_a_random_pair_by_hand() -> None:
    from r2wrap.baselines import RLPD

    kw = {**_kw(), "policy_kwargs": dict(net_arch=[4], n_critics=4)}
    model = RLPD("MlpPolicy", TaggedEnv(), target_critics=2, **kw)
    model.critic = model.critic_target = StubEnsemble()
    model.actor = StubActor()
    obs = T([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    seen = set()
    for seed in range(20):
        th.manual_seed(seed)
        pair = th.randperm(4)[:2] + 1  # the critics (1-based j) the target draws with this seed
        th.manual_seed(seed)
        v = model._soft_value(obs, T(ALPHA)).flatten().numpy()
        # ã = 0.5: Q_j = s₀ + 0.5·j, min over the pair, minus α·log π = +0.2
        want = obs[:, 0].numpy() + 0.5 * int(pair.min()) + ALPHA
        np.testing.assert_allclose(v, want, rtol=1e-6)
        seen.add(int(pair.min()))
    assert seen == {1, 2, 3}  # not always the min over all four critics
    model.target_critics = None  # None: SB3's min over all
    np.testing.assert_allclose(model._soft_value(obs, T(ALPHA)).flatten().numpy(), obs[:, 0].numpy() + 0.5 + ALPHA)
    # the actor maximises the mean over the critics: mean_j (s₀ + j·a) = s₀ + 2.5·a
    q_pi = th.cat(model.critic(obs, T([[1.0], [2.0]])), dim=1)
    np.testing.assert_allclose(model._actor_q(q_pi).flatten().numpy(), [1 + 2.5, 3 + 5.0])


def test_rlpd_makes_gradient_steps_critic_updates_and_one_actor_update() -> None:
    from stable_baselines3.common.logger import configure

    from r2wrap.baselines import RLPD

    model = RLPD("MlpPolicy", TaggedEnv(), gradient_steps=3, learning_starts=0, batch_size=4, **_kw())
    model.set_logger(configure(None, [""]))
    for t in range(10):
        s = np.array([[t, 0, 0]], np.float32)
        model.replay_buffer.add(s, s + 1, np.zeros((1, 1)), np.array([0.0]), np.array([t == 9]), [{}])
    calls = []
    critic_step, actor_step = model._critic_step, model._actor_step
    model._critic_step = lambda *a: (calls.append("critic"), critic_step(*a))  # type: ignore[method-assign]
    model._actor_step = lambda *a: (calls.append("actor"), actor_step(*a))  # type: ignore[method-assign]
    model.train(gradient_steps=3, batch_size=4)
    assert calls == ["critic", "critic", "critic", "actor"] and model._n_updates == 3
