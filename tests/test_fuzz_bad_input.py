"""Every kind of bad input across the public API: the error type, a message naming the argument and
the value received, and nothing lost or changed by the refused call.

Each case is one row of ``CASES`` (kind, API, call); ``tests/fuzz_counts.py`` counts them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import (
    BonusAboveBoundError,
    BonusSchedule,
    EpisodeRelabeler,
    InvalidParameterError,
    MissingSuccessSignalError,
    RewardRelabelWrapper,
    SpaceMismatchError,
    check_bonus,
    max_bonus,
    relabel_rewards,
)
from r2wrap.testing import TaggedEnv, assert_relabelled, check_env, make_tagged_vec_env
from r2wrap.transitions import Transitions

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3 import PPO, SAC  # noqa: E402
from stable_baselines3.common.buffers import ReplayBuffer  # noqa: E402

from r2wrap.datasets import to_transitions  # noqa: E402
from r2wrap.sb3 import R2Callback, R2ReplayBuffer, add_demonstrations  # noqa: E402

OBS = gym.spaces.Box(-1, 1, (2,))
ACT = gym.spaces.Box(-1, 1, (1,))
NAN, INF = float("nan"), float("inf")


@dataclass(frozen=True)
class Bad:
    """One bad input: ``call(state)`` must raise ``error`` with every string of ``says`` in its message."""

    kind: str
    api: str
    error: type[Exception]
    says: tuple[str, ...]
    call: Callable[[Any], Any]
    setup: Callable[[], Any] = lambda: None

    @property
    def id(self) -> str:
        return f"{self.kind} | {self.api}"


# -- the states a bad call must leave as they were ----------------------------------------------------


def relabeler() -> EpisodeRelabeler:
    rl = EpisodeRelabeler(2, horizon=2, bonus=5.0, adaptive=False)
    rl.push(0, reward=0.0, terminated=False, truncated=False, success=False, obs=np.zeros(3))
    return rl


def r2_buffer() -> R2ReplayBuffer:
    buf = R2ReplayBuffer(8, OBS, ACT, horizon=2, bonus=5.0)
    buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([0.0]), np.array([False]), [{}])
    return buf


def plain_buffer() -> ReplayBuffer:
    return ReplayBuffer(8, OBS, ACT)


def demos(reward: float = 100.0, obs_dim: int = 2, act_dim: int = 1) -> Transitions:
    ends = np.array([2, 1, 0])
    return Transitions(
        np.zeros((3, obs_dim)), np.zeros((3, act_dim)), np.array([0.0, 0.0, reward]), np.zeros((3, obs_dim)),
        ends == 0, np.zeros(3, bool), ends, np.ones(3, bool), np.ones(3, bool),
    )  # fmt: skip


def minari_like_episode(last_reward: float) -> Any:
    """An episode as Minari gives it: T+1 observations, T of everything else."""
    ends = np.array([2, 1, 0])
    rewards = np.array([0.0, 0.0, last_reward])
    return SimpleNamespace(
        observations=np.zeros((4, 2)),
        actions=np.zeros((3, 1)),
        rewards=rewards,
        terminations=ends == 0,
        truncations=ends < 0,
        infos={"success": [False, False, True]},
    )


def sac(success_at: int = 2, replay_buffer_class: Any = None, replay_buffer_kwargs: Any = None, **kwargs: Any) -> SAC:
    venv = make_tagged_vec_env(1, success_at=success_at, max_episode_steps=3, **kwargs)
    return SAC(
        "MlpPolicy",
        venv,
        learning_starts=10**6,
        buffer_size=16,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_class=replay_buffer_class,
        replay_buffer_kwargs=replay_buffer_kwargs,
    )


def learn(model: Any, callback: Any) -> Any:
    return model.learn(4, callback=callback)


def wrapper_step(env: gym.Env[Any, Any]) -> Any:
    env.reset(seed=0)
    return env.step(env.action_space.sample())


class NanRewardEnv(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        obs, _, *rest = super().step(action)
        return (obs, NAN, *rest)


def snapshot(state: Any) -> Any:
    """What must not change: the buffer arrays and counters, the relabeler's running episodes, ..."""
    if state is None:
        return None
    if isinstance(state, np.ndarray):
        return state.copy()
    if isinstance(state, EpisodeRelabeler):
        return (
            [state.running_length(i) for i in range(state.n_envs)],
            len(state._finished),
            state.schedule.state_dict(),
        )
    if isinstance(state, ReplayBuffer):
        arrays = {k: v.copy() for k, v in vars(state).items() if isinstance(v, np.ndarray)}
        return (state.pos, state.full, arrays, getattr(state, "rows_written", None))
    if isinstance(state, SAC):
        return snapshot(state.replay_buffer)
    if isinstance(state, PPO):
        return None  # refused before any rollout: nothing of the callback's to compare
    if isinstance(state, gym.Env):
        return None  # an env that stepped cannot step back; the wrapper keeps no partial record
    if isinstance(state, tuple):
        return tuple(snapshot(s) for s in state)
    raise TypeError(state)


def same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


IPE, NoSuccess = InvalidParameterError, MissingSuccessSignalError
R, L = 100.0, 5
ONE = {"observations": [[0, 0, 0]], "rewards": [0.0]}  # one tagged transition
ABOVE = max_bonus(R, L) + 1.0  # above the undiscounted bound (21.0)

CASES: list[Bad] = [
    # -- L < 1 (and L not an integer) ---------------------------------------------------------------
    Bad("L < 1", "relabel_rewards", IPE, ("`horizon`", "Received 0"),
        lambda _: relabel_rewards([0.0, 100.0], True, horizon=0, bonus=1.0)),
    Bad("L < 1", "max_bonus", IPE, ("`horizon`", "Received -3"), lambda _: max_bonus(R, -3)),
    Bad("L < 1", "BonusSchedule", IPE, ("`horizon`", "Received 0"),
        lambda _: BonusSchedule(1.0, success_reward=R, horizon=0)),
    Bad("L < 1", "EpisodeRelabeler", IPE, ("`horizon`", "Received 0"),
        lambda _: EpisodeRelabeler(1, horizon=0)),
    Bad("L < 1", "RewardRelabelWrapper", IPE, ("`horizon`", "Received 0"),
        lambda _: RewardRelabelWrapper(TaggedEnv(), horizon=0)),
    Bad("L < 1", "R2Callback", IPE, ("`horizon`", "Received 0"), lambda _: R2Callback(horizon=0)),
    Bad("L < 1", "R2ReplayBuffer", IPE, ("`horizon`", "Received 0"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, horizon=0)),
    Bad("L < 1", "add_demonstrations", IPE, ("`horizon`", "Received 0"),
        lambda buf: add_demonstrations(buf, demos(), horizon=0), plain_buffer),
    Bad("L < 1", "assert_relabelled", IPE, ("`horizon`", "Received 0"),
        lambda _: assert_relabelled(ONE, env=TaggedEnv(), horizon=0, bonus=1.0)),
    Bad("L not an integer", "relabel_rewards", IPE, ("`horizon`", "Received 2.5"),
        lambda _: relabel_rewards([0.0, 100.0], True, horizon=2.5, bonus=1.0)),  # type: ignore[arg-type]
    Bad("L not an integer", "EpisodeRelabeler", IPE, ("`horizon`", "Received '5'"),
        lambda _: EpisodeRelabeler(1, horizon="5")),  # type: ignore[arg-type]
    # -- b < 0, b not finite -----------------------------------------------------------------------------
    Bad("b < 0", "relabel_rewards", IPE, ("`bonus`", "Received -1.0"),
        lambda _: relabel_rewards([0.0, 100.0], True, horizon=1, bonus=-1.0)),
    Bad("b < 0", "check_bonus", IPE, ("`bonus`", "Received -1.0"), lambda _: check_bonus(-1.0, R, L)),
    Bad("b < 0", "BonusSchedule", IPE, ("`bonus`", "Received -1.0"), lambda _: BonusSchedule(-1.0)),
    Bad("b < 0", "EpisodeRelabeler", IPE, ("`bonus`", "Received -1.0"),
        lambda _: EpisodeRelabeler(1, bonus=-1.0)),
    Bad("b < 0", "RewardRelabelWrapper", IPE, ("`bonus`", "Received -1.0"),
        lambda _: RewardRelabelWrapper(TaggedEnv(), bonus=-1.0)),
    Bad("b < 0", "R2ReplayBuffer", IPE, ("`bonus`", "Received -1.0"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, bonus=-1.0)),
    Bad("b < 0", "R2Callback", IPE, ("`bonus`", "Received -1.0"),
        lambda model: learn(model, R2Callback(bonus=-1.0)), sac),
    Bad("b < 0", "add_demonstrations", IPE, ("`bonus`", "Received -1.0"),
        lambda buf: add_demonstrations(buf, demos(), bonus=-1.0), plain_buffer),
    Bad("b < 0", "assert_relabelled", IPE, ("`bonus`", "Received -1.0"),
        lambda _: assert_relabelled(ONE, env=TaggedEnv(), horizon=1, bonus=-1.0)),
    Bad("b not finite", "relabel_rewards", IPE, ("`bonus`", "Received nan"),
        lambda _: relabel_rewards([0.0, 100.0], True, horizon=1, bonus=NAN)),
    Bad("b not finite", "BonusSchedule", IPE, ("`bonus`", "Received inf"), lambda _: BonusSchedule(INF)),
    # -- b above the bound of eq. (1) ---------------------------------------------------------------------
    Bad("b above bound", "check_bonus", BonusAboveBoundError, ("`bonus` 18.0", "17.1025"),
        lambda _: check_bonus(18.0, R, L, 0.95)),
    Bad("b above bound", "BonusSchedule", BonusAboveBoundError, ("`bonus` 21.0", "20.0"),
        lambda _: BonusSchedule(ABOVE, success_reward=R, horizon=L)),
    Bad("b above bound", "EpisodeRelabeler", BonusAboveBoundError, ("`bonus` 21.0", "20.0"),
        lambda _: EpisodeRelabeler(1, horizon=L, bonus=ABOVE)),
    Bad("b above bound", "RewardRelabelWrapper", BonusAboveBoundError, ("`bonus` 21.0", "gamma=0.9"),
        lambda _: RewardRelabelWrapper(TaggedEnv(), horizon=L, bonus=ABOVE, gamma=0.9)),
    Bad("b above bound", "R2ReplayBuffer", BonusAboveBoundError, ("`bonus` 21.0", "20.0"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, horizon=L, bonus=ABOVE)),
    Bad("b above bound", "R2Callback (at learn)", BonusAboveBoundError, ("`bonus` 20.0", "gamma=0.99"),
        lambda model: learn(model, R2Callback(horizon=L, bonus=20.0)), sac),
    Bad("b above bound", "add_demonstrations", BonusAboveBoundError, ("`bonus` 80.0", "50.0"),
        lambda buf: add_demonstrations(buf, demos(), horizon=2, bonus=80.0), plain_buffer),
    # -- R <= 0 ---------------------------------------------------------------------------------------
    Bad("R <= 0", "max_bonus", IPE, ("`success_reward`", "Received 0"), lambda _: max_bonus(0, L)),
    Bad("R <= 0", "check_bonus", IPE, ("`success_reward`", "Received -1.0"),
        lambda _: check_bonus(1.0, -1.0, L)),
    Bad("R <= 0", "EpisodeRelabeler", IPE, ("`success_reward`", "Received -1.0"),
        lambda _: EpisodeRelabeler(1, success_reward=-1.0)),
    Bad("R <= 0", "RewardRelabelWrapper", IPE, ("`success_reward`", "Received 0.0"),
        lambda _: RewardRelabelWrapper(TaggedEnv(), success_reward=0.0)),
    Bad("R <= 0", "R2ReplayBuffer", IPE, ("`success_reward`", "Received 0.0"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, success_reward=0.0)),
    Bad("R <= 0", "R2Callback", IPE, ("`success_reward`", "Received -1.0"),
        lambda model: learn(model, R2Callback(success_reward=-1.0)), sac),
    Bad("R <= 0", "add_demonstrations", IPE, ("`success_reward`", "Received -1.0"),
        lambda buf: add_demonstrations(buf, demos(), success_reward=-1.0), plain_buffer),
    Bad("R <= 0", "assert_relabelled", IPE, ("`success_reward`", "Received 0.0"),
        lambda _: assert_relabelled(ONE, env=TaggedEnv(), horizon=1, bonus=1.0, success_reward=0.0)),
    Bad("R <= 0", "add_demonstrations (R=0)", IPE, ("`success_reward`", "Received 0.0"),
        lambda buf: add_demonstrations(buf, demos(), success_reward=0.0), plain_buffer),
    # -- gamma outside (0, 1] ----------------------------------------------------------------------
    Bad("gamma outside (0, 1]", "max_bonus", IPE, ("`gamma`", "Received 0"), lambda _: max_bonus(R, L, 0)),
    Bad("gamma outside (0, 1]", "check_bonus", IPE, ("`gamma`", "Received 1.5"),
        lambda _: check_bonus(1.0, R, L, 1.5)),
    Bad("gamma outside (0, 1]", "BonusSchedule", IPE, ("`gamma`", "Received -0.5"),
        lambda _: BonusSchedule(1.0, success_reward=R, horizon=L, gamma=-0.5)),
    Bad("gamma outside (0, 1]", "EpisodeRelabeler", IPE, ("`gamma`", "Received 1.5"),
        lambda _: EpisodeRelabeler(1, gamma=1.5)),
    Bad("gamma outside (0, 1]", "RewardRelabelWrapper", IPE, ("`gamma`", "Received 0.0"),
        lambda _: RewardRelabelWrapper(TaggedEnv(), gamma=0.0)),
    Bad("gamma outside (0, 1]", "R2ReplayBuffer", IPE, ("`gamma`", "Received 1.5"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, gamma=1.5)),
    Bad("gamma outside (0, 1]", "add_demonstrations", IPE, ("`gamma`", "Received 1.5"),
        lambda buf: add_demonstrations(buf, demos(), gamma=1.5), plain_buffer),
    # -- NaN / inf rewards --------------------------------------------------------------------------
    Bad("non-finite reward", "relabel_rewards", IPE, ("`rewards`", "index 1 holds nan"),
        lambda arr: relabel_rewards(arr, True, horizon=1, bonus=1.0), lambda: np.array([0.0, NAN, 100.0])),
    Bad("non-finite reward", "EpisodeRelabeler.push", IPE, ("`reward`", "Received inf"),
        lambda rl: rl.push(0, reward=INF, terminated=False, truncated=False, success=False, obs=np.zeros(3)),
        relabeler),
    Bad("non-finite reward", "EpisodeRelabeler.push_batch", IPE, ("`rewards`", "nan"),
        lambda rl: rl.push_batch(rewards=[0.0, NAN], terminated=[True, False], truncated=[False, False],
                                 success=[True, False], obs=np.zeros((2, 3))), relabeler),
    Bad("non-finite reward", "RewardRelabelWrapper.step", IPE, ("reward", "nan"),
        wrapper_step, lambda: RewardRelabelWrapper(NanRewardEnv(), keep_env_reward=True)),
    Bad("non-finite reward", "R2ReplayBuffer.add", IPE, ("`reward`", "Received [inf]"),
        lambda buf: buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([INF]), np.array([True]),
                            [{"is_success": True}]), r2_buffer),
    Bad("non-finite reward", "add_demonstrations", IPE, ("rewards", "nan"),
        lambda buf: add_demonstrations(buf, demos(reward=NAN), horizon=2, bonus=1.0), plain_buffer),
    Bad("non-finite reward", "to_transitions", IPE, ("rewards", "inf"),
        lambda _: to_transitions([minari_like_episode(INF)], horizon=2)),
    # -- missing success signal --------------------------------------------------------------------------
    Bad("missing success signal", "RewardRelabelWrapper.step", NoSuccess, ("success_key", "'success'"),
        wrapper_step, lambda: RewardRelabelWrapper(TaggedEnv(success_key=None))),
    Bad("missing success signal", "RewardRelabelWrapper(success_key=)", NoSuccess, ("'solved'", "'success'"),
        wrapper_step, lambda: RewardRelabelWrapper(TaggedEnv(), success_key="solved")),
    Bad("missing success signal", "R2ReplayBuffer.add", NoSuccess, ("is_success", "keys []"),
        lambda buf: buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([100.0]), np.array([True]),
                            [{}]), r2_buffer),
    Bad("missing success signal", "R2Callback", NoSuccess, ("is_success", "sub-env 0"),
        lambda model: learn(model, R2Callback(horizon=1, bonus=1.0)),
        lambda: sac(success_at=1, r2=False, terminate_on_success=True, success_key=None)),
    # -- space and shape mismatches ---------------------------------------------------------------------
    Bad("space mismatch", "add_demonstrations (observations)", SpaceMismatchError, ("observations (3,)", "(2,)"),
        lambda buf: add_demonstrations(buf, demos(obs_dim=3)), plain_buffer),
    Bad("space mismatch", "add_demonstrations (actions)", SpaceMismatchError, ("actions (2,)", "(1,)"),
        lambda buf: add_demonstrations(buf, demos(act_dim=2)), r2_buffer),
    Bad("shape mismatch", "EpisodeRelabeler.push_batch", IPE, ("`obs`", "shape (3, 3)"),
        lambda rl: rl.push_batch(rewards=[0.0, 0.0], terminated=[True, True], truncated=[False, False],
                                 success=[True, True], obs=np.zeros((3, 3))), relabeler),
    Bad("shape mismatch", "relabel_rewards(lengths=)", IPE, ("`lengths`", "sum of 4"),
        lambda _: relabel_rewards([0.0, 0.0, 100.0], True, 1, 1.0, lengths=[2, 2])),
    Bad("shape mismatch", "Transitions", IPE, ("`actions`", "shape (2, 1)"),
        lambda _: Transitions(*([np.zeros(3)] * 1), np.zeros((2, 1)), *([np.zeros(3)] * 7))),
    # -- an on-policy algorithm, or the bonus twice -----------------------------------------------------
    Bad("on-policy algorithm", "R2Callback", IPE, ("off-policy", "Received PPO"),
        lambda model: model.learn(8, callback=R2Callback()),
        lambda: PPO("MlpPolicy", make_tagged_vec_env(1), n_steps=8, batch_size=8, policy_kwargs={"net_arch": [4]})),
    Bad("bonus applied twice", "R2Callback + R2ReplayBuffer", IPE, ("R2ReplayBuffer", "not both"),
        lambda model: learn(model, R2Callback()),
        lambda: sac(replay_buffer_class=R2ReplayBuffer, replay_buffer_kwargs={"gamma": 0.99})),
    # -- other arguments out of range -----------------------------------------------------------------
    Bad("unknown mode", "relabel_rewards", IPE, ("`mode`", "Received 'mul'"),
        lambda _: relabel_rewards([0.0, 100.0], True, 1, 1.0, mode="mul")),  # type: ignore[arg-type]
    Bad("unknown mode", "EpisodeRelabeler", IPE, ("`mode`", "Received 'mul'"),
        lambda _: EpisodeRelabeler(1, mode="mul")),  # type: ignore[arg-type]
    Bad("unknown mode", "R2Callback", IPE, ("`mode`", "Received 'mul'"),
        lambda _: R2Callback(mode="mul")),  # type: ignore[arg-type]
    Bad("unknown mode", "R2ReplayBuffer", IPE, ("`mode`", "Received 'mul'"),
        lambda _: R2ReplayBuffer(8, OBS, ACT, mode="mul")),  # type: ignore[arg-type]
    Bad("n_envs < 1", "EpisodeRelabeler", IPE, ("`n_envs`", "Received 0"), lambda _: EpisodeRelabeler(0)),
    Bad("n_envs < 1", "make_tagged_vec_env", IPE, ("`n_envs`", "Received 0"),
        lambda _: make_tagged_vec_env(0)),
    Bad("env index out of range", "EpisodeRelabeler.push", IPE, ("`env_index`", "Received 2"),
        lambda rl: rl.push(2, reward=0.0, terminated=True, truncated=False, success=True), relabeler),
    Bad("schedule and bonus both", "EpisodeRelabeler", IPE, ("`schedule`", "bonus=3.0"),
        lambda _: EpisodeRelabeler(1, bonus=3.0, schedule=BonusSchedule(1.0))),
    Bad("episodes < 1", "check_env", IPE, ("`n_episodes`", "Received 0"),
        lambda _: check_env(TaggedEnv(), n_episodes=0)),
    Bad("policy not callable", "check_env", IPE, ("`policy`", "Received 'expert'"),
        lambda _: check_env(TaggedEnv(), policy="expert")),  # type: ignore[arg-type]
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input(case: Bad) -> None:
    state = case.setup()
    before = snapshot(state)
    with pytest.raises(case.error) as info:
        case.call(state)
    message = str(info.value)
    for text in case.says:
        assert text in message, f"{case.id}: {text!r} not in {message!r}"
    assert same(snapshot(state), before), f"{case.id}: the refused call changed the state"


def test_cases_are_distinct() -> None:
    assert len({c.id for c in CASES}) == len(CASES)


def test_relabeler_still_works_after_refusals() -> None:
    rl = relabeler()
    for case in CASES:
        if case.setup is relabeler:
            with pytest.raises(case.error):
                case.call(rl)
    ep = rl.push(0, reward=100.0, terminated=True, truncated=False, success=True, obs=np.zeros(3))
    assert ep is not None and ep.rewards.tolist() == [5.0, 100.0] and not math.isnan(ep.rewards.sum())
