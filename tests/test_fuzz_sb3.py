"""Hypothesis fuzzing of the SB3 adapters (``R2Callback``, ``R2ReplayBuffer``) against the slow reference.

Random success patterns per sub-env, episode limits, L, b, n_envs, modes, ζ windows and buffer
sizes (rows per sub-env, down to 1: smaller than an episode, so the ring wraps mid-episode).
No gradient step is taken (``learning_starts`` beyond the run): only the bookkeeping runs.
"""

from __future__ import annotations

from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, event, given, settings
from hypothesis import strategies as st

pytest.importorskip("stable_baselines3")

from stable_baselines3 import SAC

from r2wrap.sb3 import EpisodeCutCallback, R2Callback, R2DictReplayBuffer, R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.testing import assert_relabelled, make_tagged_vec_env, reference_bonuses

FUZZ = settings(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
    max_examples=150,
    phases=[Phase.explicit, Phase.generate, Phase.shrink],
)
GAMMA = 0.99

success_steps = st.one_of(st.integers(2, 5), st.none(), st.integers(1, 9))  # mostly within the limit
patterns = st.lists(success_steps, min_size=1, max_size=4)


def discounted_bound(horizon: int, gamma: float, success_reward: float = 100.0) -> float:
    """Eq. (1) written out: b · Σ_{i<L} γ^i ≤ R · γ^L."""
    total = 0.0
    for i in range(horizon):
        total += gamma**i
    return success_reward * gamma**horizon / total


def sac(venv: Any, rows: int, dict_obs: bool, **kwargs: Any) -> SAC:
    return SAC(
        "MultiInputPolicy" if dict_obs else "MlpPolicy",
        venv,
        gamma=GAMMA,
        learning_starts=10**6,
        buffer_size=rows * venv.num_envs,
        policy_kwargs={"net_arch": [4]},
        seed=0,
        **kwargs,
    )


def options(decay: tuple[int, int] | None) -> dict[str, Any]:
    """The schedule's decay options for an example (no decay, or a short patience and length)."""
    if decay is None:
        return {"decay": False}
    return {"decay": True, "patience": decay[0], "decay_episodes": decay[1]}


def describe(checked: Any, buffer: Any, schedule: Any) -> None:
    """Label the example in hypothesis' statistics, to show the suite is not vacuous."""
    event("decay started" if schedule.decay_start is not None else "no decay")
    event("bonus transitions checked" if checked.bonus_transitions else "no bonus transition")
    event("ring buffer wrapped" if buffer.full else "ring buffer not full")
    event("a running episode stored" if checked.running else "no running episode")
    event("an abandoned episode stored" if checked.abandoned else "no abandoned episode")


cases = {
    "env_patterns": st.lists(patterns, min_size=1, max_size=3),
    "limit": st.one_of(st.integers(4, 8), st.integers(1, 8)),
    "n_steps": st.one_of(st.integers(8, 30), st.integers(1, 30)),
    "horizon": st.integers(1, 6),
    "frac": st.floats(0.0, 1.0),
    "mode": st.sampled_from(["add", "replace"]),
    "adaptive": st.booleans(),
    "window": st.integers(1, 5),
    "decay": st.one_of(st.none(), st.tuples(st.integers(1, 4), st.integers(1, 4))),  # (patience, decay_episodes)
    "rows": st.integers(1, 40),
    "dict_obs": st.booleans(),
}


def run_in_chunks(model: SAC, venv: Any, n_steps: int, resets: list[bool], **learn_kwargs: Any) -> list[int]:
    """learn() in ``len(resets) + 1`` calls; ``resets[k]``: call k+1 resets the envs (abandons episodes).

    Returns the step counts after which the envs were reset (for the reference timeline).
    """
    chunks, done, reset_at = len(resets) + 1, 0, []
    for k in range(chunks):
        steps = n_steps * (k + 1) // chunks - done
        if steps:
            reset = k == 0 or resets[k - 1]
            if reset and k:
                reset_at.append(done)
            model.learn(steps * venv.num_envs, reset_num_timesteps=reset, **learn_kwargs)
        done += steps
    return reset_at


@FUZZ
@given(**cases, resets=st.lists(st.booleans(), max_size=2))
def test_r2_callback_against_reference(
    resets: list[bool],
    env_patterns: list[list[int | None]],
    limit: int,
    n_steps: int,
    horizon: int,
    frac: float,
    mode: Any,
    adaptive: bool,
    window: int,
    decay: tuple[int, int] | None,
    rows: int,
    dict_obs: bool,
) -> None:
    key = "observation" if dict_obs else None
    venv = make_tagged_vec_env(len(env_patterns), patterns=env_patterns, max_episode_steps=limit, observation_key=key)
    bonus = frac * discounted_bound(horizon, GAMMA)
    model = sac(venv, rows, dict_obs)
    callback = R2Callback(horizon=horizon, bonus=bonus, mode=mode, adaptive=adaptive, window=window, **options(decay))
    # The run may come in several learn() calls (a chunked or resumed run): episodes run across those
    # with reset_num_timesteps=False; those with True reset the envs and abandon the running episodes.
    reset_at = run_in_chunks(model, venv, n_steps, resets, callback=callback)
    # The callback freezes the bonus when the episode ends; same-step episodes share it.
    expected, _ = reference_bonuses(
        venv, n_steps, bonus=bonus, window=window, adaptive=adaptive, resets=reset_at, **options(decay)
    )
    checked = assert_relabelled(model.replay_buffer, env=venv, horizon=horizon, bonus=expected, mode=mode)
    describe(checked, model.replay_buffer, callback.schedule)


@FUZZ
@given(**cases, n_step=st.booleans(), resets=st.lists(st.booleans(), max_size=2))
def test_r2_replay_buffer_against_reference(
    n_step: bool,
    resets: list[bool],
    env_patterns: list[list[int | None]],
    limit: int,
    n_steps: int,
    horizon: int,
    frac: float,
    mode: Any,
    adaptive: bool,
    window: int,
    decay: tuple[int, int] | None,
    rows: int,
    dict_obs: bool,
) -> None:
    key = "observation" if dict_obs else None
    venv = make_tagged_vec_env(len(env_patterns), patterns=env_patterns, max_episode_steps=limit, observation_key=key)
    bonus = frac * discounted_bound(horizon, GAMMA)
    model = sac(
        venv,
        rows,
        dict_obs,
        replay_buffer_class=R2DictReplayBuffer if dict_obs else (R2NStepReplayBuffer if n_step else R2ReplayBuffer),
        replay_buffer_kwargs={
            **({"n_steps": 3} if n_step and not dict_obs else {}),
            "gamma": GAMMA,
            "horizon": horizon,
            "bonus": bonus,
            "mode": mode,
            "schedule_kwargs": {"adaptive": adaptive, "window": window, **options(decay)},
        },
    )
    # the callback cuts the episodes each learn() that resets abandons (the buffer cannot see learn())
    reset_at = run_in_chunks(model, venv, n_steps, resets, callback=EpisodeCutCallback())
    # The buffer applies the schedule's current value to every stored bonus transition.
    _, now = reference_bonuses(
        venv, n_steps, bonus=bonus, window=window, adaptive=adaptive, resets=reset_at, **options(decay)
    )
    assert model.replay_buffer.schedule.value == pytest.approx(now)
    checked = assert_relabelled(model.replay_buffer, env=venv, horizon=horizon, bonus=now, mode=mode)
    describe(checked, model.replay_buffer, model.replay_buffer.schedule)
