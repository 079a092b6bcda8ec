"""add_demonstrations: R² labels, vectorized layout over env columns, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.buffers import DictReplayBuffer, NStepReplayBuffer, ReplayBuffer

import r2wrap
from r2wrap import InvalidParameterError, SpaceMismatchError
from r2wrap.sb3 import R2NStepReplayBuffer, R2ReplayBuffer, add_demonstrations
from r2wrap.transitions import Transitions
from tests._reference import relabel_loop

OBS = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
ACT = gym.spaces.Box(-1, 1, (2,), np.float32)


def make_demos(lengths: list[int], success: list[bool] | None = None) -> Transitions:
    """Episodes whose observation is [episode, step, 0]; reward 100 on a successful final step."""
    success = success or [True] * len(lengths)
    obs, nxt, rew, term, trunc, ste, suc = [], [], [], [], [], [], []
    for k, (n, s) in enumerate(zip(lengths, success, strict=True)):
        for t in range(n):
            obs.append([k, t, 0])
            nxt.append([k, t + 1, 0])
            last = t == n - 1
            rew.append(100.0 if last and s else 0.0)
            term.append(last and s)
            trunc.append(last and not s)
            ste.append(n - 1 - t)
            suc.append(s)
    n_all = len(rew)
    return Transitions(
        np.array(obs, np.float32),
        np.full((n_all, 2), 0.5, np.float32),
        np.array(rew),
        np.array(nxt, np.float32),
        np.array(term),
        np.array(trunc),
        np.array(ste),
        np.array(suc),
        np.ones(n_all, bool),
    )


def test_labels_match_reference_loop() -> None:
    demos = make_demos([7, 3, 4], [True, False, True])
    buf = ReplayBuffer(100, OBS, ACT)
    assert add_demonstrations(buf, demos, horizon=5, bonus=17.1) == 14
    want = (
        relabel_loop([0] * 6 + [100], True, 5, 17.1)
        + relabel_loop([0] * 3, False, 5, 17.1)
        + relabel_loop([0] * 3 + [100], True, 5, 17.1)
    )
    np.testing.assert_allclose(buf.rewards[:14, 0], want, rtol=1e-6)
    assert buf.pos == 14
    np.testing.assert_array_equal(buf.dones[:14, 0], demos.terminations | demos.truncations)
    np.testing.assert_array_equal(buf.timeouts[:14, 0], demos.truncations)


def test_relabel_off_writes_raw_rewards() -> None:
    buf = ReplayBuffer(100, OBS, ACT)
    add_demonstrations(buf, make_demos([4]), relabel=False)
    np.testing.assert_array_equal(buf.rewards[:4, 0], [0, 0, 0, 100])


def test_default_bonus_is_the_bound() -> None:
    buf = ReplayBuffer(100, OBS, ACT)
    add_demonstrations(buf, make_demos([3]), horizon=5, gamma=0.95)
    assert buf.rewards[0, 0] == pytest.approx(r2wrap.max_bonus(100.0, 5, 0.95), rel=1e-6)


def test_n_envs_columns_hold_consecutive_transitions_and_cut_is_a_timeout() -> None:
    demos = make_demos([4, 3])  # 7 transitions over 2 columns: 4 rows, one duplicate
    buf = ReplayBuffer(100, OBS, ACT, n_envs=2)
    add_demonstrations(buf, demos, horizon=1, bonus=1.0)
    assert buf.pos == 4
    col0 = buf.observations[:4, 0, :2].tolist()
    col1 = buf.observations[:4, 1, :2].tolist()
    assert col0 == [[0, 0], [0, 1], [0, 2], [0, 3]]
    assert col1 == [[1, 0], [1, 1], [1, 2], [0, 0]]  # the last cell repeats the first transition
    # column 1 ends inside episode 0 (the duplicate): bootstrapped there, never terminal
    assert buf.dones[3, 1] == 1 and buf.timeouts[3, 1] == 1
    assert buf.dones[3, 0] == 1 and buf.timeouts[3, 0] == 0  # a real success


def test_nstep_never_crosses_a_demo_episode() -> None:
    demos = make_demos([5, 2, 6, 3])
    buf = NStepReplayBuffer(100, OBS, ACT, n_envs=1, n_steps=4, gamma=0.5)
    add_demonstrations(buf, demos, horizon=2, bonus=4.0)
    sample = buf._get_samples(np.arange(len(demos)))
    # reference: per transition, the discounted sum of its own episode's next <= 4 labelled rewards
    labelled = buf.rewards[: len(demos), 0]
    want = []
    for i, ste in enumerate(demos.steps_to_end):
        k = min(4, ste + 1)
        want.append(sum(0.5**j * labelled[i + j] for j in range(k)))
    np.testing.assert_allclose(sample.rewards.numpy()[:, 0], want, rtol=1e-6)


def test_r2_buffer_demos_follow_the_schedule() -> None:
    buf = R2ReplayBuffer(100, OBS, ACT, horizon=2, bonus=10.0, schedule_kwargs={"window": 4})
    add_demonstrations(buf, make_demos([4, 3], [True, False]))
    np.testing.assert_array_equal(buf.rewards[:7, 0], [0, 10, 10, 100, 0, 0, 0])
    assert buf.is_demo[:7].all() and buf.steps_to_end[:4, 0].tolist() == [-1, 2, 1, 0]
    buf.schedule.record_many([True] * 3 + [False])  # zeta = .75 -> bonus 2.5
    buf.refresh_bonus()
    np.testing.assert_allclose(buf.rewards[:7, 0], [0, 2.5, 2.5, 100, 0, 0, 0])
    with pytest.raises(InvalidParameterError, match=r"`bonus` is set by the R2 buffer's schedule"):
        add_demonstrations(buf, make_demos([2]), bonus=3.0)


def test_one_early_online_success_keeps_the_demo_bonus() -> None:
    # zeta over the episodes seen so far would be 1 here, and the buffer would rewrite the demos' bonus to 0
    buf = R2ReplayBuffer(100, OBS, ACT, horizon=2, bonus=10.0, schedule_kwargs={"decay": False})
    add_demonstrations(buf, make_demos([3]))
    z, a = np.zeros((1, 3)), np.zeros((1, 2))
    buf.add(z, z, a, np.array([100.0]), np.array([True]), [{"is_success": True}])
    np.testing.assert_allclose(buf.rewards[:4, 0], [10 * 0.99, 10 * 0.99, 100, 100])


def test_r2_nstep_buffer_accepts_demos() -> None:
    buf = R2NStepReplayBuffer(100, OBS, ACT, horizon=2, bonus=10.0, n_steps=3, gamma=0.9)
    add_demonstrations(buf, make_demos([4]))
    got = buf._get_samples(np.array([0]))
    assert got.rewards.item() == pytest.approx(0 + 0.9 * 10 + 0.81 * 10)


def test_ring_wrap_when_buffer_has_data() -> None:
    buf = ReplayBuffer(6, OBS, ACT)
    buf.pos = 4
    add_demonstrations(buf, make_demos([4]), horizon=1, bonus=1.0)
    assert buf.pos == 2 and buf.full
    assert buf.observations[[4, 5, 0, 1], 0, 1].tolist() == [0, 1, 2, 3]


def test_bad_input_writes_nothing() -> None:
    buf = ReplayBuffer(10, OBS, ACT)
    before = buf.observations.copy()
    wrong_obs = gym.spaces.Box(-1, 1, (5,), np.float32)
    with pytest.raises(SpaceMismatchError, match=r"observations \(3,\) vs the buffer's \(5,\).*actions \(2,\)"):
        add_demonstrations(ReplayBuffer(10, wrong_obs, ACT), make_demos([3]))
    with pytest.raises(InvalidParameterError, match=r"need 12 rows per env; the buffer holds 10"):
        add_demonstrations(buf, make_demos([12]))
    demos = make_demos([3])
    bad = Transitions(**{**demos.__dict__, "rewards": np.array([0.0, np.nan, 100.0])})
    with pytest.raises(InvalidParameterError, match="finite"):
        add_demonstrations(buf, bad)
    with pytest.raises(InvalidParameterError, match=r"`horizon` \(L\) should be an integer >= 1. Received 0"):
        add_demonstrations(buf, demos, horizon=0)
    with pytest.raises(InvalidParameterError, match=r"`bonus` \(b\) should be a finite number >= 0. Received -1"):
        add_demonstrations(buf, demos, bonus=-1.0)
    with pytest.raises(SpaceMismatchError, match=r"observations \(3,\) vs the buffer's \{'o': \(3,\)\}"):
        add_demonstrations(DictReplayBuffer(10, gym.spaces.Dict({"o": OBS}), ACT), demos)
    assert buf.pos == 0 and not buf.full
    np.testing.assert_array_equal(buf.observations, before)


def _three_step_demo() -> Transitions:
    """One successful 3-step demonstration (R = 100 on its last step)."""
    ends = np.array([2, 1, 0])
    z = np.zeros((3, 2))
    return Transitions(z, np.zeros((3, 1)), np.array([0, 0, 100.0]), z, ends == 0, ends < 0, ends, ends >= 0, ends >= 0)


def _small_plain_buffer() -> ReplayBuffer:
    return ReplayBuffer(8, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)))


def test_a_bonus_above_the_bound_is_refused_and_nothing_is_written() -> None:
    from r2wrap import BonusAboveBoundError

    buf = _small_plain_buffer()
    with pytest.raises(BonusAboveBoundError, match="80.0"):
        add_demonstrations(buf, _three_step_demo(), horizon=2, bonus=80.0)
    assert buf.pos == 0


def test_a_zero_success_reward_is_refused_and_nothing_is_written() -> None:
    buf = _small_plain_buffer()
    with pytest.raises(InvalidParameterError, match="Received 0.0"):
        add_demonstrations(buf, _three_step_demo(), horizon=2, success_reward=0.0)
    assert buf.pos == 0


def test_a_nan_reward_is_refused_with_the_argument_named() -> None:
    t = _three_step_demo()
    bad = Transitions(t.observations, t.actions, np.array([0, np.nan, 100.0]), *list(vars(t).values())[3:])
    with pytest.raises(InvalidParameterError, match=r"`rewards`.*nan"):
        add_demonstrations(_small_plain_buffer(), bad, horizon=2, bonus=1.0)


def test_demonstrations_labelled_by_to_transitions_get_the_bonus_once() -> None:
    from r2wrap.datasets import to_transitions

    t = _three_step_demo()
    episode = type("Episode", (), {})()
    episode.observations = np.zeros((4, 2))
    episode.actions, episode.rewards = t.actions, t.rewards
    episode.terminations, episode.truncations = t.terminations, t.truncations
    episode.infos = {"success": [False, False, True]}
    buf = _small_plain_buffer()
    add_demonstrations(buf, to_transitions([episode], horizon=5), horizon=5)
    assert buf.rewards[:3, 0].tolist() == [20.0, 20.0, 100.0]
