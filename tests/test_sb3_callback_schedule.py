"""Who owns ζ with R2Callback, and a model that already has a schedule."""

from __future__ import annotations

from pathlib import Path

import pytest
from stable_baselines3 import SAC

import r2wrap
from r2wrap import BonusSchedule
from r2wrap.errors import InvalidParameterError, ScheduleConflictError
from r2wrap.sb3 import R2Callback
from r2wrap.testing import TaggedEnv

GAMMA = 0.95


def sac(env: object) -> SAC:
    return SAC("MlpPolicy", env, gamma=GAMMA, learning_starts=10**6, buffer_size=200, policy_kwargs={"net_arch": [4]})


# -- 8.7 -----------------------------------------------------------------------------------------
def test_callback_schedule_exists_when_built_and_the_wrapper_shares_it() -> None:
    cb = R2Callback(horizon=2)
    assert isinstance(cb.schedule, BonusSchedule)
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), schedule=cb.schedule)
    assert env.schedule is cb.schedule and not env.owns_schedule
    model = sac(env)
    model.learn(9, callback=cb)
    assert cb.schedule is env.schedule and model.r2_schedule is cb.schedule
    assert cb.schedule.bonus == pytest.approx(r2wrap.max_bonus(100.0, 2, GAMMA))  # not the private b = 50
    assert cb.schedule.episodes == 3  # the callback recorded them; the wrapper only read


def test_callback_given_bonus_is_fixed_at_construction() -> None:
    cb = R2Callback(horizon=2, bonus=4.0, adaptive=False)
    assert cb.schedule.bonus == 4.0 and cb.schedule.value == 4.0 and not cb.schedule.adaptive


def test_callback_bonus_above_the_models_bound_is_refused_at_learn() -> None:
    cb = R2Callback(horizon=5, bonus=19.0)  # below R/L = 20, above 17.1 at gamma 0.95
    with pytest.raises(r2wrap.BonusAboveBoundError):
        sac(r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=GAMMA)).learn(2, callback=cb)


def test_wrapper_refuses_an_explicit_schedule_none() -> None:
    with pytest.raises(InvalidParameterError, match=r"`schedule` is None"):
        r2wrap.RewardRelabelWrapper(TaggedEnv(), schedule=None)


# -- 8.5 -----------------------------------------------------------------------------------------
def test_new_settings_on_a_model_with_a_schedule_raise() -> None:
    model = sac(r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=GAMMA))
    model.learn(9, callback=R2Callback(horizon=2, bonus=5.0, adaptive=False))
    with pytest.raises(ScheduleConflictError, match=r"bonus.*2\.0.*5\.0"):
        model.learn(3, callback=R2Callback(horizon=2, bonus=2.0, decay=False))
    with pytest.raises(ScheduleConflictError, match=r"schedule="):
        model.learn(3, callback=R2Callback(horizon=2, schedule=BonusSchedule(5.0, adaptive=True)))


def test_same_or_no_settings_continue_the_models_schedule(tmp_path: Path) -> None:
    env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3), gamma=GAMMA)
    model = sac(env)
    first = R2Callback(horizon=2, bonus=5.0, adaptive=False)
    model.learn(9, callback=first)
    assert first.schedule.episodes == 3
    again = R2Callback(horizon=2, bonus=5.0, adaptive=False)  # the same settings: continue
    model.learn(3, callback=again, reset_num_timesteps=False)
    assert again.schedule.episodes == 4 and model.r2_schedule is again.schedule
    model.save(tmp_path / "m.zip")
    loaded = SAC.load(tmp_path / "m.zip", env=env)
    plain = R2Callback(horizon=2)  # no settings: continue the loaded schedule, in the callback's own object
    shared = plain.schedule
    loaded.learn(3, callback=plain)
    assert plain.schedule is shared and shared.episodes == 5 and shared.bonus == 5.0 and not shared.adaptive
