"""Runs of tagged envs into an SB3 replay buffer, by SB3's learn() or by a loop of one's own.

Every way in feeds the same episodes, so the stored contents must be the same: SB3 with
``DummyVecEnv`` (which casts observations to the space's dtype) or ``SubprocVecEnv`` (which does
not), and a CleanRL-style loop handing float32 or float64 observations to ``buffer.add``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

import r2wrap
from r2wrap.testing.envs import SuccessPattern, TaggedEnv

GAMMA = 0.9
#: The fourth observation entry: 0.1 as float64 is not 0.1 as float32.
TENTH = 0.1

#: A chunk of a run: (steps per env, what comes before it): "continue", "learn_reset" (the envs are
#: reset mid-episode, as a learn() with reset_num_timesteps=True does) or "buffer_reset" (buffer.reset()).
Chunk = tuple[int, str]


class Float64Obs(gym.ObservationWrapper):  # type: ignore[type-arg]
    """Observations as float64 with a 0.1 in the fourth entry; the space stays float32 (as many envs do)."""

    def observation(self, observation: Any) -> Any:
        out = np.asarray(observation, dtype=np.float64).copy()
        out[3] = TENTH
        return out


def make_env(env_id: int, success_at: SuccessPattern, limit: int) -> gym.Env[Any, Any]:
    """A tagged env (obs ``[env_id, episode, step, 0.1]``, float64) in the R² form (ends on success)."""
    env = Float64Obs(TaggedEnv(success_at=success_at, max_episode_steps=limit, env_id=env_id, obs_dim=4))
    return r2wrap.RewardRelabelWrapper(env, gamma=GAMMA, bonus=0.0)


def factories(patterns: Sequence[SuccessPattern], limit: int) -> list[Callable[[], gym.Env[Any, Any]]]:
    return [lambda i=i, p=p: make_env(i, p, limit) for i, p in enumerate(patterns)]


def vec_env(patterns: Sequence[SuccessPattern], limit: int, subproc: bool = False) -> Any:
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    fns = factories(patterns, limit)
    return SubprocVecEnv(fns, start_method="fork") if subproc else DummyVecEnv(fns)


def sac(venv: Any, buffer_class: Any, rows: int, **rb_kwargs: Any) -> Any:
    from stable_baselines3 import SAC

    return SAC(
        "MlpPolicy",
        venv,
        gamma=GAMMA,
        learning_starts=10**6,
        buffer_size=rows * venv.num_envs,
        policy_kwargs={"net_arch": [4]},
        replay_buffer_class=buffer_class,
        replay_buffer_kwargs={"gamma": GAMMA, **rb_kwargs},
        seed=0,
    )


def run_sb3(model: Any, chunks: Sequence[Chunk]) -> Any:
    """SB3's own loop: one learn() per chunk, with the callback that cuts what a resetting learn() abandons."""
    from r2wrap.sb3 import EpisodeCutCallback

    n_envs = model.get_env().num_envs
    for k, (steps, event) in enumerate(chunks):
        if k and event == "buffer_reset":
            model.replay_buffer.reset()
        reset = k == 0 or event == "learn_reset"
        model.learn(steps * n_envs, reset_num_timesteps=reset, callback=EpisodeCutCallback())
    return model.replay_buffer


def run_loop(
    buffer: Any,
    patterns: Sequence[SuccessPattern],
    limit: int,
    chunks: Sequence[Chunk],
    dtype: Any,
    key: str | None = None,
) -> Any:
    """A CleanRL-style loop: step each env, hand ``buffer.add`` observations of ``dtype``, reset on done.

    With ``key`` the observations go in as dicts ``{key: obs}`` (a dict replay buffer).
    """

    def as_given(x: np.ndarray) -> Any:
        x = x.astype(dtype)
        return x if key is None else {key: x}

    envs = [make() for make in factories(patterns, limit)]
    act = np.zeros((len(envs), 1), dtype=np.float32)
    obs = np.zeros(0)
    for k, (steps, event) in enumerate(chunks):
        if k == 0 or event == "learn_reset":
            if k:
                buffer.abandon_episodes()  # this loop resets its envs mid-episode: it says so
            obs = np.stack([env.reset()[0] for env in envs])
        elif event == "buffer_reset":
            buffer.reset()
        for _ in range(steps):
            nxt, real_next, rewards, dones, infos = [], [], [], [], []
            for env in envs:
                o, r, terminated, truncated, info = env.step(act[0])
                done = terminated or truncated
                real_next.append(o)
                nxt.append(env.reset()[0] if done else o)
                rewards.append(r)
                dones.append(done)
                infos.append({"is_success": info["is_success"], "TimeLimit.truncated": truncated and not terminated})
            buffer.add(
                as_given(obs),
                as_given(np.stack(real_next)),
                act,
                np.asarray(rewards),
                np.asarray(dones),
                infos,
            )
            obs = np.stack(nxt)
    return buffer


def stored(buffer: Any) -> dict[str, Any]:
    """What a buffer holds, array by array (R² records included where it has them)."""
    names = ("observations", "next_observations", "rewards", "dones", "timeouts", "steps_to_end", "raw_rewards")
    out: dict[str, Any] = {}
    for name in names:
        value = getattr(buffer, name, None)
        if isinstance(value, dict):  # a dict buffer: one array per key
            out.update({f"{name}[{k}]": np.array(v) for k, v in value.items()})
        elif value is not None:
            out[name] = np.array(value)
    out["pos"], out["full"] = buffer.pos, buffer.full
    return out


def assert_same_contents(a: Any, b: Any, what: str) -> None:
    got, want = stored(a), stored(b)
    assert got.keys() == want.keys(), what
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=f"{what}: {name}")
