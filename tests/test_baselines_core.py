"""HookedSAC is SB3's SAC update; the learners' buffers give the data a reference loop gives."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

import r2wrap
from r2wrap.baselines._buffers import (
    NStepPairReplayBuffer,
    R2NStepPairReturnReplayBuffer,
    ReturnReplayBuffer,
    discounted_returns,
    peek_env_indices,
)
from r2wrap.baselines._sac import HookedSAC
from r2wrap.baselines._toy import toy_demos
from r2wrap.testing.envs import TaggedEnv

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)


def _fill(model: SAC, n: int = 200) -> None:
    rng = np.random.default_rng(0)
    for t in range(n):
        done = t % 10 == 9
        model.replay_buffer.add(
            rng.normal(size=(1, 3)), rng.normal(size=(1, 3)), rng.uniform(-1, 1, (1, 1)),
            np.array([rng.normal()]), np.array([done]), [{"TimeLimit.truncated": False}],
        )  # fmt: skip


def test_hooked_sac_is_sb3_sac_update() -> None:
    kw = dict(policy_kwargs=dict(net_arch=[16]), seed=3, batch_size=8, learning_starts=0)
    a, b = SAC("MlpPolicy", TaggedEnv(), **kw), HookedSAC("MlpPolicy", TaggedEnv(), **kw)
    b.policy.load_state_dict(a.policy.state_dict())
    b.log_ent_coef.data.copy_(a.log_ent_coef.data)
    for m in (a, b):
        _fill(m)
        m.set_logger(__import__("stable_baselines3.common.logger", fromlist=["x"]).configure(None, [""]))
        np.random.seed(7)
        th.manual_seed(7)
        m.train(gradient_steps=5, batch_size=8)
    for pa, pb in zip(a.policy.parameters(), b.policy.parameters(), strict=True):
        assert th.equal(pa, pb)  # bit for bit: the same operations in the same order
    assert th.equal(a.log_ent_coef, b.log_ent_coef)
    assert a.logger.name_to_value.keys() <= b.logger.name_to_value.keys()  # SB3's logged keys, and more


def test_peek_env_indices_matches_sb3_draws() -> None:
    for cls, extra in ((ReplayBuffer, {}), (NStepReplayBuffer, {"n_steps": 3})):
        buf = cls(60, OBS, ACT, n_envs=3, **extra)  # 20 rows
        obs = np.arange(3, dtype=np.float32)[:, None].repeat(3, axis=1)  # obs[e] = [e, e, e]
        for _ in range(20):
            buf.add(obs, obs, np.zeros((3, 1)), np.zeros(3), np.zeros(3), [{}] * 3)
        np.random.seed(1)
        want = peek_env_indices(3, 50)
        got = buf._get_samples(np.arange(50) % 20).observations[:, 0].numpy().astype(int)
        np.testing.assert_array_equal(got, want)


def _tagged_rollout(buf: ReplayBuffer, n_envs: int, steps: int, success_at: int | None = 4) -> list[tuple]:
    """Step n_envs tagged envs into ``buf``; return the flat list of (obs, reward, done, trunc, succ)."""
    envs = [
        r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=success_at, max_episode_steps=6, env_id=e))
        for e in range(n_envs)
    ]
    obs = np.stack([env.reset(seed=e)[0] for e, env in enumerate(envs)])
    for _ in range(steps):
        out = [env.step(np.zeros(1)) for env in envs]
        next_obs = np.stack([o[0] for o in out])
        rew = np.array([o[1] for o in out])
        term, trunc = np.array([o[2] for o in out]), np.array([o[3] for o in out])
        infos = [
            {**o[4], "TimeLimit.truncated": bool(tr and not te)} for o, te, tr in zip(out, term, trunc, strict=True)
        ]
        buf.add(obs, next_obs, np.zeros((n_envs, 1)), rew, term | trunc, infos)
        obs = np.stack(
            [env.reset()[0] if (te or tr) else no for env, te, tr, no in zip(envs, term, trunc, next_obs, strict=True)]
        )
    return []


def test_two_horizon_buffer_same_rows_both_views() -> None:
    """The 1-step and n-step views share (s, a); the 1-step one is SB3's n=1 sample (reference loop)."""
    gamma, n = 0.5, 3
    buf = NStepPairReplayBuffer(100, OBS, ACT, n_envs=2, n_steps=n, gamma=gamma)
    _tagged_rollout(buf, 2, 30)
    inds = np.arange(29)
    np.random.seed(0)
    env_inds = peek_env_indices(2, len(inds))
    s = buf._get_samples(inds)
    th.testing.assert_close(s.observations, s.nstep.observations)
    np.testing.assert_array_equal(s.observations[:, 0].numpy(), env_inds)
    for k, (i, e) in enumerate(zip(inds, env_inds, strict=True)):
        assert s.rewards[k, 0] == buf.rewards[i, e] and s.discounts[k, 0] == pytest.approx(gamma)
        np.testing.assert_array_equal(s.next_observations[k].numpy(), buf.next_observations[i, e])
        # the n-step reference: sum until the episode's end (done) or the newest row, bootstrap gamma**m
        ret, m = 0.0, 0
        while m < n:
            ret += gamma**m * buf.rewards[i + m, e]
            m += 1
            if buf.dones[i + m - 1, e] or i + m - 1 == buf.pos - 1:
                break
        assert s.nstep.rewards[k, 0].item() == pytest.approx(ret)
        assert s.nstep.discounts[k, 0].item() == pytest.approx(gamma**m)


def test_discounted_returns_reference() -> None:
    rng = np.random.default_rng(0)
    r, lengths = rng.normal(size=9), np.array([4, 1, 4])
    want, start = [], 0
    for length in lengths:
        ep = r[start : start + length]
        want += [sum(0.9**k * ep[t + k] for k in range(length - t)) for t in range(length)]
        start += length
    np.testing.assert_allclose(discounted_returns(r, lengths, 0.9), want)


def test_return_buffer_online_episodes_tagged() -> None:
    """Every finished episode's rows hold its return-to-go; the running one is NaN."""
    gamma = 0.5
    buf = ReturnReplayBuffer(100, OBS, ACT, n_envs=2, gamma=gamma)
    _tagged_rollout(buf, 2, 10)  # success at step 4: episodes of 4 steps, reward 100 on the last
    for e in range(2):
        # rows 0..3 episode 0, rows 4..7 episode 1, rows 8..9 running
        np.testing.assert_allclose(buf.returns_base[:8, e], [12.5, 25, 50, 100] * 2)
        assert np.isnan(buf.returns_base[8:10, e]).all()
        np.testing.assert_array_equal(buf.observations[:8, e, 2], [0, 1, 2, 3] * 2)  # step tags


def test_return_buffer_includes_current_r2_bonus() -> None:
    """With R², G_t counts the bonus the buffer writes now: base + b·Σγᵏ[bonus step]."""
    gamma, b = 0.5, 10.0
    buf = R2NStepPairReturnReplayBuffer(
        100, OBS, ACT, n_steps=2, gamma=gamma, horizon=2, bonus=b, schedule_kwargs=dict(adaptive=False, decay=False)
    )
    _tagged_rollout(buf, 1, 4)
    np.testing.assert_allclose(buf.rewards[:4, 0], [0, 10, 10, 100])
    np.random.seed(0)
    s = buf._get_samples(np.arange(4))
    want = discounted_returns(np.array([0, 10, 10, 100.0]), np.array([4]), gamma)
    np.testing.assert_allclose(s.returns[:, 0].numpy(), want, rtol=1e-6)
    buf.schedule.bonus = 4.0  # as a decay would; the buffer rewrites its bonus rows
    buf.refresh_bonus()
    s = buf._get_samples(np.arange(4))
    want = discounted_returns(np.array([0, 4, 4, 100.0]), np.array([4]), gamma)
    np.testing.assert_allclose(s.returns[:, 0].numpy(), want, rtol=1e-6)
    np.testing.assert_allclose(s.rewards[:, 0].numpy(), [0, 4, 4, 100])


def test_return_buffer_demonstrations_two_columns() -> None:
    """Demo returns follow add_demonstrations' column layout, episodes split across columns included."""
    from r2wrap.sb3 import add_demonstrations

    gamma = 0.5
    buf = ReturnReplayBuffer(100, OBS, ACT, n_envs=2, gamma=gamma)
    demos = toy_demos(episodes=3, length=3)  # 9 transitions: column 0 holds 0..4, column 1 holds 5..8 + 0
    add_demonstrations(buf, demos, relabel=False)
    buf.after_demonstrations(demos)
    g = discounted_returns(demos.rewards, demos.lengths, gamma)
    for col in range(2):
        for row in range(5):
            tag = buf.observations[row, col, :2]  # [episode, step]
            k = int(tag[0]) * 3 + int(tag[1])
            assert buf.returns_base[row, col] == pytest.approx(g[k])


def test_return_buffer_online_episode_never_spans_foreign_rows() -> None:
    """Demos written in the middle of an online episode: the running episode restarts after them."""
    from r2wrap.sb3 import add_demonstrations

    buf = ReturnReplayBuffer(100, OBS, ACT, gamma=0.5)
    z, a = np.zeros((1, 3)), np.zeros((1, 1))
    for t in range(4):  # one episode of 4 steps, R on the last; demos arrive after its second step
        if t == 2:
            add_demonstrations(buf, toy_demos(1, 3), relabel=False)  # rows 2..4
        buf.add(z, z, a, np.array([100.0 * (t == 3)]), np.array([t == 3]), [{}])
    np.testing.assert_allclose(buf.returns_base[5:7, 0], [50.0, 100.0])  # rows 5, 6: the episode's end
    assert np.isnan(buf.returns_base[:2, 0]).all()  # its start (cut off)
    np.testing.assert_allclose(buf.returns_base[2:5, 0], [25.0, 50.0, 100.0])  # the demo episode's own returns


@pytest.mark.parametrize("n_envs", [1, 2])
def test_sail_demos_the_readme_way_equal_model_add_demonstrations(n_envs: int) -> None:
    """r2wrap.sb3.add_demonstrations(model.replay_buffer, ...) fills G_t as the model's method does."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from r2wrap.baselines.sail import SACSAIL
    from r2wrap.sb3 import add_demonstrations

    def model() -> SACSAIL:
        venv = DummyVecEnv([lambda: r2wrap.RewardRelabelWrapper(TaggedEnv(), gamma=0.9)] * n_envs)
        return SACSAIL("MlpPolicy", venv, gamma=0.9, buffer_size=200, policy_kwargs={"net_arch": [4]}, seed=0)

    demos = toy_demos(episodes=3, length=4)
    a, b = model(), model()
    a.add_demonstrations(demos)
    add_demonstrations(b.replay_buffer, demos, relabel=False)  # the README's way in
    ra, rb = a.replay_buffer, b.replay_buffer
    rows = -(-len(demos) // n_envs)
    assert not np.isnan(rb.returns_base[:rows]).any()  # was NaN: SAIL fell back to Q̄ on every demo row
    for name in ("observations", "rewards", "dones", "timeouts", "returns_base", "returns_bonus"):
        np.testing.assert_array_equal(getattr(ra, name)[:rows], getattr(rb, name)[:rows], err_msg=name)
    assert (ra.pos, ra._writes, ra._next_row) == (rb.pos, rb._writes, rb._next_row)
