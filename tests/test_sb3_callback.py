"""R2Callback end to end with SB3 SAC and TD3, n_envs=2, ring wrap, HER, save/load, bad input."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO, SAC, TD3, HerReplayBuffer
from stable_baselines3.common.buffers import DictReplayBuffer, ReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.logger import configure

import r2wrap
from r2wrap import InvalidParameterError
from r2wrap.sb3 import R2Callback, R2ReplayBuffer
from r2wrap.testing.envs import TaggedEnv
from tests._reference import expected_reward

PATTERNS = {0: [3, None, 5, 2], 1: [4, 6, None]}  # success step per episode, per env index
MAX_STEPS = 7


def small() -> dict:
    """Tiny nets and no training: these tests inspect the buffer (a fresh dict: SB3 mutates it)."""
    return {"learning_starts": 10_000, "policy_kwargs": {"net_arch": [8]}, "seed": 0}


def tagged_vec_env(n_envs: int = 2, subproc: bool = False, **wrapper_kwargs):
    def make(i: int):
        return lambda: r2wrap.RewardRelabelWrapper(
            TaggedEnv(success_at=PATTERNS[i], max_episode_steps=MAX_STEPS, env_id=i), **wrapper_kwargs
        )

    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if subproc:
        return SubprocVecEnv([make(i) for i in range(n_envs)], start_method="fork")
    return DummyVecEnv([make(i) for i in range(n_envs)])


def check_buffer(model, horizon: int, bonus: float) -> int:
    """Every stored transition's reward against the truth of its episode; returns how many checked."""
    buf: ReplayBuffer = model.replay_buffer
    n_rows = buf.buffer_size if buf.full else buf.pos
    episodes_now = model.get_env().get_attr("episode")  # each sub-env's running episode
    checked = 0
    for row in range(n_rows):
        for e in range(buf.n_envs):
            env_id, episode, t = (int(x) for x in buf.observations[row, e, :3])
            assert env_id == e
            pattern = PATTERNS[env_id]
            success_step = pattern[episode % len(pattern)]
            finished = episode < episodes_now[e]
            want = expected_reward((env_id, episode, t), success_step, finished, horizon, bonus)
            assert buf.rewards[row, e] == pytest.approx(want), (row, e, episode, t)
            checked += 1
    return checked


@pytest.mark.parametrize("algo", [SAC, TD3])
def test_end_to_end_n_envs_2(algo) -> None:
    env = tagged_vec_env(2)
    model = algo("MlpPolicy", env, gamma=0.95, buffer_size=1000, **small())
    cb = R2Callback(horizon=2, bonus=7.0, adaptive=False, decay=False)
    model.learn(60, callback=cb)
    assert check_buffer(model, 2, 7.0) == 60
    assert cb.relabelled_episodes > 5


def test_subproc_vec_env() -> None:
    env = tagged_vec_env(2, subproc=True)
    try:
        model = SAC("MlpPolicy", env, gamma=0.95, buffer_size=1000, **small())
        model.learn(40, callback=R2Callback(horizon=3, bonus=2.0, adaptive=False, decay=False))
        assert check_buffer(model, 3, 2.0) == 40  # 40 timesteps = 20 rows of 2 envs
    finally:
        env.close()


@pytest.mark.parametrize("buffer_size", [3, 5, 7, 11])
def test_ring_wrap_and_episodes_longer_than_the_buffer(buffer_size: int) -> None:
    model = SAC("MlpPolicy", tagged_vec_env(2), gamma=0.95, buffer_size=buffer_size * 2, **small())
    model.learn(50, callback=R2Callback(horizon=3, bonus=5.0, adaptive=False, decay=False))
    assert model.replay_buffer.full
    check_buffer(model, 3, 5.0)


def test_default_bonus_comes_from_env_r_and_model_gamma() -> None:
    model = SAC("MlpPolicy", tagged_vec_env(1, success_reward=50.0), gamma=0.9, **small())
    cb = R2Callback(horizon=4)
    model.learn(2, callback=cb)
    assert cb.schedule is not None
    assert cb.schedule.bonus == pytest.approx(r2wrap.max_bonus(50.0, 4, 0.9))


def test_adaptive_bonus_is_b_times_one_minus_zeta() -> None:
    env = tagged_vec_env(1)
    model = SAC("MlpPolicy", env, gamma=0.95, **small())
    model.learn(40, callback=R2Callback(horizon=1, bonus=10.0, decay=False))
    # env 0 episodes: success at 3, fail (7 steps), success at 5, success at 2, ...
    buf = model.replay_buffer
    outcomes: list[bool] = []
    for row in range(buf.pos):
        _, episode, t = (int(x) for x in buf.observations[row, 0, :3])
        success_step = PATTERNS[0][episode % 4]
        if success_step is not None and t + 2 == success_step:  # the bonus step, one before success
            zeta = sum(outcomes[-100:]) / 100  # unplayed episodes of the window count as failures
            assert buf.rewards[row, 0] == pytest.approx(10.0 * (1 - zeta))
        if (success_step is None and t + 1 == MAX_STEPS) or t + 1 == success_step:
            outcomes.append(success_step is not None)
    assert len(outcomes) >= 6


def test_logs_to_sb3_logger(tmp_path: Path) -> None:
    model = SAC("MlpPolicy", tagged_vec_env(1), gamma=0.95, **small())
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(40, callback=R2Callback(horizon=2), log_interval=1)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"r2/bonus", "r2/success_rate", "r2/relabelled_episodes"} <= set(header)


def test_schedule_saved_with_model(tmp_path: Path) -> None:
    model = SAC("MlpPolicy", tagged_vec_env(1), gamma=0.95, **small())
    cb = R2Callback(horizon=2, bonus=5.0)
    model.learn(30, callback=cb)
    assert cb.schedule is not None and cb.schedule.episodes > 0
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", env=tagged_vec_env(1))
    cb2 = R2Callback(horizon=2)
    loaded.learn(1, callback=cb2, reset_num_timesteps=False)
    assert cb2.schedule is not None
    before = cb.schedule.state_dict()
    after = cb2.schedule.state_dict()
    assert after["episodes"] >= before["episodes"] and after["recent"][: len(before["recent"])] == before["recent"]
    assert after["bonus"] == 5.0


class DictObs(gym.ObservationWrapper):
    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.observation_space = gym.spaces.Dict({"tag": env.observation_space})

    def observation(self, observation):
        return {"tag": observation}


def test_dict_replay_buffer() -> None:
    env = make_vec_env(
        lambda: DictObs(r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=6))), n_envs=2
    )
    model = SAC("MultiInputPolicy", env, gamma=0.95, buffer_size=100, **small())
    assert isinstance(model.replay_buffer, DictReplayBuffer)
    model.learn(20, callback=R2Callback(horizon=2, bonus=3.0, adaptive=False, decay=False))
    buf = model.replay_buffer
    for row in range(buf.pos):
        for e in range(2):
            t = int(buf.observations["tag"][row, e, 2])
            episode = int(buf.observations["tag"][row, e, 1])
            finished = episode < env.envs[e].unwrapped.episode
            assert buf.rewards[row, e] == expected_reward((e, episode, t), 4, finished, 2, 3.0)


def test_next_to_her_bonus_goes_to_real_transitions() -> None:
    env = BitFlippingEnv(n_bits=3, continuous=True, max_steps=6)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs={"n_sampled_goal": 2},
        gamma=0.95,
        learning_starts=10_000,
        policy_kwargs={"net_arch": [8]},
        seed=1,
    )
    cb = R2Callback(horizon=2, bonus=0.25, success_reward=1.0, adaptive=False, decay=False)
    model.learn(300, callback=cb)
    buf = model.replay_buffer
    assert cb.relabelled_episodes > 0
    episodes = {(int(s), int(n)) for s, n in zip(buf.ep_start[: buf.pos, 0], buf.ep_length[: buf.pos, 0], strict=True)}
    for start, length in episodes:
        if length == 0 or start + length > buf.pos:
            continue
        rewards = buf.rewards[start : start + length, 0]
        success = rewards[-1] == 0.0  # BitFlipping: 0 on success, -1 otherwise
        want = np.full(length, -1.0)
        want[-1] = rewards[-1]
        if success:
            want[max(0, length - 3) : length - 1] += 0.25
        np.testing.assert_allclose(rewards, want)


def test_on_policy_algorithm_is_refused() -> None:
    model = PPO("MlpPolicy", tagged_vec_env(1), n_steps=16, batch_size=16)
    with pytest.raises(InvalidParameterError, match="off-policy algorithm.*Received PPO"):
        model.learn(16, callback=R2Callback())


def test_callback_with_r2_buffer_is_refused() -> None:
    rb = {"gamma": 0.99}
    model = SAC("MlpPolicy", tagged_vec_env(1), replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=rb, **small())
    with pytest.raises(InvalidParameterError, match="use either it or R2Callback"):
        model.learn(4, callback=R2Callback())


def test_env_without_success_signal_is_explained() -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    env = DummyVecEnv(
        [lambda: TaggedEnv(success_key=None, success_at=2, terminate_on_success=True, max_episode_steps=3)]
    )
    model = SAC("MlpPolicy", env, **small())
    with pytest.raises(r2wrap.MissingSuccessSignalError, match="RewardRelabelWrapper"):
        model.learn(5, callback=R2Callback(bonus=1.0))


def test_an_episode_across_two_learn_calls_gets_its_bonus_on_every_step() -> None:
    from r2wrap.testing import assert_relabelled, make_tagged_vec_env

    venv = make_tagged_vec_env(1, success_at=7, max_episode_steps=10)
    model = SAC("MlpPolicy", venv, learning_starts=10**6, policy_kwargs={"net_arch": [4]}, seed=0, buffer_size=100)
    callback = R2Callback(horizon=5, bonus=10.0, adaptive=False, decay=False)
    model.learn(5, callback=callback)
    model.learn(5, callback=callback, reset_num_timesteps=False)
    # steps 2-6 of episode 0 get b, the ones stored in the first learn() call too
    assert_relabelled(model.replay_buffer, env=venv, horizon=5, bonus=10.0)


def test_a_negative_bonus_is_refused_at_construction() -> None:
    with pytest.raises(InvalidParameterError, match="Received -1.0"):
        R2Callback(bonus=-1.0)
