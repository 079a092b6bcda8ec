"""The demo mix for Dict observations (DictReplayBuffer, the R² Dict buffer) and SB3's HerReplayBuffer, on FetchReach:
the exact demo share of every batch, demos never overwritten, HER's goals on the online part only, save/load."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th

from r2wrap.datasets import build_dataset, iter_episodes, load
from r2wrap.sb3.demo_mix import (
    DemoMixDictReplayBuffer,
    DemoMixHerReplayBuffer,
    R2DemoMixDictReplayBuffer,
    demo_rows,
)
from r2wrap.tasks import make_env

pytest.importorskip("gymnasium_robotics")
pytest.importorskip("minari")
sb3 = pytest.importorskip("stable_baselines3")

TASK = "robotics/FetchReach-v4"
DS = "r2wrap/robotics-FetchReach-v4/expert-v0"
KEYS = ("achieved_goal", "desired_goal", "observation")
ONLINE = 9.0  # online rows carry 9 in every desired_goal entry; the demos' goals are Fetch's (about 1)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


@pytest.fixture
def fetch_demos(r2_minari_path: Path) -> Any:
    build_dataset(TASK, episodes=3, seed=0, progress=False)
    return load(DS)


def _demo_arrays(ds: Any) -> tuple[dict[str, np.ndarray], list[int]]:
    episodes = list(iter_episodes(ds))
    obs = {k: np.concatenate([ep.observations[k][:-1] for ep in episodes]) for k in KEYS}
    return obs, [len(ep.rewards) for ep in episodes]


def _add_online(buf: Any, steps: int, env: Any) -> None:
    """``steps`` online rows tagged ONLINE in desired_goal; episodes of 10 steps cut by the time limit."""
    space = env.observation_space
    for k in range(steps):
        obs = {key: np.full((1, *space[key].shape), ONLINE if key == "desired_goal" else k, np.float32) for key in KEYS}
        end = k % 10 == 9
        info = {"is_success": False, "TimeLimit.truncated": end}
        buf.add(obs, obs, np.zeros((1, 4)), np.zeros(1), np.array([end]), [info])


@pytest.mark.parametrize("cls", [DemoMixDictReplayBuffer, R2DemoMixDictReplayBuffer])
@pytest.mark.parametrize(("batch_size", "fraction"), [(64, 0.5), (10, 0.25), (9, 1.0)])
def test_dict_demo_mix_draws_the_exact_share_and_keeps_the_demos(
    fetch_demos: Any, cls: type, batch_size: int, fraction: float
) -> None:
    env = make_env(TASK, gamma=0.95)
    r2 = {"horizon": 2, "bonus": 10.0, "gamma": 0.95}
    kw = r2 if cls is R2DemoMixDictReplayBuffer else {"demo_options": {**r2, "bonus": 10.0}}
    buf = cls(20, env.observation_space, env.action_space, demo_fraction=fraction, demos=fetch_demos, **kw)
    demo_obs, lengths = _demo_arrays(fetch_demos)
    n = sum(lengths)
    assert buf.demo_size() == n
    _add_online(buf, 75, env)  # the online ring of 20 rows wraps three times
    store = buf.demo_buffer
    for key in KEYS:
        np.testing.assert_array_equal(store.observations[key][:n, 0], demo_obs[key])  # never overwritten
    k = demo_rows(batch_size, fraction)
    for seed in range(3):
        np.random.seed(seed)
        batch = buf.sample(batch_size)
        online = (batch.observations["desired_goal"] == ONLINE).all(dim=1).numpy()
        assert online[: batch_size - k].all() and not online[batch_size - k :].any()
        assert set(batch.observations) == set(KEYS) and batch.rewards.shape == (batch_size, 1)
    b = 10.0  # both forms: 0 ... 0, b on the L = 2 steps before the success, R on it
    want = np.concatenate([[0.0] * (m - 3) + [b, b, 100.0] for m in lengths])
    np.testing.assert_allclose(store.rewards[:n, 0], want)


def _her_model(env: Any, demos: Any, fraction: float = 0.5, **kw: Any) -> Any:
    rb = {"demo_fraction": fraction, "demos": demos, "demo_options": {"horizon": 2, "bonus": 10.0, "gamma": 0.95},
          "n_sampled_goal": 4, "goal_selection_strategy": "future", **kw}  # fmt: skip
    return sb3.SAC("MultiInputPolicy", env, replay_buffer_class=DemoMixHerReplayBuffer, replay_buffer_kwargs=rb,
                   learning_starts=60, batch_size=16, buffer_size=120, gamma=0.95, policy_kwargs={"net_arch": [8]},
                   seed=0)  # fmt: skip


def test_her_demo_mix_relabels_the_online_part_only(fetch_demos: Any) -> None:
    env = make_env(TASK, seed=0, gamma=0.95)
    model = _her_model(env, fetch_demos)
    buf = model.replay_buffer
    demo_obs, lengths = _demo_arrays(fetch_demos)
    n = sum(lengths)
    assert type(buf.demo_buffer) is sb3.common.buffers.DictReplayBuffer and buf.demo_size() == n
    model.learn(170)  # the online ring of 120 rows wraps; episodes of 50 steps
    store = buf.demo_buffer
    for key in KEYS:
        np.testing.assert_array_equal(store.observations[key][:n, 0], demo_obs[key])
    np.random.seed(0)
    batch = buf.sample(64)
    demo_goals = {tuple(g) for g in demo_obs["desired_goal"].round(6).tolist()}
    goals = batch.observations["desired_goal"].numpy().round(6)
    # The demo part keeps each row's recorded goal and reward; the online part is HER's, virtual goals among them.
    assert all(tuple(g) in demo_goals for g in goals[32:].tolist())
    achieved = batch.next_observations["achieved_goal"].numpy()
    reached = np.linalg.norm(achieved[32:] - goals[32:], axis=1) < 0.05
    demo_rewards = batch.rewards[32:, 0].numpy()
    assert set(np.unique(demo_rewards).tolist()) <= {0.0, 10.0, 100.0}
    assert (demo_rewards[reached] == 100.0).all() or not reached.any()
    # HER's part: each goal is an online episode's own or one it achieved (a virtual goal), some of them virtual.
    size = buf.size()
    stored = {tuple(g) for g in buf.observations["desired_goal"][:size, 0].round(6).tolist()}
    achieved_online = {tuple(g) for g in buf.next_observations["achieved_goal"][:size, 0].round(6).tolist()}
    online_goals = [tuple(g) for g in goals[:32].tolist()]
    assert all(g in stored | achieved_online for g in online_goals)
    assert any(g in achieved_online and g not in stored for g in online_goals)
    assert not any(g in demo_goals for g in online_goals)


def test_her_demo_mix_save_and_load(fetch_demos: Any, tmp_path: Path) -> None:
    env = make_env(TASK, seed=0, gamma=0.95)
    model = _her_model(env, DS)
    model.learn(70)
    model.save_replay_buffer(tmp_path / "rb.pkl")
    model.save(tmp_path / "m.zip")
    loaded = sb3.SAC.load(tmp_path / "m.zip", env=env)  # the store is written again from the id
    a, b = model.replay_buffer.demo_buffer, loaded.replay_buffer.demo_buffer
    for key in KEYS:
        np.testing.assert_array_equal(b.observations[key], a.observations[key])
    np.testing.assert_array_equal(b.rewards, a.rewards)
    loaded.load_replay_buffer(tmp_path / "rb.pkl")
    buf = loaded.replay_buffer
    assert isinstance(buf, DemoMixHerReplayBuffer) and buf.size() == 70 and buf.demo_size() == a.size()
    np.testing.assert_array_equal(buf.demo_buffer.rewards, a.rewards)
    loaded.learn(40, reset_num_timesteps=False)
    assert buf.demo_size() == a.size()


# -- through build(): r2wrap train's methods on Fetch ------------------------------------------------------
TINY = {"net_arch": [8], "batch_size": 16, "learning_starts": 60, "buffer_size": 2000}


@pytest.mark.parametrize(
    ("method", "her", "cls"),
    [("r2", False, R2DemoMixDictReplayBuffer), ("demo", False, DemoMixDictReplayBuffer),
     ("r2", True, DemoMixHerReplayBuffer), ("demo", True, DemoMixHerReplayBuffer)],
)  # fmt: skip
def test_dict_methods_take_the_demo_mix(fetch_demos: Any, method: str, her: bool, cls: type) -> None:
    from r2wrap.baselines import build
    from r2wrap.sb3 import R2Callback

    hyper = {**TINY, "her": her, "demo_fraction": 0.5}
    model, callbacks = build(method, make_env(TASK, seed=0, gamma=0.95), demos=fetch_demos, seed=0, hyper=hyper)
    buf = model.replay_buffer
    assert type(buf) is cls and buf.demo_fraction == 0.5 and buf.demo_size() == sum(_demo_arrays(fetch_demos)[1])
    assert any(isinstance(c, R2Callback) for c in callbacks) == (method == "r2" and her)
    if her:
        assert (buf.n_sampled_goal, buf.goal_selection_strategy.name) == (4, "FUTURE")
    model.learn(80, callback=callbacks)
    assert buf.size() == 80
    demo_rewards = buf.demo_buffer.rewards[: buf.demo_size(), 0]
    assert (demo_rewards > 0).sum() > len(_demo_arrays(fetch_demos)[1]) or method == "demo"  # R² labels for r2


def test_her_with_the_demos_apart_needs_a_finished_online_episode_first(fetch_demos: Any) -> None:
    from r2wrap.baselines import build
    from r2wrap.errors import InvalidParameterError

    hyper = {**TINY, "learning_starts": 10, "her": True, "demo_fraction": 0.5}
    with pytest.raises(InvalidParameterError, match=r"`learning_starts`=10 with her=true and the demos kept apart"):
        build("r2", make_env(TASK, seed=0, gamma=0.95), demos=fetch_demos, seed=0, hyper=hyper)
