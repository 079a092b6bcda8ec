"""R2ReplayBuffer: live bonus from the schedule, ring wrap, n-step composition, save/load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.buffers import NStepReplayBuffer

from r2wrap.sb3 import R2NStepReplayBuffer, R2ReplayBuffer
from tests._reference import expected_reward
from tests.test_sb3_callback import MAX_STEPS, PATTERNS, small, tagged_vec_env


def check_r2_buffer(model, horizon: int) -> None:
    buf: R2ReplayBuffer = model.replay_buffer
    bonus = buf.schedule.value
    episodes_now = model.get_env().get_attr("episode")
    n_rows = buf.buffer_size if buf.full else buf.pos
    for row in range(n_rows):
        for e in range(buf.n_envs):
            env_id, episode, t = (int(x) for x in buf.observations[row, e, :3])
            success_step = PATTERNS[env_id][episode % len(PATTERNS[env_id])]
            finished = episode < episodes_now[e]
            want = expected_reward((env_id, episode, t), success_step, finished, horizon, bonus)
            assert buf.rewards[row, e] == pytest.approx(want), (row, e, episode, t)
            assert buf.raw_rewards[row, e] == (100.0 if success_step == t + 1 else 0.0)


@pytest.mark.parametrize("algo", [SAC, TD3])
@pytest.mark.parametrize("buffer_size", [3, 8, 1000])
def test_end_to_end_live_bonus(algo, buffer_size: int) -> None:
    model = algo(
        "MlpPolicy",
        tagged_vec_env(2),
        gamma=0.95,
        buffer_size=buffer_size * 2,
        replay_buffer_class=R2ReplayBuffer,
        replay_buffer_kwargs={"horizon": 2, "gamma": 0.95},
        **small(),
    )
    model.learn(60)
    buf = model.replay_buffer
    assert 0 < buf.schedule.value < buf.schedule.bonus  # adaptive: successes lowered it
    check_r2_buffer(model, 2)


def test_decay_reaches_stored_transitions() -> None:
    model = SAC(
        "MlpPolicy",
        tagged_vec_env(1),
        replay_buffer_class=R2ReplayBuffer,
        replay_buffer_kwargs={"horizon": 2, "bonus": 9.0, "schedule_kwargs": {"adaptive": False}},
        **small(),
    )
    model.learn(30)
    buf = model.replay_buffer
    assert np.isclose(buf.rewards[: buf.pos, 0], 9.0).sum() > 0
    buf.schedule.decay_start = buf.schedule.episodes - buf.schedule.decay_episodes  # force the end of a decay
    buf.refresh_bonus()
    assert not np.isclose(buf.rewards[: buf.pos, 0], 9.0).any()
    np.testing.assert_array_equal(buf.rewards[: buf.pos], buf.raw_rewards[: buf.pos])


def test_sample_is_sb3s_own() -> None:
    model = SAC(
        "MlpPolicy",
        tagged_vec_env(2),
        replay_buffer_class=R2ReplayBuffer,
        replay_buffer_kwargs={"gamma": 0.99},
        **small(),
    )
    model.learn(40)
    np.random.seed(3)
    batch = model.replay_buffer.sample(16)
    np.random.seed(3)
    inds = np.random.randint(0, model.replay_buffer.pos, size=16)
    env_inds = np.random.randint(0, 2, size=16)
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0], model.replay_buffer.rewards[inds, env_inds])


def test_nstep_sums_the_bonus_as_a_reward() -> None:
    model = SAC(
        "MlpPolicy",
        tagged_vec_env(2),
        replay_buffer_class=R2NStepReplayBuffer,
        replay_buffer_kwargs={"horizon": 3, "gamma": 0.9, "n_steps": 4},
        gamma=0.9,
        **small(),
    )
    model.learn(50)
    r2buf: R2NStepReplayBuffer = model.replay_buffer
    assert r2buf.gamma == 0.9 and r2buf.n_steps == 4
    # the reference: SB3's own NStepReplayBuffer holding the same (already shaped) rewards
    ref = NStepReplayBuffer(
        r2buf.buffer_size * 2, r2buf.observation_space, r2buf.action_space, n_envs=2, n_steps=4, gamma=0.9
    )
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        setattr(ref, name, getattr(r2buf, name).copy())
    ref.pos, ref.full = r2buf.pos, r2buf.full
    inds = np.arange(r2buf.pos)
    np.random.seed(0)
    got = r2buf._get_samples(inds)
    np.random.seed(0)
    want = ref._get_samples(inds)
    np.testing.assert_allclose(got.rewards.numpy(), want.rewards.numpy())
    # and by hand for one transition: a success at step 5 of env 1's first episode... pick any with bonus
    bonus = r2buf.schedule.value
    assert np.isclose(r2buf.rewards[: r2buf.pos], bonus).any()


def test_save_and_load_replay_buffer_keep_metadata(tmp_path: Path) -> None:
    rb = {"gamma": 0.99}
    model = SAC("MlpPolicy", tagged_vec_env(2), replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=rb, **small())
    model.learn(40)
    buf = model.replay_buffer
    model.save_replay_buffer(tmp_path / "rb.pkl")
    model2 = SAC("MlpPolicy", tagged_vec_env(2), replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=rb, **small())
    model2.load_replay_buffer(tmp_path / "rb.pkl")
    buf2 = model2.replay_buffer
    assert isinstance(buf2, R2ReplayBuffer)
    for name in ("rewards", "raw_rewards", "steps_to_end", "is_demo", "bonus_mask"):
        np.testing.assert_array_equal(getattr(buf2, name), getattr(buf, name))
    assert buf2.schedule.state_dict() == buf.schedule.state_dict()
    assert buf2.rows_written == buf.rows_written


def test_episode_step_overwritten_before_the_end_is_skipped() -> None:
    # buffer of 2 rows, episodes of 3-7 steps: only the last 2 steps of each episode remain
    model = SAC(
        "MlpPolicy",
        tagged_vec_env(1),
        replay_buffer_class=R2ReplayBuffer,
        replay_buffer_kwargs={"horizon": 5, "bonus": 4.0, "schedule_kwargs": {"adaptive": False}},
        buffer_size=2,
        **small(),
    )
    model.learn(MAX_STEPS * 3)
    check_r2_buffer(model, 5)


def test_dict_buffer() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    import r2wrap
    from r2wrap.sb3 import R2DictReplayBuffer
    from r2wrap.testing.envs import TaggedEnv
    from tests.test_sb3_callback import DictObs

    env = make_vec_env(
        lambda: DictObs(r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=4, max_episode_steps=6))), n_envs=2
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=R2DictReplayBuffer,
        replay_buffer_kwargs={"horizon": 2, "bonus": 3.0, "schedule_kwargs": {"adaptive": False}},
        **small(),
    )
    model.learn(20)
    buf = model.replay_buffer
    episodes_now = env.get_attr("episode")
    for row in range(buf.pos):
        for e in range(2):
            episode, t = (int(x) for x in buf.observations["tag"][row, e, 1:3])
            want = expected_reward((e, episode, t), 4, episode < episodes_now[e], 2, 3.0)
            assert buf.rewards[row, e] == want


def test_non_finite_reward_is_refused_and_nothing_stored() -> None:
    import gymnasium as gym

    from r2wrap import InvalidParameterError

    buf = R2ReplayBuffer(10, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)), bonus=1.0)
    z, a = np.zeros((1, 2)), np.zeros((1, 1))
    with pytest.raises(InvalidParameterError, match=r"`reward` should be finite. Received \[nan\]"):
        buf.add(z, z, a, np.array([np.nan]), np.array([False]), [{}])
    assert buf.pos == 0 and buf.rows_written == 0


def test_a_bonus_written_in_the_step_that_moves_the_schedule_is_rewritten_to_its_new_value() -> None:
    # window 2. Step 3 leaves zeta = .5 (S, F). Step 4: env 0 fails (zeta 0, value 10), env 1's episode
    # succeeds and is marked with 10, then recorded (zeta .5, value 5): the mark must read 5, not 10.
    from stable_baselines3.common.vec_env import DummyVecEnv

    from r2wrap import RewardRelabelWrapper
    from r2wrap.testing import TaggedEnv, assert_relabelled

    fns = [
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=None, max_episode_steps=1, env_id=0)),
        lambda: RewardRelabelWrapper(TaggedEnv(success_at=2, max_episode_steps=5, env_id=1)),
    ]
    venv = DummyVecEnv(fns)
    kwargs = {"horizon": 1, "bonus": 10.0, "schedule_kwargs": {"window": 2, "decay": False}}
    model = SAC(
        "MlpPolicy", venv, learning_starts=10**6, policy_kwargs={"net_arch": [4]}, seed=0, buffer_size=200,
        replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs=kwargs,
    )  # fmt: skip
    model.learn(8)
    buf = model.replay_buffer
    assert buf.schedule.value == 5.0
    assert_relabelled(buf, env=venv, horizon=1, bonus=5.0)
