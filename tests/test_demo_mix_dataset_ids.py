"""The demo-mix buffers take a dataset id in ``demos=``, label it with the dataset's own R, and keep it on save/load."""

from __future__ import annotations

import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC, TD3

from r2wrap import InvalidParameterError, max_bonus
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixReplayBuffer

OBS = gym.spaces.Box(-10, 10, (3,), np.float32)
ACT = gym.spaces.Box(-2, 2, (1,), np.float32)
DATASET_ID = "test/tiny/small-r-v0"


class TinyEnv(gym.Env[np.ndarray, np.ndarray]):
    """The dataset's spaces: observation [0, step, 0], success on step 3 (reward 10)."""

    observation_space, action_space = OBS, ACT

    def __init__(self) -> None:
        self.t = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.t += 1
        done = self.t == 3
        return np.array([0, self.t, 0], np.float32), 10.0 * done, done, False, {"is_success": done}


@pytest.fixture(autouse=True)
def _one_torch_thread():
    before = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(before)


def _episode(k: int, n: int, reward: float) -> SimpleNamespace:
    last = np.arange(n) == n - 1
    return SimpleNamespace(
        observations=np.array([[k, t, 0] for t in range(n + 1)], np.float32),
        actions=np.full((n, 1), 2.0, np.float32),
        rewards=np.where(last, reward, 0.0),
        terminations=last,
        truncations=np.zeros(n, bool),
        infos={"success": np.append(np.zeros(n, bool), True)},
    )


def tiny_dataset(success_reward: float) -> Any:
    """A Minari dataset of two successful episodes (4 and 3 steps) whose metadata says R = ``success_reward``."""
    minari = pytest.importorskip("minari")
    from minari.data_collector import EpisodeBuffer

    eps = [_episode(0, 4, success_reward), _episode(1, 3, success_reward)]
    buffers = [
        EpisodeBuffer(id=i, seed=i, observations=e.observations, actions=e.actions, rewards=e.rewards,
                      terminations=e.terminations, truncations=e.truncations, infos=e.infos)
        for i, e in enumerate(eps)
    ]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = minari.create_dataset_from_buffers(
            DATASET_ID, buffers, action_space=ACT, observation_space=OBS, algorithm_name="scripted",
            author="r2wrap", code_permalink="-", description="-",
        )  # fmt: skip
    ds.storage.update_metadata({"success_reward": success_reward})
    return ds


def test_demos_given_as_a_dataset_keep_the_datasets_success_reward(r2_minari_path: Path) -> None:
    ds = tiny_dataset(10.0)
    b = max_bonus(10.0, 2, 0.95)
    for demos in (ds, DATASET_ID):
        buf = DemoMixReplayBuffer(100, OBS, ACT, demos=demos, demo_options={"horizon": 2, "gamma": 0.95})
        assert buf.demo_buffer is not None
        np.testing.assert_allclose(buf.demo_buffer.rewards[:7, 0], [0, b, b, 10, b, b, 10], rtol=1e-6)


def test_a_dataset_id_is_loaded_and_labelled_by_the_r2_store(r2_minari_path: Path) -> None:
    tiny_dataset(10.0)
    buf = R2DemoMixReplayBuffer(100, OBS, ACT, demos=DATASET_ID, horizon=1, success_reward=10.0, gamma=0.95)
    store = buf.demo_buffer
    assert store is not None and buf.demo_size() == 7
    b = store.schedule.value
    np.testing.assert_allclose(store.rewards[:7, 0], [0, 0, b, 10, 0, b, 10], rtol=1e-6)
    np.testing.assert_array_equal(store.actions[:7, 0, 0], np.ones(7))  # 2.0 in Box(-2, 2), SB3's scale
    with pytest.raises(InvalidParameterError, match="success_reward"):  # the R² buffer's R is 100
        R2DemoMixReplayBuffer(100, OBS, ACT, demos=DATASET_ID, horizon=1, gamma=0.95)


def test_an_unknown_dataset_id_is_refused_by_name(r2_minari_path: Path) -> None:
    with pytest.raises(InvalidParameterError, match="r2wrap/nowhere-v0/expert-v0"):
        DemoMixReplayBuffer(100, OBS, ACT, demos="r2wrap/nowhere-v0/expert-v0")


def test_model_save_and_load_rebuild_the_store_from_the_id(r2_minari_path: Path, tmp_path: Path) -> None:
    tiny_dataset(10.0)
    kw = {"demo_fraction": 0.5, "demos": DATASET_ID, "horizon": 1, "success_reward": 10.0, "gamma": 0.95}
    model = SAC("MlpPolicy", TinyEnv(), gamma=0.95, learning_starts=10, batch_size=8, policy_kwargs={"net_arch": [8]},
                replay_buffer_class=R2DemoMixReplayBuffer, replay_buffer_kwargs=kw, seed=0)  # fmt: skip
    model.learn(20)
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", env=TinyEnv())
    assert loaded.replay_buffer_kwargs["demos"] == DATASET_ID  # the id is what SB3 saved, not the arrays
    a, b = model.replay_buffer.demo_buffer, loaded.replay_buffer.demo_buffer
    for k in ("observations", "actions", "raw_rewards", "steps_to_end", "dones", "timeouts"):
        np.testing.assert_array_equal(getattr(b, k), getattr(a, k), err_msg=k)
    loaded.learn(10, reset_num_timesteps=False)


def test_save_replay_buffer_keeps_a_store_written_from_an_id(r2_minari_path: Path, tmp_path: Path) -> None:
    tiny_dataset(10.0)
    kw = {"demo_fraction": 0.5, "demos": DATASET_ID, "demo_options": {"gamma": 0.95, "horizon": 2}}
    model = TD3("MlpPolicy", TinyEnv(), learning_starts=10, batch_size=8, policy_kwargs={"net_arch": [8]},
                replay_buffer_class=DemoMixReplayBuffer, replay_buffer_kwargs=kw, seed=0)  # fmt: skip
    model.learn(15)
    model.save_replay_buffer(tmp_path / "rb.pkl")
    other = TD3("MlpPolicy", TinyEnv(), policy_kwargs={"net_arch": [8]}, replay_buffer_class=DemoMixReplayBuffer,
                replay_buffer_kwargs={**kw, "demos": None})  # fmt: skip
    other.load_replay_buffer(tmp_path / "rb.pkl")
    b = max_bonus(10.0, 2, 0.95)
    np.testing.assert_allclose(other.replay_buffer.demo_buffer.rewards[:7, 0], [0, b, b, 10, b, b, 10], rtol=1e-6)
    assert other.replay_buffer.size() == 15
