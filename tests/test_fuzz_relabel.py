"""Hypothesis fuzzing of the framework-free paths (``relabel_rewards``, ``EpisodeRelabeler``).

Every example is checked with ``assert_relabelled`` against the slow reference of
``r2wrap.testing.reference`` over random episode lengths, success patterns, L, b, n_envs and
buffer sizes (including buffers smaller than one episode).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from r2wrap import EpisodeRelabeler, RewardRelabelWrapper, relabel_rewards
from r2wrap.testing import TaggedEnv, assert_relabelled, episode_truth, reference_bonuses

FUZZ = settings(
    deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow], max_examples=300
)

success_steps = st.one_of(st.integers(2, 5), st.none(), st.integers(1, 9))  # mostly within the limit
patterns = st.lists(success_steps, min_size=1, max_size=4)
limits = st.one_of(st.integers(4, 8), st.integers(1, 8))
horizons = st.integers(1, 6)
fractions = st.floats(0.0, 1.0)  # of the bound R / L
modes = st.sampled_from(["add", "replace"])


@FUZZ
@given(
    pattern=patterns,
    limit=limits,
    n_episodes=st.integers(1, 6),
    horizon=horizons,
    frac=fractions,
    mode=modes,
    size=st.integers(1, 40),
    running=st.integers(0, 8),
)
def test_relabel_rewards_against_reference(
    pattern: list[int | None],
    limit: int,
    n_episodes: int,
    horizon: int,
    frac: float,
    mode: Any,
    size: int,
    running: int,
) -> None:
    env = TaggedEnv(success_at=pattern, max_episode_steps=limit)
    bonus = frac * 100.0 / horizon
    truths = [episode_truth(env, k) for k in range(n_episodes)]
    obs = np.array([[0, t.episode, s] for t in truths for s in range(t.length)], dtype=np.float32)
    raw = np.zeros(len(obs))
    raw[np.cumsum([t.length for t in truths]) - 1] = [100.0 * t.success for t in truths]
    rewards = relabel_rewards(
        raw, [t.success for t in truths], horizon, bonus, mode=mode, lengths=[t.length for t in truths]
    )
    assert_relabelled({"observations": obs, "rewards": rewards}, env=env, horizon=horizon, bonus=bonus, mode=mode)
    # A user's FIFO ring of `size` rows that also holds the first steps of a still-running episode.
    nxt = episode_truth(env, n_episodes)
    partial = np.array([[0, n_episodes, s] for s in range(min(running, nxt.length - 1))], dtype=np.float32)
    ring_obs = np.concatenate([obs, partial.reshape(-1, 3)])[-size:]
    ring_rewards = np.concatenate([rewards, np.zeros(len(partial))])[-size:]
    checked = assert_relabelled(
        {"observations": ring_obs, "rewards": ring_rewards}, env=env, horizon=horizon, bonus=bonus, mode=mode
    )
    assert checked.transitions == len(ring_obs)
    event("ring smaller than the run" if size < len(obs) + len(partial) else "ring holds the whole run")
    event("bonus transitions checked" if checked.bonus_transitions else "no bonus transition in the ring")


def _run_relabeler(envs: list[TaggedEnv], n_steps: int, relabeler: EpisodeRelabeler, batch: bool) -> list[Any]:
    wrapped = [RewardRelabelWrapper(e, terminate_on_success=True) for e in envs]
    obs = [w.reset(seed=i)[0] for i, w in enumerate(wrapped)]
    for _ in range(n_steps):
        steps = [w.step(w.action_space.sample()) for w in wrapped]
        if batch:
            relabeler.push_batch(
                rewards=[s[1] for s in steps],
                terminated=[s[2] for s in steps],
                truncated=[s[3] for s in steps],
                success=[s[4]["is_success"] for s in steps],
                obs=np.stack(obs),
            )
        else:
            for i, (_, r, te, tr, info) in enumerate(steps):
                relabeler.push(i, reward=r, terminated=te, truncated=tr, success=info["is_success"], obs=obs[i])
        obs = [w.reset()[0] if s[2] or s[3] else s[0] for w, s in zip(wrapped, steps, strict=True)]
    return relabeler.pop()


@FUZZ
@given(
    env_patterns=st.lists(patterns, min_size=1, max_size=3),
    limit=limits,
    n_steps=st.one_of(st.integers(8, 30), st.integers(1, 30)),
    horizon=horizons,
    frac=fractions,
    mode=modes,
    adaptive=st.booleans(),
    window=st.integers(1, 5),
    decay=st.one_of(st.none(), st.tuples(st.integers(1, 4), st.integers(1, 4))),
    batch=st.booleans(),
    size=st.integers(1, 30),
)
def test_episode_relabeler_against_reference(
    env_patterns: list[list[int | None]],
    limit: int,
    n_steps: int,
    horizon: int,
    frac: float,
    mode: Any,
    adaptive: bool,
    window: int,
    decay: tuple[int, int] | None,
    batch: bool,
    size: int,
) -> None:
    envs = [TaggedEnv(success_at=p, max_episode_steps=limit, env_id=i) for i, p in enumerate(env_patterns)]
    bonus = frac * 100.0 / horizon
    decay_options: dict[str, Any] = {"decay": False}
    if decay is not None:
        decay_options = {"decay": True, "patience": decay[0], "decay_episodes": decay[1]}
    relabeler = EpisodeRelabeler(
        len(envs), horizon=horizon, bonus=bonus, mode=mode, adaptive=adaptive, window=window, **decay_options
    )
    episodes = _run_relabeler(envs, n_steps, relabeler, batch)
    # push_batch() shares one bonus among the episodes that end together; push() records each as it ends.
    expected, _ = reference_bonuses(
        envs, n_steps, bonus=bonus, window=window, adaptive=adaptive, shared=batch, **decay_options
    )
    checked = assert_relabelled(episodes, env=envs, horizon=horizon, bonus=expected, mode=mode)
    assert checked.running == 0
    event("bonus transitions checked" if checked.bonus_transitions else "no bonus transition")
    event("decay started" if relabeler.schedule.decay_start is not None else "no decay")
    # The finished episodes written to a user's ring buffer of `size` rows (FIFO).
    ring: deque[tuple[np.ndarray, float]] = deque(maxlen=size)
    for ep in episodes:
        ring.extend(zip(ep.fields["obs"], ep.rewards, strict=True))
    if ring:
        data = {"observations": np.stack([o for o, _ in ring]), "rewards": np.array([r for _, r in ring])}
        assert_relabelled(data, env=envs, horizon=horizon, bonus=expected, mode=mode)
