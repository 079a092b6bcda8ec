"""The demo-mixing buffers: exact demo share, demos kept apart, one R² bonus, n-step, saving, learners."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

from r2wrap.baselines._toy import toy_demos
from r2wrap.errors import InvalidParameterError, NoDemonstrationsError
from r2wrap.sb3 import R2NStepReplayBuffer, R2ReplayBuffer, add_demonstrations
from r2wrap.sb3.demo_mix import (
    DemoMixNStepReplayBuffer,
    DemoMixReplayBuffer,
    R2DemoMixNStepReplayBuffer,
    R2DemoMixReplayBuffer,
    demo_rows,
)
from r2wrap.testing.envs import TaggedEnv

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
ONLINE_TAG = 7.0  # online observations carry 7 in column 2; toy demos carry 0 there


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One torch thread, as ``r2wrap train`` uses: small nets on a shared CPU run fastest so."""
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


def _add_online(buf: ReplayBuffer, steps: int, *, episode_len: int = 4, success: bool = True, start: int = 0) -> None:
    """``steps`` online transitions tagged [ONLINE_TAG at col 2, step index at col 0]; episodes of ``episode_len``."""
    for k in range(start, start + steps):
        obs = np.array([[k, k % episode_len, ONLINE_TAG]], dtype=np.float32)
        nxt = obs + np.array([[1.0, 1.0, 0.0]], dtype=np.float32)
        end = k % episode_len == episode_len - 1
        reward = np.array([100.0 if (end and success) else 0.0])
        buf.add(obs, nxt, np.zeros((1, 1)), reward, np.array([end]), [{"is_success": end and success}])


def _demo_flags(batch: object) -> np.ndarray:
    return batch.observations[:, 2].numpy() != ONLINE_TAG  # type: ignore[attr-defined]


@pytest.mark.parametrize("cls", [DemoMixReplayBuffer, R2DemoMixReplayBuffer, DemoMixNStepReplayBuffer])
@pytest.mark.parametrize(("batch_size", "fraction"), [(64, 0.5), (10, 0.25), (7, 0.1), (5, 0.5), (9, 1.0), (8, 0.0)])
def test_exact_demo_share(cls: type, batch_size: int, fraction: float) -> None:
    gamma = {} if cls is DemoMixReplayBuffer else {"gamma": 0.99}
    buf = cls(50, OBS, ACT, demo_fraction=fraction, demos=toy_demos(3, 4), **gamma)
    _add_online(buf, 30)
    want = round(batch_size * fraction)  # hand: 32, 2 (2.5 -> 2), 1 (0.7), 2 (2.5 -> 2), 9, 0
    assert want == demo_rows(batch_size, fraction)
    for seed in range(5):
        np.random.seed(seed)
        flags = _demo_flags(buf.sample(batch_size))
        assert len(flags) == batch_size
        assert flags.sum() == want
        assert not flags[: batch_size - want].any() and flags[batch_size - want :].all()  # online rows first


def test_demo_rows_hand_values() -> None:
    assert [demo_rows(n, 0.5) for n in (1, 2, 3, 4, 5, 6, 7)] == [0, 1, 2, 2, 2, 3, 4]
    assert demo_rows(256, 0.5) == 128 and demo_rows(64, 0.1) == 6 and demo_rows(64, 0.0) == 0


def test_demos_never_overwritten_while_the_online_ring_wraps() -> None:
    demos = toy_demos(2, 3)
    buf = R2DemoMixReplayBuffer(8, OBS, ACT, horizon=1, bonus=10.0, demos=demos, schedule_kwargs={"adaptive": False})
    store = buf.demo_buffer
    assert store is not None and store.buffer_size == 6
    before = {k: getattr(store, k).copy() for k in ("observations", "actions", "rewards", "dones")}
    _add_online(buf, 8 * 12 + 3)  # the online ring of 8 rows wraps 12 times
    assert buf.full and buf.pos == 3
    assert (buf.observations[:, 0, 2] == ONLINE_TAG).all()  # no demo row ever went into the online ring
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(store, k), v)
    np.testing.assert_array_equal(store.observations[:, 0], demos.observations)
    np.random.seed(0)
    batch = buf.sample(40)
    demo_obs = batch.observations[20:].numpy()
    assert {tuple(o) for o in demo_obs} <= {tuple(o) for o in demos.observations}


def test_add_demonstrations_writes_into_the_store() -> None:
    buf = DemoMixReplayBuffer(20, OBS, ACT, demo_fraction=0.5)
    _add_online(buf, 5)
    pos, online_obs = buf.pos, buf.observations.copy()
    assert add_demonstrations(buf, toy_demos(2, 3), relabel=False) == 6
    assert buf.pos == pos and buf.size() == 5 and buf.demo_size() == 6
    np.testing.assert_array_equal(buf.observations, online_obs)
    assert buf.demo_buffer is not None
    np.testing.assert_array_equal(buf.demo_buffer.rewards[:, 0], [0, 0, 100, 0, 0, 100])


def test_a_later_write_grows_the_store_and_keeps_the_first_demos() -> None:
    first, second = toy_demos(2, 3), toy_demos(3, 2, seed=1, reward=50.0)
    second.observations[:, 2] = 5.0  # tell the two sets apart
    buf = R2DemoMixNStepReplayBuffer(20, OBS, ACT, demos=first, horizon=1, bonus=10.0, gamma=0.5, n_steps=3,
                                     schedule_kwargs={"adaptive": False})  # fmt: skip
    store = buf.demo_buffer
    assert store is not None and store.buffer_size == 6 and store.full
    add_demonstrations(buf, second)
    grown = buf.demo_buffer
    assert grown is not None and grown.buffer_size == 12 and grown.full and buf.demo_size() == 12
    np.testing.assert_array_equal(grown.observations[:6, 0], first.observations)  # the first demos keep their rows
    np.testing.assert_array_equal(grown.observations[6:, 0], second.observations)
    np.testing.assert_array_equal(grown.raw_rewards[:, 0], [0, 0, 100, 0, 0, 100, 0, 50, 0, 50, 0, 50])
    np.testing.assert_array_equal(grown.rewards[:, 0], [0, 10, 100, 0, 10, 100, 10, 50, 10, 50, 10, 50])
    assert grown.schedule is buf.schedule and grown.gamma == 0.5
    # n-step sums stay inside each demo episode, old and new: never across the boundary
    buf.demo_fraction = 1.0
    np.random.seed(0)
    batch = buf.sample(64)
    rows = {tuple(o): k for k, o in enumerate(grown.observations[:, 0].tolist())}
    want = [0 + 0.5 * 10 + 0.25 * 100, 10 + 0.5 * 100, 100, 0 + 0.5 * 10 + 0.25 * 100, 10 + 0.5 * 100, 100,
            10 + 0.5 * 50, 50, 10 + 0.5 * 50, 50, 10 + 0.5 * 50, 50]  # fmt: skip
    got = batch.rewards[:, 0].numpy()
    idx = [rows[tuple(o)] for o in batch.observations.numpy().tolist()]
    np.testing.assert_allclose(got, [want[k] for k in idx])
    roomy = DemoMixReplayBuffer(20, OBS, ACT, demos=toy_demos(2, 3), demo_buffer_size=9)
    add_demonstrations(roomy, toy_demos(1, 3))
    assert roomy.demo_size() == 9 and roomy.demo_buffer.buffer_size == 9  # it had room: not grown


def test_demo_rewards_follow_the_one_schedule() -> None:
    # b = 10, L = 1, window 4, no decay: after k successful online episodes zeta = k/4, bonus 10(1 - k/4).
    buf = R2DemoMixReplayBuffer(
        100, OBS, ACT, horizon=1, bonus=10.0, demos=toy_demos(2, 3), schedule_kwargs={"window": 4, "decay": False}
    )
    store = buf.demo_buffer
    assert store is not None and store.schedule is buf.schedule
    np.testing.assert_array_equal(store.rewards[:, 0], [0, 10, 100, 0, 10, 100])
    for k, bonus in [(1, 7.5), (2, 5.0), (3, 2.5)]:
        _add_online(buf, 4, start=4 * (k - 1))
        assert buf.schedule.value == bonus
        np.random.seed(k)
        batch = buf.sample(16)  # the demo rows are synced at sample time
        np.testing.assert_array_equal(store.rewards[:, 0], [0, bonus, 100, 0, bonus, 100])
        online_bonus = buf.rewards[: buf.pos, 0][buf.bonus_mask[: buf.pos, 0]]
        np.testing.assert_array_equal(online_bonus, bonus)  # the online bonus rows: the same value
        demo_r = batch.rewards[8:, 0].numpy()
        assert set(demo_r.tolist()) <= {0.0, bonus, 100.0}
    assert buf.schedule.episodes == 3  # the demos are not counted in zeta


def test_fraction_zero_is_the_parent_buffer_draw_for_draw() -> None:
    mix = R2DemoMixReplayBuffer(30, OBS, ACT, demo_fraction=0.0, horizon=2, gamma=0.95)
    ref = R2ReplayBuffer(30, OBS, ACT, horizon=2, gamma=0.95)
    for buf in (mix, ref):
        _add_online(buf, 45)
    np.random.seed(3)
    a = mix.sample(32)
    np.random.seed(3)
    b = ref.sample(32)
    for x, y in zip(a, b, strict=True):
        assert (x is None and y is None) or th.equal(x, y)
    assert mix.demo_buffer is None  # no demos needed with demo_fraction=0


@pytest.mark.parametrize(
    ("cls", "ref_cls", "kw"),
    [
        (DemoMixNStepReplayBuffer, NStepReplayBuffer, {"n_steps": 3, "gamma": 0.9}),
        (R2DemoMixNStepReplayBuffer, R2NStepReplayBuffer, {"n_steps": 3, "gamma": 0.9, "horizon": 2}),
    ],
)
def test_nstep_online_part_is_sb3s_nstep_sample(cls: type, ref_cls: type, kw: dict) -> None:
    mix = cls(40, OBS, ACT, demo_fraction=0.25, demos=toy_demos(3, 5), **kw)
    ref = ref_cls(40, OBS, ACT, **kw)
    for buf in (mix, ref):
        _add_online(buf, 57, episode_len=5)  # wraps; episodes end inside n-step windows
    np.random.seed(11)
    got = mix.sample(16)
    np.random.seed(11)
    want = ref.sample(12)  # the online part is drawn first, with SB3's own code
    for x, y in zip(got, want, strict=True):
        assert th.equal(x[:12], y)
    assert got.discounts is not None and len(got.discounts) == 16


def test_nstep_sums_stay_inside_demo_episodes() -> None:
    # demos: 2 episodes of 3 steps, rewards 0, 0, 100; gamma 0.5, n = 3, raw rewards (relabel off)
    buf = DemoMixNStepReplayBuffer(
        10, OBS, ACT, demo_fraction=1.0, demos=toy_demos(2, 3), demo_options={"relabel": False}, n_steps=3, gamma=0.5
    )
    np.random.seed(0)
    batch = buf.sample(64)
    steps = batch.observations[:, 1].numpy().astype(int)  # step within the demo episode
    want = {0: 25.0, 1: 50.0, 2: 100.0}  # 100 * 0.5^(2 - step): never summed into the next episode
    np.testing.assert_allclose(batch.rewards[:, 0].numpy(), [want[s] for s in steps])
    assert batch.dones.all()  # every window ends at the episode's terminal step


def test_bad_inputs() -> None:
    for bad in (-0.1, 1.5, float("nan"), True, "0.5", None):
        with pytest.raises(InvalidParameterError, match="`demo_fraction` should be a number in \\[0, 1\\]"):
            DemoMixReplayBuffer(10, OBS, ACT, demo_fraction=bad)  # type: ignore[arg-type]
    for bad_size in (0, -3, 2.5, True):
        with pytest.raises(InvalidParameterError, match="demo_buffer_size"):
            DemoMixReplayBuffer(10, OBS, ACT, demo_buffer_size=bad_size)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="demo_options"):
        DemoMixReplayBuffer(10, OBS, ACT, demo_options=["relabel"])  # type: ignore[arg-type]
    buf = DemoMixReplayBuffer(10, OBS, ACT, demo_fraction=0.5)
    _add_online(buf, 3)
    with pytest.raises(NoDemonstrationsError, match="demo_fraction=0") as info:
        buf.sample(8)
    assert "4 demonstration rows" in str(info.value) and "add_demonstrations" in str(info.value)
    empty = DemoMixReplayBuffer(10, OBS, ACT, demo_fraction=0.5, demos=toy_demos(1, 3))
    with pytest.raises(Exception, match="no online transitions"):
        empty.sample(8)
    assert DemoMixReplayBuffer(10, OBS, ACT, demo_fraction=1.0, demos=toy_demos(1, 3)).sample(4).rewards.shape == (4, 1)


def test_save_and_load_replay_buffer_keep_the_demos(tmp_path) -> None:
    env = TaggedEnv(success_at=3, max_episode_steps=5, terminate_on_success=True)
    kw = dict(demo_fraction=0.5, demos=toy_demos(3, 3), horizon=1, gamma=0.95)
    model = SAC(
        "MlpPolicy",
        env,
        gamma=0.95,
        learning_starts=20,
        batch_size=8,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=R2DemoMixReplayBuffer,
        replay_buffer_kwargs=kw,
        seed=0,
    )
    model.learn(60)
    model.save_replay_buffer(tmp_path / "rb.pkl")
    other = SAC(
        "MlpPolicy",
        env,
        gamma=0.95,  # the buffer's gamma must be the model's
        learning_starts=20,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=R2DemoMixReplayBuffer,
        replay_buffer_kwargs={**kw, "demos": None},
        seed=1,
    )
    assert other.replay_buffer.demo_size() == 0
    other.load_replay_buffer(tmp_path / "rb.pkl")
    a, b = model.replay_buffer, other.replay_buffer
    assert b.demo_size() == 9 and b.size() == a.size()
    for k in ("observations", "actions", "rewards", "dones", "bonus_mask"):
        np.testing.assert_array_equal(getattr(b.demo_buffer, k), getattr(a.demo_buffer, k))
    assert b.demo_buffer.schedule is b.schedule  # the identity survives the pickle
    b.schedule = type(b.schedule).from_state_dict(b.schedule.state_dict())  # as a resume puts in a new object
    b.schedule.record_many([True] * 50)
    b.sample(8)
    assert b.demo_buffer.schedule is b.schedule
    assert np.isclose(b.demo_buffer.rewards[b.demo_buffer.bonus_mask].max(), b.schedule.value)


def test_model_save_and_load_keep_the_demos(tmp_path) -> None:
    env = TaggedEnv(success_at=3, max_episode_steps=5)
    demos = toy_demos(2, 4)
    model = TD3(
        "MlpPolicy",
        env,
        learning_starts=10,
        batch_size=8,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=DemoMixReplayBuffer,
        replay_buffer_kwargs={"demo_fraction": 0.5, "demos": demos, "demo_options": {"relabel": False}},
        seed=0,
    )
    model.learn(20)
    model.save(tmp_path / "m.zip")
    loaded = TD3.load(tmp_path / "m.zip", env=env)
    buf = loaded.replay_buffer
    assert isinstance(buf, DemoMixReplayBuffer) and buf.demo_fraction == 0.5 and buf.demo_size() == 8
    np.testing.assert_array_equal(buf.demo_buffer.observations[:, 0], demos.observations)
    np.testing.assert_array_equal(buf.demo_buffer.rewards[:, 0], demos.rewards)
    loaded.learn(20, reset_num_timesteps=False)  # and it trains on from there


@pytest.mark.parametrize("algo", [SAC, TD3, DDPG])
def test_off_policy_learners_run_with_the_demo_mix(algo: type) -> None:
    env = TaggedEnv(success_at=[3, None], max_episode_steps=6, terminate_on_success=True)
    model = algo(
        "MlpPolicy",
        env,
        gamma=0.95,
        learning_starts=50,
        batch_size=16,
        policy_kwargs={"net_arch": [8]},
        replay_buffer_class=R2DemoMixNStepReplayBuffer if algo is SAC else R2DemoMixReplayBuffer,
        replay_buffer_kwargs={
            "demo_fraction": 0.5,
            "demos": toy_demos(4, 3),
            "horizon": 2,
            "gamma": 0.95,
            **({"n_steps": 3} if algo is SAC else {}),
        },
        seed=0,
    )
    model.learn(300)
    buf = model.replay_buffer
    assert model.num_timesteps == 300 and buf.size() == 300 and buf.demo_size() == 12
    assert buf.schedule.episodes > 0 and buf.demo_buffer.schedule is buf.schedule


def test_a_store_made_after_the_model_discounts_with_the_online_gamma() -> None:
    for cls, kw in ((DemoMixNStepReplayBuffer, {}), (R2DemoMixNStepReplayBuffer, {"horizon": 1})):
        rb = {"demo_fraction": 1.0, "n_steps": 3, "gamma": 0.5, **kw}
        model = SAC("MlpPolicy", TaggedEnv(), gamma=0.5, policy_kwargs={"net_arch": [8]},
                    replay_buffer_class=cls, replay_buffer_kwargs=rb)  # fmt: skip
        add_demonstrations(model.replay_buffer, toy_demos(2, 3), relabel=False)  # no model on the stack now
        store = model.replay_buffer.demo_buffer
        assert store.gamma == model.replay_buffer.gamma == 0.5, cls
        np.random.seed(0)
        batch = model.replay_buffer.sample(32)
        steps = batch.observations[:, 1].numpy().astype(int)
        want = {0: 25.0, 1: 50.0, 2: 100.0}  # 100 · 0.5^(2 − step), raw rewards
        np.testing.assert_allclose(batch.rewards[:, 0].numpy(), [want[s] for s in steps])
