"""Tiny demonstration sets for the doctests and tests of the learners (no dataset needed)."""

from __future__ import annotations

import numpy as np

from r2wrap.transitions import Transitions

__all__ = ["toy_demos"]


def toy_demos(
    episodes: int = 2, length: int = 3, *, obs_dim: int = 3, act_dim: int = 1, reward: float = 100.0, seed: int = 0
) -> Transitions:
    """``episodes`` successful episodes of ``length`` steps, raw sparse rewards (R on the last step).

    Observations are ``[episode, step, 0, ...]``, actions uniform in [-1, 1].

    Example:
        >>> t = toy_demos(2, 3)
        >>> t.rewards, t.steps_to_end, t.observations[:, :2].tolist()[:3]
        (array([  0.,   0., 100.,   0.,   0., 100.]), array([2, 1, 0, 2, 1, 0]), [[0.0, 0.0], [0.0, 1.0], [0.0, 2.0]])
    """
    rng = np.random.default_rng(seed)
    n = episodes * length
    ep, step = np.divmod(np.arange(n), length)
    obs = np.zeros((n, obs_dim), dtype=np.float32)
    obs[:, 0], obs[:, 1] = ep, step
    next_obs = obs.copy()
    next_obs[:, 1] += 1
    last = step == length - 1
    return Transitions(
        observations=obs,
        actions=rng.uniform(-1, 1, size=(n, act_dim)).astype(np.float32),
        rewards=np.where(last, reward, 0.0),
        next_observations=next_obs,
        terminations=last,
        truncations=np.zeros(n, dtype=bool),
        steps_to_end=(length - 1 - step).astype(np.int64),
        success=np.ones(n, dtype=bool),
        is_demo=np.ones(n, dtype=bool),
    )
