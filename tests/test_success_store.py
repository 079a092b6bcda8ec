"""Online successes in the demo store (``success_store=K``): which episodes enter, their labels, the cap, saving, ζ."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC

from r2wrap import max_bonus
from r2wrap.baselines._toy import toy_demos
from r2wrap.errors import InvalidParameterError
from r2wrap.sb3 import EpisodeCutCallback, add_demonstrations
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixNStepReplayBuffer, R2DemoMixReplayBuffer
from r2wrap.testing.envs import TaggedEnv
from r2wrap.wrapper import RewardRelabelWrapper
from tests._online_episodes import Online

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
FIXED = {"adaptive": False, "decay": False}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


def shelf_rows(buf: Any) -> slice:
    """The store rows the online successes hold (after the demos)."""
    start = buf._demo_rows
    return slice(start, start + buf.success_size())


def r2_buffer(cap: int, **kw: Any) -> R2DemoMixReplayBuffer:
    kw = {"horizon": 2, "bonus": 5.0, "schedule_kwargs": FIXED, **kw}
    return R2DemoMixReplayBuffer(64, OBS, ACT, demo_fraction=0.5, demos=toy_demos(2, 3), success_store=cap, **kw)


@pytest.mark.parametrize("kind", ["r2", "plain"])
def test_only_successful_online_episodes_enter_the_store(kind: str) -> None:
    if kind == "r2":
        buf: Any = r2_buffer(100)
    else:
        buf = DemoMixReplayBuffer(64, OBS, ACT, demos=toy_demos(2, 3), success_store=100,
                                  demo_options={"relabel": False})  # fmt: skip
    online = Online(buf)
    for k, length in (("success", 4), ("failure", 3), ("truncated", 5), ("abandoned", 2), ("success", 3)):
        online.run(k, length)
    store = buf.demo_buffer
    assert buf.success_size() == 7 and buf.demo_size() == 6 + 7
    rows = shelf_rows(buf)
    # episode 101 (a success), then 105: the failure, the truncation and the abandoned one never entered,
    # and the success after the abandonment holds its own 3 steps only
    assert store.observations[rows, 0, 0].tolist() == [101] * 4 + [105] * 3
    assert store.observations[rows, 0, 1].tolist() == [0, 1, 2, 3, 0, 1, 2]
    np.testing.assert_allclose(store.actions[rows, 0, 0], [0, 0.1, 0.2, 0.3, 0, 0.1, 0.2], atol=1e-7)
    assert store.dones[rows, 0].tolist() == [0, 0, 0, 1, 0, 0, 1] and not store.timeouts[rows, 0].any()
    np.testing.assert_array_equal(store.next_observations[rows, 0, 1], store.observations[rows, 0, 1] + 1)


def test_online_successes_get_r2_labels_from_the_one_schedule() -> None:
    buf = r2_buffer(100)
    online = Online(buf)
    online.run("success", 4)
    store, rows = buf.demo_buffer, shelf_rows(buf)
    assert store.rewards[rows, 0].tolist() == [0, 5, 5, 100]  # the bonus on the last L = 2 non-final steps
    assert store.steps_to_end[rows, 0].tolist() == [-1, 2, 1, 0]
    assert store.rewards[:6, 0].tolist() == [5, 5, 100, 5, 5, 100]  # as the demos' (3 steps: L = 2 covers both)

    adaptive = r2_buffer(100, bonus=10.0, schedule_kwargs={"adaptive": True, "decay": False})
    online = Online(adaptive)
    for k in ("success", "failure", "success", "failure"):
        online.run(k, 3)
    np.random.seed(0)
    adaptive.sample(8)  # the store follows the schedule before each demo sample
    store, rows = adaptive.demo_buffer, shelf_rows(adaptive)
    b = adaptive.schedule.value
    assert 0 < b < 10.0  # b·(1 − ζ) with ζ = 2/4 here
    np.testing.assert_allclose(store.rewards[rows, 0], [b, b, 100, b, b, 100], rtol=1e-6)
    np.testing.assert_allclose(store.rewards[:6, 0], [b, b, 100, b, b, 100], rtol=1e-6)


def test_a_plain_store_labels_online_successes_as_its_demos() -> None:
    b = max_bonus(100.0, 2, 0.95)
    buf = DemoMixReplayBuffer(64, OBS, ACT, demos=toy_demos(1, 3), success_store=50,
                              demo_options={"horizon": 2, "gamma": 0.95})  # fmt: skip
    Online(buf).run("success", 4)
    np.testing.assert_allclose(buf.demo_buffer.rewards[:7, 0], [b, b, 100, 0, b, b, 100], rtol=1e-6)


def test_the_cap_evicts_the_oldest_online_episodes_and_never_the_demos() -> None:
    buf = r2_buffer(10)
    demos_before = {k: getattr(buf.demo_buffer, k)[:6].copy() for k in ("observations", "actions", "rewards", "dones")}
    online = Online(buf)
    for _ in range(3):
        online.run("success", 4)  # episodes 101, 102, 103: 12 transitions, the cap is 10
    shelf = buf.success_shelf
    assert buf.success_size() == 8 and (shelf.admitted, shelf.evicted) == (3, 1)
    assert buf.demo_buffer.observations[shelf_rows(buf), 0, 0].tolist() == [102] * 4 + [103] * 4
    online.run("success", 11)  # longer than the cap: never kept, nothing evicted for it
    assert (shelf.admitted, shelf.evicted) == (3, 1) and buf.success_size() == 8
    online.run("success", 2)  # fits beside 102 and 103: 10 transitions
    assert buf.demo_buffer.observations[shelf_rows(buf), 0, 0].tolist() == [102] * 4 + [103] * 4 + [105] * 2
    online.run("success", 3)  # 102 goes
    assert buf.demo_buffer.observations[shelf_rows(buf), 0, 0].tolist() == [103] * 4 + [105] * 2 + [106] * 3
    for k, before in demos_before.items():
        np.testing.assert_array_equal(getattr(buf.demo_buffer, k)[:6], before, err_msg=k)
    assert buf.demo_size() == 6 + 9


def test_the_demo_share_stays_exact_and_draws_the_successes_too() -> None:
    buf = r2_buffer(100)
    buf_small = Online(buf)
    for _ in range(3):
        buf_small.run("success", 4)
    later = Online(buf, tag=8.0)
    for _ in range(30):
        later.run("failure", 3)  # 90 rows: the online ring of 64 holds only these now
    seen = set()
    for seed in range(5):
        np.random.seed(seed)
        tags = buf.sample(64).observations[:, 2].numpy()
        assert (tags[:32] == 8.0).all()  # the online rows
        assert np.isin(tags[32:], [0.0, 7.0]).all()  # the store's: demos (0) and online successes (7)
        seen |= set(tags[32:].tolist())
    assert seen == {0.0, 7.0}


def test_zeta_counts_each_online_episode_once() -> None:
    kinds = ["success", "failure", "truncated", "abandoned", "success", "success", "failure"]
    bufs = [r2_buffer(cap, bonus=10.0, schedule_kwargs={"adaptive": True}) for cap in (0, 40)]
    for buf in bufs:
        online = Online(buf)
        for k in kinds:
            online.run(k, 3)
    off, on = bufs
    assert on.success_size() == 9 and off.success_size() == 0
    assert on.schedule.state_dict() == off.schedule.state_dict()
    assert on.schedule.episodes == 6  # every real end once; the abandoned episode not at all
    for k in ("observations", "actions", "rewards", "dones", "timeouts", "raw_rewards", "bonus_mask"):
        np.testing.assert_array_equal(getattr(on, k), getattr(off, k), err_msg=k)


def test_nstep_sums_stop_at_the_end_of_each_online_success() -> None:
    buf = R2DemoMixNStepReplayBuffer(64, OBS, ACT, demo_fraction=1.0, demos=toy_demos(1, 3), success_store=50,
                                     n_steps=3, gamma=0.5, horizon=1, bonus=4.0, schedule_kwargs=FIXED)  # fmt: skip
    online = Online(buf)
    online.run("success", 3)
    online.run("success", 3)
    np.random.seed(0)
    batch = buf.sample(64)
    ep, step = batch.observations[:, 0].numpy(), batch.observations[:, 1].numpy()
    want = {0: 0 + 0.5 * 4 + 0.25 * 100, 1: 4 + 0.5 * 100, 2: 100.0}  # never past an episode's success
    np.testing.assert_allclose(batch.rewards[:, 0].numpy(), [want[int(s)] for s in step], rtol=1e-6)
    assert set(ep.tolist()) == {0.0, 101.0, 102.0}


def test_reset_empties_the_online_successes_and_keeps_the_demos() -> None:
    buf = r2_buffer(100)
    Online(buf).run("success", 4)
    buf.reset()
    assert buf.success_size() == 0 and buf.demo_size() == 6 and buf.size() == 0
    Online(buf).run("success", 2)
    assert buf.demo_buffer.observations[shelf_rows(buf), 0, 1].tolist() == [0, 1]


def test_demos_written_later_go_before_the_online_successes() -> None:
    buf = r2_buffer(100)
    online = Online(buf)
    online.run("success", 4)
    add_demonstrations(buf, toy_demos(1, 5))
    assert buf.demo_size() == 6 + 5 + 4
    obs = buf.demo_buffer.observations[:15, 0]
    assert obs[:6, 2].tolist() == [0] * 6 and obs[6:11, 1].tolist() == [0, 1, 2, 3, 4]  # both demo sets
    assert obs[11:, 0].tolist() == [101] * 4  # the online success after them
    online.run("success", 2)
    assert buf.demo_buffer.observations[shelf_rows(buf), 0, 0].tolist() == [101] * 4 + [102] * 2


def test_a_store_without_demos_starts_with_the_first_success() -> None:
    buf = R2DemoMixReplayBuffer(64, OBS, ACT, demo_fraction=0.5, success_store=20, horizon=2, bonus=5.0,
                                schedule_kwargs=FIXED)  # fmt: skip
    online = Online(buf)
    online.run("failure", 3)
    assert buf.demo_size() == 0
    online.run("success", 4)
    assert buf.demo_size() == 4 and buf.demo_buffer.rewards[:4, 0].tolist() == [0, 5, 5, 100]
    assert buf.sample(8).observations.shape == (8, 3)


def test_bad_success_store_is_refused_by_name() -> None:
    for bad in (-1, 1.5, True, "10"):
        with pytest.raises(InvalidParameterError, match="success_store"):
            r2_buffer(bad)  # type: ignore[arg-type]


def test_save_and_load_replay_buffer_keep_the_online_successes(tmp_path: Path) -> None:
    env = RewardRelabelWrapper(TaggedEnv(success_at=3, max_episode_steps=5), horizon=1, gamma=0.95)
    kw = {"demo_fraction": 0.5, "demos": toy_demos(2, 3), "horizon": 1, "gamma": 0.95, "success_store": 12}
    model = SAC("MlpPolicy", env, gamma=0.95, learning_starts=10, batch_size=8, policy_kwargs={"net_arch": [8]},
                replay_buffer_class=R2DemoMixReplayBuffer, replay_buffer_kwargs=kw, seed=0)  # fmt: skip
    model.learn(40)
    a = model.replay_buffer
    assert a.success_size() == 12 and a.success_shelf.evicted > 0  # episodes of 3 steps, each a success
    model.save_replay_buffer(tmp_path / "rb.pkl")
    other = SAC("MlpPolicy", env, gamma=0.95, learning_starts=10, batch_size=8, policy_kwargs={"net_arch": [8]},
                replay_buffer_class=R2DemoMixReplayBuffer, replay_buffer_kwargs={**kw, "demos": None})  # fmt: skip
    other.load_replay_buffer(tmp_path / "rb.pkl")
    b = other.replay_buffer
    assert b.success_size() == 12 and b.demo_size() == 6 + 12
    for k in ("observations", "actions", "rewards", "dones", "steps_to_end"):
        np.testing.assert_array_equal(getattr(b.demo_buffer, k), getattr(a.demo_buffer, k), err_msg=k)
    admitted = b.success_shelf.admitted
    other.learn(9, reset_num_timesteps=False, callback=EpisodeCutCallback())  # cuts the episode the reset abandons
    assert b.success_shelf.admitted == admitted + 3 and b.success_size() == 12
    np.testing.assert_array_equal(b.demo_buffer.observations[:6], a.demo_buffer.observations[:6])
