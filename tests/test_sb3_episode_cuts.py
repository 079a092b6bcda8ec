"""Where the SB3 replay buffers cut episodes: at the resets that are known, never by comparing observations.

The stored result must not depend on the VecEnv class or the observation dtype; ``reset()`` restarts
every R² record; a cut's flag goes with its row.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import DQN, SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import DummyVecEnv

import r2wrap
from r2wrap.baselines._buffers import R2ReturnReplayBuffer
from r2wrap.sb3 import R2Callback, R2ReplayBuffer
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixReplayBuffer
from r2wrap.testing import TaggedEnv, assert_relabelled
from tests._episode_runs import GAMMA, make_env, run_loop, sac, vec_env

OBS = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
ACT = gym.spaces.Box(-1, 1, (1,), np.float32)
FIXED = {"adaptive": False, "decay": False}
R2_KW: dict[str, Any] = {"horizon": 2, "bonus": 5.0, "schedule_kwargs": FIXED}
R2_CLASSES = [R2ReplayBuffer, R2DemoMixReplayBuffer]


def _kw(buffer_class: Any) -> dict[str, Any]:
    return {**R2_KW, **({"demo_fraction": 0.0} if buffer_class is R2DemoMixReplayBuffer else {})}


# -- the VecEnv class and the observation dtype ------------------------------------------------------
@pytest.mark.parametrize("buffer_class", R2_CLASSES)
@pytest.mark.parametrize("subproc", [False, True], ids=["DummyVecEnv", "SubprocVecEnv"])
def test_subproc_vecenv_keeps_the_bonus(buffer_class: Any, subproc: bool) -> None:
    # SubprocVecEnv hands the buffer the env's float64 observations; DummyVecEnv casts them to float32
    venv = vec_env([4], limit=10, subproc=subproc)
    try:
        model = sac(venv, buffer_class, rows=20, **_kw(buffer_class))
        model.learn(8)
        buf = model.replay_buffer
        np.testing.assert_array_equal(buf.rewards[:8, 0], [0, 5, 5, 100] * 2)
        assert buf.dones[:8, 0].sum() == 2 and buf.timeouts[:8, 0].sum() == 0
        checked = assert_relabelled(buf, env=venv, horizon=2, bonus=5.0)  # a SubprocVecEnv as the truth
        assert (checked.successful, checked.bonus_transitions) == (2, 4)
        buf.rewards[1, 0] = 0.0  # what the bonus-less run stored
        with pytest.raises(AssertionError, match=r"buffer\[1, env 0\].*reward 0, expected 5"):
            assert_relabelled(buf, env=venv, horizon=2, bonus=5.0)
    finally:
        venv.close()


@pytest.mark.parametrize("buffer_class", R2_CLASSES)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_float64_custom_loop_keeps_the_bonus(buffer_class: Any, dtype: Any) -> None:
    buf = buffer_class(20, OBS, ACT, gamma=GAMMA, **_kw(buffer_class))
    run_loop(buf, [4], limit=10, chunks=[(8, "continue")], dtype=dtype)
    np.testing.assert_array_equal(buf.rewards[:8, 0], [0, 5, 5, 100] * 2)
    assert buf.dones[:8, 0].sum() == 2 and buf.timeouts[:8, 0].sum() == 0
    checked = assert_relabelled(buf, env=TaggedEnv(success_at=4, max_episode_steps=10), horizon=2, bonus=5.0)
    assert checked.bonus_transitions == 4


def test_assert_relabelled_catches_an_episode_split_by_a_cut() -> None:
    buf = R2ReplayBuffer(20, OBS, ACT, gamma=GAMMA, horizon=2, bonus=0.0, schedule_kwargs=FIXED)
    run_loop(buf, [None], limit=10, chunks=[(4, "continue")], dtype=np.float32)  # no success: raw rewards
    env = TaggedEnv(success_at=None, max_episode_steps=10)
    assert assert_relabelled(buf, env=env, horizon=2, bonus=0.0).running == 1
    buf.dones[1, 0] = buf.timeouts[1, 0] = 1.0  # a cut with the episode going on in the next row
    with pytest.raises(AssertionError, match=r"buffer\[1, env 0\].*split in two"):
        assert_relabelled(buf, env=env, horizon=2, bonus=0.0)


# -- reset() -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("buffer_class", [*R2_CLASSES, R2ReturnReplayBuffer])
def test_reset_restarts_the_r2_records(buffer_class: Any) -> None:
    buf = buffer_class(10, OBS, ACT, gamma=GAMMA, **_kw(buffer_class))
    run_loop(buf, [4], limit=10, chunks=[(8, "continue")], dtype=np.float32)  # 8 of 10 rows, two successes
    buf.reset()
    assert buf.pos == 0 and not buf.full and buf.size() == 0
    assert (buf.steps_to_end == -1).all() and not buf.bonus_mask.any()
    run_loop(buf, [4], limit=10, chunks=[(4, "continue")], dtype=np.float32)  # a fresh 4-step success
    np.testing.assert_array_equal(buf.rewards[:4, 0], [0, 5, 5, 100])  # was [5, 0, 0, 100]
    np.testing.assert_array_equal(buf.steps_to_end[:4, 0], [-1, 2, 1, 0])
    if buffer_class is R2ReturnReplayBuffer:
        want = [5 + GAMMA * 5 + GAMMA**2 * 100, 5 + GAMMA * 100, 100]
        np.testing.assert_allclose(buf.returns_base[1:4, 0] + 5.0 * buf.returns_bonus[1:4, 0], want, rtol=1e-6)


def test_reset_mid_episode_gives_the_bonus_only_to_rows_after_it() -> None:
    buf = R2ReplayBuffer(10, OBS, ACT, gamma=GAMMA, horizon=3, bonus=5.0, schedule_kwargs=FIXED)
    run_loop(buf, [6], limit=10, chunks=[(3, "continue"), (3, "buffer_reset")], dtype=np.float32)
    np.testing.assert_array_equal(buf.rewards[:3, 0], [5, 5, 100])  # steps 3-5; steps 0-2 were emptied
    assert buf.size() == 3


# -- a cut's flag goes with its row --------------------------------------------------------------
@pytest.mark.parametrize("buffer_class", [R2ReplayBuffer, DemoMixReplayBuffer, R2DemoMixReplayBuffer])
def test_cut_flag_is_cleared_when_its_row_is_written_again(buffer_class: Any) -> None:
    kw = {} if buffer_class is DemoMixReplayBuffer else {"gamma": GAMMA, **R2_KW}
    if buffer_class is not R2ReplayBuffer:
        kw["demo_fraction"] = 0.0
    buf = buffer_class(8, OBS, ACT, handle_timeout_termination=False, **kw)
    # rows 0-1: an episode abandoned after 2 steps (row 1 is its cut); rows 2-5 and 6, 7, 0, 1: two
    # 4-step successes, the second ending on row 1, where the cut was
    run_loop(buf, [4], limit=10, chunks=[(2, "continue"), (8, "learn_reset")], dtype=np.float32)
    assert buf.pos == 2 and buf.full
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 0  # a real terminal step: done, no bootstrap
    np.random.seed(0)
    batch = buf.sample(64)
    ends = batch.observations[:, 2].numpy() == 3  # the success steps (step index 3 of 4)
    assert ends.any() and (batch.dones[ends] == 1).all()


class DiscreteActions(gym.ActionWrapper):  # type: ignore[type-arg]
    """TaggedEnv ignores actions: give it DQN's discrete ones."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.action_space = gym.spaces.Discrete(2)

    def action(self, action: Any) -> Any:
        return np.zeros(1, dtype=np.float32)


def test_r2_callback_cut_in_a_buffer_without_timeouts_is_gone_with_its_row() -> None:
    def make() -> gym.Env[Any, Any]:
        return r2wrap.RewardRelabelWrapper(DiscreteActions(TaggedEnv(success_at=4, max_episode_steps=10)), gamma=0.9)

    model = DQN(
        "MlpPolicy",
        DummyVecEnv([make]),
        gamma=0.9,
        buffer_size=8,
        learning_starts=10**6,
        train_freq=1,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_kwargs={"handle_timeout_termination": False},
        seed=0,
    )
    cb = R2Callback(horizon=2, bonus=5.0, adaptive=False, decay=False)
    model.learn(2, callback=cb)
    model.learn(8, callback=cb)  # resets the envs: the episode of rows 0-1 is abandoned; row 1 is written again
    buf = model.replay_buffer
    assert buf.pos == 2 and buf.full
    np.testing.assert_array_equal(buf.observations[:, 0, 2], [2, 3, 0, 1, 2, 3, 0, 1])  # step tags
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 0  # the success step is terminal, no leftover cut
    np.testing.assert_array_equal(buf.rewards[:, 0], [5, 100, 0, 5, 5, 100, 0, 5])


# -- where the cuts are made ---------------------------------------------------------------------------
def test_second_learn_without_the_callback_is_cut_by_an_explicit_abandon() -> None:
    venv = vec_env([4], limit=10)
    model = sac(venv, R2ReplayBuffer, rows=20, **R2_KW)
    model.learn(2)
    model.replay_buffer.abandon_episodes()  # the next learn() resets the envs
    model.learn(4)
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.rewards[:6, 0], [0, 0, 0, 5, 5, 100])
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 1
    assert assert_relabelled(buf, env=venv, horizon=2, bonus=5.0).abandoned == 1


def test_learn_after_load_cuts_the_running_episodes(tmp_path: Any) -> None:
    from r2wrap.sb3 import EpisodeCutCallback

    venv = vec_env([4], limit=10)
    model = sac(venv, R2ReplayBuffer, rows=20, **R2_KW)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(1, reset_num_timesteps=False, callback=EpisodeCutCallback())  # continues: no cut
    assert model.replay_buffer.timeouts[:3, 0].sum() == 0 and model.replay_buffer.dones[:3, 0].sum() == 0
    model.save(tmp_path / "m.zip")
    model.save_replay_buffer(tmp_path / "rb.pkl")
    loaded = SAC.load(tmp_path / "m.zip", env=vec_env([4], limit=10))  # set_env: _last_obs is None, SB3 resets
    loaded.load_replay_buffer(tmp_path / "rb.pkl")
    loaded.learn(4, reset_num_timesteps=False, callback=EpisodeCutCallback())
    buf = loaded.replay_buffer
    assert buf.dones[2, 0] == 1 and buf.timeouts[2, 0] == 1  # the episode of rows 0-2 was abandoned
    np.testing.assert_array_equal(buf.rewards[:7, 0], [0, 0, 0, 0, 5, 5, 100])


def test_check_continuity_casts_before_comparing() -> None:
    buf = R2ReplayBuffer(20, OBS, ACT, gamma=GAMMA, check_continuity=True, **R2_KW)
    run_loop(buf, [4], limit=10, chunks=[(8, "continue")], dtype=np.float64)  # float64 continues its episode
    np.testing.assert_array_equal(buf.rewards[:8, 0], [0, 5, 5, 100] * 2)
    env = make_env(0, 4, 10)
    env.reset()
    o = env.step(np.zeros(1))[0]  # episode 0's step 1: not the continuation of the stored step 7
    buf.add(o[None], o[None], np.zeros((1, 1)), np.zeros(1), np.array([False]), [{}])
    assert buf.dones[7, 0] == 1 and buf.timeouts[7, 0] == 0  # row 7 had ended: nothing running to cut
    buf.add(o[None] + 1, o[None], np.zeros((1, 1)), np.zeros(1), np.array([False]), [{}])
    assert buf.dones[8, 0] == 1 and buf.timeouts[8, 0] == 1  # a jump: the opt-in check cut row 8


def test_without_check_continuity_observations_never_cut() -> None:
    buf = R2ReplayBuffer(20, OBS, ACT, gamma=GAMMA, **R2_KW)
    z = np.zeros((1, 4))
    for t in range(4):  # every observation "jumps"; only done ends the episode
        done = t == 3
        buf.add(z + 10 * t, z, np.zeros((1, 1)), np.array([100.0 * done]), np.array([done]), [{"is_success": done}])
    np.testing.assert_array_equal(buf.rewards[:4, 0], [0, 5, 5, 100])
    assert buf.timeouts[:4, 0].sum() == 0


def test_plain_buffer_without_timeouts_gets_a_terminal_cut() -> None:
    from r2wrap.sb3 import abandon_episodes

    buf = ReplayBuffer(4, OBS, ACT, handle_timeout_termination=False)
    z = np.zeros((1, 4))
    buf.add(z, z, np.zeros((1, 1)), np.zeros(1), np.array([False]), [{}])
    assert abandon_episodes(buf).tolist() == [0]
    assert buf.dones[0, 0] == 1 and buf.timeouts[0, 0] == 0  # SB3 rewrites dones, never timeouts, here


class CuttingSAC(SAC):
    """A learner that cuts in its own ``_setup_learn``, where SB3 decides to reset the envs."""

    def _setup_learn(self, total_timesteps: int, callback: Any = None, reset_num_timesteps: bool = True,
                     tb_log_name: str = "run", progress_bar: bool = False) -> Any:  # fmt: skip
        from r2wrap.sb3.boundaries import abandon_at_learn_start

        abandon_at_learn_start(self, reset_num_timesteps or self._last_obs is None)
        return super()._setup_learn(total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)


def test_a_learner_cuts_where_sb3_resets_the_envs() -> None:
    venv = vec_env([4], limit=10)
    model = CuttingSAC("MlpPolicy", venv, gamma=GAMMA, learning_starts=10**6, policy_kwargs={"net_arch": [4]},
                       replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs={"gamma": GAMMA, **R2_KW})  # fmt: skip
    model.learn(2)
    model.learn(1, reset_num_timesteps=False)  # continues: no cut
    model.learn(4)  # resets: the episode of rows 0-2 is abandoned
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.dones[:7, 0], [0, 0, 1, 0, 0, 0, 1])
    np.testing.assert_array_equal(buf.timeouts[:7, 0], [0, 0, 1, 0, 0, 0, 0])
    assert assert_relabelled(buf, env=venv, horizon=2, bonus=5.0).abandoned == 1
