"""Demonstration loaders: one reading of how a dataset episode ended, the dataset's R, SB3's action scale."""

from __future__ import annotations

import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

from r2wrap import InvalidParameterError, max_bonus
from r2wrap.datasets import to_transitions
from r2wrap.episodes import EpisodeEnd
from r2wrap.sb3 import DemoMixReplayBuffer, R2ReplayBuffer, add_demonstrations
from r2wrap.transitions import Transitions

OBS = gym.spaces.Box(-10, 10, (3,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)
FIXED = dict(adaptive=False, decay=False)

# How an episode ends: (terminated, truncated, success flag) on its last step, and the end it is.
ENDS = {
    "success": (True, False, True, EpisodeEnd.SUCCESS),
    "failure": (True, False, False, EpisodeEnd.FAILURE),
    "cut": (False, True, False, EpisodeEnd.TRUNCATED),
    "cut_with_flag": (False, True, True, EpisodeEnd.TRUNCATED),  # a truncation is never a success
    "both_flags": (True, True, True, EpisodeEnd.SUCCESS),  # termination wins
    "stopped": (False, False, True, EpisodeEnd.ABANDONED),  # the recorder stopped it: no flag at all
}


def episode(k: int, n: int, kind: str, reward: float = 100.0) -> SimpleNamespace:
    """A Minari-like episode of ``n`` steps, observation [k, step, 0], action 2.0, ending as ``kind`` says."""
    term, trunc, flag, _ = ENDS[kind]
    last = np.arange(n) == n - 1
    return SimpleNamespace(
        observations=np.array([[k, t, 0] for t in range(n + 1)], np.float32),
        actions=np.full((n, 1), 2.0, np.float32),
        rewards=np.where(last & (kind in ("success", "both_flags")), reward, 0.0),
        terminations=last & term,
        truncations=last & trunc,
        infos={"success": np.append(np.zeros(n, bool), flag)},  # Minari: the reset info, then one per step
    )


def demos(kinds: list[str], n: int = 4) -> Transitions:
    return to_transitions([episode(k, n, kind) for k, kind in enumerate(kinds)], bonus=0.0)


# -- how a dataset episode ended -----------------------------------------------------------------
def test_episode_ends_reads_each_last_step_with_the_one_rule() -> None:
    from r2wrap.episodes import episode_ends

    kinds = list(ENDS)
    # Two steps per episode: the first runs on (its success flag on, which is read nowhere), the last ends as named.
    term, trunc, flag = (np.array([[False, ENDS[k][i]] for k in kinds]).reshape(-1) for i in range(3))
    flag[::2] = True
    assert episode_ends([2] * len(kinds), term, trunc, flag) == [ENDS[k][3] for k in kinds]


def test_to_transitions_gives_no_bonus_to_a_cut_whose_success_flag_is_on() -> None:
    t = to_transitions([episode(0, 4, "cut_with_flag"), episode(1, 4, "success")], horizon=2, bonus=5.0)
    assert t.rewards.tolist() == [0, 0, 0, 0, 0, 5, 5, 100]
    assert t.success.tolist() == [False] * 4 + [True] * 4


def test_to_transitions_reads_a_stopped_episode_as_no_success() -> None:
    t = to_transitions([episode(0, 3, "stopped"), episode(1, 3, "both_flags")], horizon=2, bonus=5.0)
    assert t.rewards.tolist() == [0, 0, 0, 5, 5, 100]


def sb3_buffers() -> dict[str, Any]:
    return {
        "ReplayBuffer": lambda: ReplayBuffer(100, OBS, ACT),
        "NStepReplayBuffer": lambda: NStepReplayBuffer(100, OBS, ACT, n_steps=3, gamma=0.95),
        "R2ReplayBuffer": lambda: R2ReplayBuffer(
            100, OBS, ACT, horizon=2, bonus=5.0, gamma=0.95, schedule_kwargs=FIXED
        ),
    }


@pytest.mark.parametrize("kind", list(sb3_buffers()))
def test_sb3_demo_cut_with_its_success_flag_on_gets_no_bonus(kind: str) -> None:
    # The transitions say success on every step of the cut episode, as a dataset with the flag on would.
    t = demos(["cut", "success"])
    t = Transitions(*(getattr(t, f) for f in ("observations", "actions", "rewards", "next_observations",
                    "terminations", "truncations", "steps_to_end")), np.ones(8, bool), t.is_demo)  # fmt: skip
    buf = sb3_buffers()[kind]()
    opts = {} if kind == "R2ReplayBuffer" else {"horizon": 2, "bonus": 5.0, "gamma": 0.95}
    add_demonstrations(buf, t, **opts)
    assert buf.rewards[:8, 0].tolist() == [0, 0, 0, 0, 0, 5, 5, 100]
    assert buf.timeouts[:8, 0].tolist() == [0, 0, 0, 1, 0, 0, 0, 0]  # the cut bootstraps
    assert buf.dones[:8, 0].tolist() == [0, 0, 0, 1, 0, 0, 0, 1]


def test_sb3_demos_given_as_buffer_option_give_no_bonus_to_a_cut_with_its_flag_on() -> None:
    dataset = [episode(0, 4, "cut_with_flag"), episode(1, 4, "success")]
    buf = DemoMixReplayBuffer(
        100, OBS, ACT, demo_fraction=0.5, demos=dataset, demo_options=dict(horizon=2, bonus=5.0, gamma=0.95)
    )
    assert buf.demo_buffer is not None
    assert buf.demo_buffer.rewards[:8, 0].tolist() == [0, 0, 0, 0, 0, 5, 5, 100]


def test_sb3_demo_stopped_without_a_flag_is_a_cut_not_a_join() -> None:
    buf = ReplayBuffer(100, OBS, ACT)
    add_demonstrations(buf, demos(["stopped", "success"], n=3), horizon=2, bonus=5.0, gamma=0.95)
    assert buf.rewards[:6, 0].tolist() == [0, 0, 0, 5, 5, 100]
    assert buf.dones[:6, 0].tolist() == [0, 0, 1, 0, 0, 1]
    assert buf.timeouts[:6, 0].tolist() == [0, 0, 1, 0, 0, 0]


def test_every_dataset_reader_agrees_on_every_kind_of_end() -> None:
    torch = pytest.importorskip("torch")
    pytest.importorskip("torchrl")
    from r2wrap.torchrl import R2ReplayBuffer as TorchR2ReplayBuffer
    from r2wrap.torchrl import add_demonstrations as torch_add

    kinds = list(ENDS)
    dataset = [episode(k, 3, kind) for k, kind in enumerate(kinds)]
    want = [5, 5, 100] + [0] * 9 + [5, 5, 100] + [0] * 3  # success, failure, cut, cut_with_flag, both, stopped
    assert to_transitions(dataset, horizon=2, bonus=5.0).rewards.tolist() == want
    sb3 = ReplayBuffer(100, OBS, ACT)
    add_demonstrations(sb3, dataset, horizon=2, bonus=5.0, gamma=0.95)
    assert sb3.rewards[:18, 0].tolist() == want
    rb = TorchR2ReplayBuffer(capacity=100, horizon=2, gamma=0.95, bonus=5.0, schedule_kwargs=FIXED)
    torch_add(rb, dataset)
    assert rb.labelled_rewards(demos=True).tolist() == want
    d = rb.demos
    assert d is not None
    assert d["next", "is_success"].reshape(-1).nonzero().reshape(-1).tolist() == [2, 14]
    bootstrap = (d["next", "truncated"] & ~d["next", "terminated"]).reshape(-1)
    assert bootstrap.nonzero().reshape(-1).tolist() == [8, 11, 17]  # the two cuts and the stopped one
    assert torch.equal(d["next", "done"].reshape(-1), torch.as_tensor(sb3.dones[:18, 0] > 0))


# -- the dataset's R -----------------------------------------------------------------------------
def minari_dataset(root: Path, success_reward: float) -> Any:
    minari = pytest.importorskip("minari")
    from minari.data_collector import EpisodeBuffer

    eps = [episode(0, 4, "success", success_reward), episode(1, 3, "success", success_reward)]
    buffers = [
        EpisodeBuffer(id=i, seed=i, observations=e.observations, actions=e.actions, rewards=e.rewards,
                      terminations=e.terminations, truncations=e.truncations, infos=e.infos)
        for i, e in enumerate(eps)
    ]  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ds = minari.create_dataset_from_buffers(
            "test/tiny/small-r-v0", buffers, action_space=gym.spaces.Box(-2, 2, (1,), np.float32),
            observation_space=OBS, algorithm_name="scripted", author="r2wrap", code_permalink="-", description="-",
        )  # fmt: skip
    ds.storage.update_metadata({"success_reward": success_reward})
    return ds


def test_sb3_plain_buffer_bonus_defaults_to_the_bound_for_the_datasets_success_reward(r2_minari_path: Path) -> None:
    ds = minari_dataset(r2_minari_path, 10.0)
    buf = ReplayBuffer(100, OBS, gym.spaces.Box(-2, 2, (1,), np.float32))
    add_demonstrations(buf, ds, horizon=2, gamma=0.95)
    b = max_bonus(10.0, 2, 0.95)
    np.testing.assert_allclose(buf.rewards[:7, 0], [0, b, b, 10, b, b, 10], rtol=1e-6)


def test_sb3_demo_store_bonus_defaults_to_the_bound_for_the_datasets_success_reward(r2_minari_path: Path) -> None:
    ds = minari_dataset(r2_minari_path, 10.0)
    buf = DemoMixReplayBuffer(100, OBS, gym.spaces.Box(-2, 2, (1,), np.float32), demo_fraction=0.5)
    add_demonstrations(buf, ds, horizon=2, gamma=0.95)
    assert buf.demo_buffer is not None
    b = max_bonus(10.0, 2, 0.95)
    np.testing.assert_allclose(buf.demo_buffer.rewards[:7, 0], [0, b, b, 10, b, b, 10], rtol=1e-6)


def test_sb3_r2_buffer_refuses_a_dataset_of_another_success_reward(r2_minari_path: Path) -> None:
    ds = minari_dataset(r2_minari_path, 10.0)
    buf = R2ReplayBuffer(100, OBS, gym.spaces.Box(-2, 2, (1,), np.float32), horizon=2, gamma=0.95)
    with pytest.raises(InvalidParameterError, match="success_reward"):
        add_demonstrations(buf, ds)
    assert buf.size() == 0


def test_torchrl_plain_buffer_bonus_defaults_to_the_bound_for_the_datasets_success_reward(r2_minari_path: Path) -> None:
    pytest.importorskip("torchrl")
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from r2wrap.torchrl import R2ReplayBuffer as TorchR2ReplayBuffer
    from r2wrap.torchrl import add_demonstrations as torch_add

    ds = minari_dataset(r2_minari_path, 10.0)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100))
    torch_add(rb, ds, horizon=2, gamma=0.95)
    b = max_bonus(10.0, 2, 0.95)
    rewards = rb.storage[: len(rb)]["next", "reward"].reshape(-1).tolist()
    np.testing.assert_allclose(rewards, [0, b, b, 10, b, b, 10], rtol=1e-6)
    with pytest.raises(InvalidParameterError, match="success_reward"):
        torch_add(TorchR2ReplayBuffer(capacity=100, horizon=2, gamma=0.95), ds)


# -- SB3's action scale --------------------------------------------------------------------------
class BoxActionEnv(gym.Env[np.ndarray, np.ndarray]):
    """Observation [0, step, 0], actions in Box(-2, 2) (or ``action_space``), success on step 3."""

    def __init__(self, action_space: gym.spaces.Space[Any] | None = None) -> None:
        self.observation_space = OBS
        self.action_space = action_space or gym.spaces.Box(-2, 2, (1,), np.float32)
        self.t = 0

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(3, np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.t += 1
        done = self.t == 3
        return np.array([0, self.t, 0], np.float32), 100.0 * done, done, False, {"is_success": done}


@pytest.mark.parametrize("algo", ["SAC", "TD3", "DDPG"])
def test_demo_actions_are_stored_scaled_as_sb3_stores_its_own(algo: str) -> None:
    import stable_baselines3 as sb3

    model = getattr(sb3, algo)("MlpPolicy", BoxActionEnv(), learning_starts=100, buffer_size=100, seed=0)
    model.learn(6)  # random warm-up actions, stored as SB3 stores them: scaled to [-1, 1]
    online = model.replay_buffer.actions[:6, 0, 0]
    assert np.abs(online).max() <= 1 and np.abs(online).max() > 0.5
    t = demos(["success", "success"])
    t = Transitions(t.observations, np.array([[2.0], [-2.0], [1.0], [0.0]] * 2, np.float32),
                    *(getattr(t, f) for f in ("rewards", "next_observations", "terminations", "truncations",
                                              "steps_to_end", "success", "is_demo")))  # fmt: skip
    add_demonstrations(model.replay_buffer, t, horizon=2, bonus=5.0, gamma=model.gamma)
    stored = model.replay_buffer.actions[6:14, 0]
    np.testing.assert_allclose(stored, model.policy.scale_action(t.actions))
    assert stored[:4, 0].tolist() == [1.0, -1.0, 0.5, 0.0]


def test_demo_actions_of_a_discrete_space_are_stored_as_they_are() -> None:
    from stable_baselines3 import DQN

    model = DQN("MlpPolicy", BoxActionEnv(gym.spaces.Discrete(3)), learning_starts=100, buffer_size=100, seed=0)
    t = demos(["success"])
    t = Transitions(t.observations, np.array([0, 2, 1, 2]),
                    *(getattr(t, f) for f in ("rewards", "next_observations", "terminations", "truncations",
                                              "steps_to_end", "success", "is_demo")))  # fmt: skip
    add_demonstrations(model.replay_buffer, t, horizon=2, bonus=5.0, gamma=model.gamma)
    assert model.replay_buffer.actions[:4, 0, 0].tolist() == [0, 2, 1, 2]


def test_bc_learners_see_demo_actions_in_the_policys_scale() -> None:
    from r2wrap.baselines import build

    model, _ = build("bc", BoxActionEnv(), demos=demos(["success"]), seed=0, hyper={"net_arch": [8]})
    assert model.demo_buffer.actions[:4, 0, 0].tolist() == [1.0] * 4  # 2.0 in Box(-2, 2)
    pi = model.actor(model.policy.obs_to_tensor(np.zeros(3, np.float32))[0], deterministic=True)
    assert float(pi.detach().abs().max()) <= 1  # the actor's output scale, which the BC loss compares with
