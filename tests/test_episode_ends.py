"""One notion of how an episode ended (EpisodeEnd), read by every layer.

An episode abandoned by a reset (a second ``learn()`` that resets, a resume) is a cut: its last row
reads as a time-limit truncation, it gets no bonus and no return-to-go or n-step sum runs across it.
A success on a time-limit step that does not terminate is a truncation, never a success.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import NStepReplayBuffer, ReplayBuffer

import r2wrap
from r2wrap.baselines._buffers import NStepPairReplayBuffer, R2ReturnReplayBuffer, ReturnReplayBuffer
from r2wrap.episodes import EpisodeEnd, EpisodeRelabeler, episode_end
from r2wrap.sb3 import EpisodeCutCallback, R2Callback, R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.sb3.boundaries import abandon_episodes
from r2wrap.testing import TaggedEnv, assert_relabelled

GAMMA = 0.9
R2_KW: dict[str, Any] = {
    "horizon": 5,
    "bonus": 10.0,
    "gamma": GAMMA,
    "schedule_kwargs": {"adaptive": False, "decay": False},
}


def sac(env: Any, buffer_class: Any = None, **rb_kwargs: Any) -> SAC:
    return SAC(
        "MlpPolicy",
        env,
        gamma=GAMMA,
        learning_starts=10**6,
        buffer_size=100,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs=rb_kwargs or None,
        seed=0,
    )


def tagged(success_at: Any = 4, limit: int = 10, **kw: Any) -> r2wrap.RewardRelabelWrapper:
    return r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=success_at, max_episode_steps=limit), gamma=GAMMA, **kw)


def test_episode_end_table() -> None:
    assert episode_end(True, False, True) is EpisodeEnd.SUCCESS
    assert episode_end(True, True, True) is EpisodeEnd.SUCCESS  # termination wins
    assert episode_end(True, False, False) is EpisodeEnd.FAILURE
    assert episode_end(False, True, True) is EpisodeEnd.TRUNCATED  # never a success
    assert episode_end(False, True, False) is EpisodeEnd.TRUNCATED
    assert episode_end(False, False, True) is None
    assert [e.bootstrap for e in EpisodeEnd] == [False, False, True, True]
    assert [e.recorded for e in EpisodeEnd] == [True, True, True, False]


# -- 8.1: abandoned episodes ---------------------------------------------------------------------
@pytest.mark.parametrize("buffer_class", [R2ReplayBuffer, R2NStepReplayBuffer, R2ReturnReplayBuffer])
def test_r2_buffer_second_learn_that_resets_cuts_the_abandoned_episode(buffer_class: Any) -> None:
    env = tagged()
    model = sac(env, buffer_class, **R2_KW, **({"n_steps": 3} if buffer_class is R2NStepReplayBuffer else {}))
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, callback=EpisodeCutCallback())  # resets the envs: episode 0 is abandoned after 2 steps
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.observations[:6, 0, 1], [0, 0, 1, 1, 1, 1])  # episode tags
    np.testing.assert_array_equal(buf.rewards[:6, 0], [0, 0, 10, 10, 10, 100])  # was [10]*5 + [100]
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 1  # the abandoned end reads as a timeout
    assert buf.steps_to_end[:2, 0].tolist() == [-1, -1] and buf.schedule.episodes == 1
    checked = assert_relabelled(buf, env=env, horizon=5, bonus=10.0)
    assert checked.abandoned == 1 and checked.successful == 1


def test_r2_buffer_learn_that_continues_keeps_the_episode() -> None:
    env = tagged()
    model = sac(env, R2ReplayBuffer, **R2_KW)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, reset_num_timesteps=False, callback=EpisodeCutCallback())
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.rewards[:6, 0], [10, 10, 10, 100, 0, 0])
    assert buf.timeouts[:6, 0].sum() == 0
    assert assert_relabelled(buf, env=env, horizon=5, bonus=10.0).abandoned == 0


def test_sail_returns_stop_at_the_abandoned_episode() -> None:
    env = tagged()
    model = sac(env, ReturnReplayBuffer, gamma=GAMMA)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, callback=EpisodeCutCallback())
    buf = model.replay_buffer
    # the abandoned rows' return is that of their own steps (0), not the next episode's 100·γ^k
    np.testing.assert_allclose(buf.returns_base[:6, 0], [0, 0, 100 * GAMMA**3, 100 * GAMMA**2, 100 * GAMMA, 100])


def test_sacfd_nstep_sum_stops_at_the_abandoned_episode() -> None:
    env = tagged()
    model = sac(env, NStepPairReplayBuffer, n_steps=5, gamma=GAMMA)
    model.learn(2, callback=EpisodeCutCallback())
    model.learn(4, callback=EpisodeCutCallback())
    buf = model.replay_buffer
    assert buf.timeouts[1, 0] == 1
    s = buf._get_samples(np.array([0]))
    assert s.nstep.rewards.item() == 0.0  # not γ^5·100 from the next episode
    assert s.nstep.discounts.item() == pytest.approx(GAMMA**2) and s.nstep.dones.item() == 0.0


@pytest.mark.parametrize("buffer_class", [ReplayBuffer, NStepReplayBuffer])
def test_r2_callback_cuts_the_abandoned_episode_in_a_plain_buffer(buffer_class: Any) -> None:
    env = tagged()
    model = sac(env, buffer_class, **({"n_steps": 5, "gamma": GAMMA} if buffer_class is NStepReplayBuffer else {}))
    cb = R2Callback(horizon=5, bonus=10.0, adaptive=False, decay=False)
    model.learn(2, callback=cb)
    model.learn(4, callback=cb)
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.rewards[:6, 0], [0, 0, 10, 10, 10, 100])
    assert buf.dones[1, 0] == 1 and buf.timeouts[1, 0] == 1 and cb.schedule.episodes == 1
    assert assert_relabelled(buf, env=env, horizon=5, bonus=10.0).abandoned == 1


def test_abandon_episodes_explicitly() -> None:
    env = tagged()
    model = sac(env, R2ReturnReplayBuffer, **R2_KW)
    model.learn(2)
    buf = model.replay_buffer
    assert abandon_episodes(buf).tolist() == [0] and abandon_episodes(buf).tolist() == []  # idempotent
    assert buf.timeouts[1, 0] == 1 and buf.episode_start[0] == 2
    np.testing.assert_allclose(buf.returns_base[:2, 0], [0, 0])


def test_episode_relabeler_abandon() -> None:
    rl = EpisodeRelabeler(2, horizon=2, bonus=5.0, adaptive=False, decay=False)
    for t in range(2):
        rl.push_batch(
            rewards=[0, 0], terminated=[False, False], truncated=[False, False], success=[False, False], obs=[t, t]
        )
    (ep,) = rl.abandon(0)
    assert ep.end is EpisodeEnd.ABANDONED and ep.truncated and not ep.success and ep.bonus == 0.0
    assert ep.rewards.tolist() == [0.0, 0.0] and rl.schedule.episodes == 0 and rl.running_length(1) == 2
    assert rl.pop() == [ep]


def test_assert_relabelled_on_episodes_with_an_abandoned_one() -> None:
    env = TaggedEnv(success_at=3, max_episode_steps=10)
    rl = EpisodeRelabeler(1, horizon=1, bonus=5.0, adaptive=False, decay=False)
    for episode, steps in ((0, 2), (1, 3)):  # episode 0 abandoned after 2 steps, episode 1 succeeds
        for t in range(steps):
            done = episode == 1 and t == 2
            rl.push(0, reward=100.0 * done, terminated=done, truncated=False, success=done, obs=[0, episode, t])
        if episode == 0:
            rl.abandon()
    checked = assert_relabelled(rl.pop(), env=env, horizon=1, bonus=5.0)
    assert (checked.abandoned, checked.successful, checked.bonus_transitions) == (1, 1, 1)


def test_assert_relabelled_catches_a_bonus_on_an_abandoned_episode() -> None:
    env = TaggedEnv(success_at=4, max_episode_steps=10)
    obs = np.array([[0, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1], [0, 1, 2], [0, 1, 3]])
    good = {"observations": obs, "rewards": np.array([0, 0, 10, 10, 10, 100.0])}
    assert assert_relabelled(good, env=env, horizon=5, bonus=10.0).abandoned == 1
    # the abandoned episode read as part of the next one
    joined = {"observations": obs, "rewards": np.array([10, 10, 10, 10, 10, 100.0])}
    with pytest.raises(AssertionError, match=r"abandoned"):
        assert_relabelled(joined, env=env, horizon=5, bonus=10.0)


# -- 8.4: a success on the time-limit step -------------------------------------------------------
def test_wrapper_success_on_the_truncated_step_is_no_success() -> None:
    env = tagged(success_at=4, limit=4, terminate_on_success=False, bonus=10.0)
    env.reset(seed=0)
    for _ in range(4):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert (reward, terminated, truncated) == (100.0, False, True)
    assert info["is_success"] is False and info["r2"]["success"] is False and info["r2"]["bonus"] == 0.0
    assert info["r2"]["rewards"] == (0.0, 0.0, 0.0, 100.0) and env.schedule.success_rate == 0.0
    terminating = tagged(success_at=4, limit=4, bonus=10.0)  # terminate_on_success=True: a success
    terminating.reset(seed=0)
    for _ in range(4):
        _, _, terminated, truncated, info = terminating.step(terminating.action_space.sample())
    assert terminated and info["r2"]["success"] and info["r2"]["rewards"] == (10.0, 10.0, 10.0, 100.0)


def test_episode_relabeler_truncated_success_is_no_success() -> None:
    rl = EpisodeRelabeler(1, horizon=2, bonus=5.0, adaptive=False, decay=False)
    for t in range(3):
        ep = rl.push(0, reward=100.0 * (t == 2), terminated=False, truncated=t == 2, success=t == 2)
    assert ep is not None and ep.end is EpisodeEnd.TRUNCATED and not ep.success and ep.bonus == 0.0
    assert ep.rewards.tolist() == [0.0, 0.0, 100.0] and rl.schedule.episodes == 1 and rl.schedule.success_rate == 0


def test_r2_buffer_truncated_success_gets_no_bonus() -> None:
    import gymnasium as gym

    space = gym.spaces.Box(-1, 1, (1,))
    buf = R2ReplayBuffer(10, space, space, **R2_KW)
    z = np.zeros((1, 1))
    for t in range(3):
        last = t == 2
        info = {"is_success": last, "TimeLimit.truncated": last}
        buf.add(z + t, z + t + 1, z, np.array([100.0 * last]), np.array([last]), [info])
    assert buf.rewards[:3, 0].tolist() == [0, 0, 100] and buf.steps_to_end[:3, 0].tolist() == [-1, -1, -1]
    assert buf.schedule.episodes == 1 and buf.schedule.success_rate == 0.0


@pytest.mark.parametrize("use_callback", [True, False])
def test_sb3_truncated_success_gets_no_bonus(use_callback: bool) -> None:
    # success on step 4 = the limit, the wrapper does not terminate on success: a truncation
    env = tagged(success_at=4, limit=4, terminate_on_success=False)
    if use_callback:
        model, cb = sac(env), R2Callback(horizon=5, bonus=10.0, adaptive=False, decay=False)
        model.learn(8, callback=cb)
        schedule = cb.schedule
    else:
        model = sac(env, R2ReplayBuffer, **R2_KW)
        model.learn(8)
        schedule = model.replay_buffer.schedule
    buf = model.replay_buffer
    np.testing.assert_array_equal(buf.rewards[:8, 0], [0, 0, 0, 100] * 2)
    assert buf.timeouts[3, 0] == 1 and schedule.episodes == 2 and schedule.success_rate == 0.0
    checked = assert_relabelled(buf, env=env, horizon=5, bonus=10.0, terminate_on_success=False)
    assert checked.successful == 0 and checked.ended == 2
    with pytest.raises(AssertionError):  # R² form (ends on success) would expect the bonus
        assert_relabelled(buf, env=env, horizon=5, bonus=10.0)
