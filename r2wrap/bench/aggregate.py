"""Aggregate scores across tasks with rliable: IQM, optimality gap, P(improvement), profiles.

Scores are final success rates, already in [0, 1], so no normalisation is needed: 1 is solving
every evaluation episode. Every interval is rliable's stratified bootstrap (runs resampled within
each task), 95 % percentile intervals.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import numpy as np

from r2wrap.bench._rliable import load
from r2wrap.errors import InvalidParameterError

__all__ = ["REPS", "aggregates", "curve_band", "improvement_probabilities", "performance_profiles"]

#: Bootstrap resamples (rliable's examples use 50000; 2000 keep the report quick and the CI's
#: third decimal stable).
REPS = 2000


@contextmanager
def _seeded(seed: int) -> Iterator[np.random.RandomState]:
    """A legacy ``RandomState`` for arch, with numpy's global generator seeded alike for the call.

    Note:
        rliable 1.2.0's ``StratifiedBootstrap.update_indices`` (and its independent-samples and
        task-bootstrap variants) draws the resampled runs with the global ``np.random.choice``, not
        with the ``random_state`` it is given: without this a band depended on whatever had drawn
        from the global generator before, and a report's PNGs differed between processes. The
        caller's global state is put back afterwards.
    """
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        yield np.random.RandomState(seed)
    finally:
        np.random.set_state(saved)


def aggregates(scores: Mapping[str, np.ndarray], *, reps: int = REPS, seed: int = 0) -> dict[str, dict[str, float]]:
    """IQM and optimality gap (γ = 1) of each group's (runs × tasks) score matrix, with 95 % CIs.

    Example:
        >>> s = {"a": np.array([[0.0, 0.2], [0.4, 0.6], [0.8, 1.0], [1.0, 1.0]])}
        >>> r = aggregates(s, reps=200)["a"]
        >>> round(r["iqm"], 4), round(r["optimality_gap"], 4)
        (0.7, 0.375)

    Raises:
        InvalidParameterError: a score matrix that is not 2-D and non-empty.
    """
    rly, metrics, _ = load()
    _check(scores)

    def both(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_optimality_gap(x, 1.0)])

    with _seeded(seed) as rng:
        point, ci = rly.get_interval_estimates(dict(scores), both, reps=reps, random_state=rng)
    return {
        g: {
            "iqm": float(point[g][0]),
            "iqm_low": float(ci[g][0, 0]),
            "iqm_high": float(ci[g][1, 0]),
            "optimality_gap": float(point[g][1]),
            "optimality_gap_low": float(ci[g][0, 1]),
            "optimality_gap_high": float(ci[g][1, 1]),
        }
        for g in scores
    }


def improvement_probabilities(
    scores: Mapping[str, np.ndarray], baseline: str, *, reps: int = REPS, seed: int = 0
) -> dict[str, tuple[float, float, float]]:
    """P(X > ``baseline``) for every other group X, averaged over tasks, with its 95 % CI.

    Note:
        rliable's ``probability_of_improvement``: per task the Mann–Whitney U statistic of X's runs
        against the baseline's (ties count one half), averaged over the tasks.

    Raises:
        InvalidParameterError: ``baseline`` is not one of the groups.
    """
    rly, metrics, _ = load()
    _check(scores)
    if baseline not in scores:
        raise InvalidParameterError(f"`--baseline` should be one of {sorted(scores)}. Received {baseline!r}")
    pairs = {g: (scores[g], scores[baseline]) for g in scores if g != baseline}
    if not pairs:
        return {}
    with _seeded(seed) as rng:
        point, ci = rly.get_interval_estimates(pairs, metrics.probability_of_improvement, reps=reps, random_state=rng)
    return {g: (float(np.ravel(point[g])[0]), float(np.ravel(ci[g])[0]), float(np.ravel(ci[g])[1])) for g in pairs}


def performance_profiles(
    scores: Mapping[str, np.ndarray], taus: np.ndarray | None = None, *, reps: int = REPS, seed: int = 0
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """rliable's score-distribution profiles: the fraction of runs scoring above each τ, with CIs."""
    rly, _, _ = load()
    _check(scores)
    t = np.linspace(0.0, 1.0, 21) if taus is None else np.asarray(taus, dtype=float)
    with _seeded(seed):  # rliable's profile bootstrap takes no random state at all
        profiles, cis = rly.create_performance_profile(dict(scores), t, reps=reps)
    return t, profiles, cis


def curve_band(rates: np.ndarray, *, reps: int = REPS, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mean over seeds of a (seeds × evaluations) curve and its bootstrap 95 % band across seeds.

    Note:
        rliable's interval estimate of the mean at each evaluation, seeds resampled (one task: the
        stratified bootstrap is the plain one).

    Example:
        >>> mean, low, high = curve_band(np.array([[0.0, 1.0], [0.0, 0.0]]), reps=200)
        >>> mean.tolist(), low.tolist()[0], high.tolist()[1]
        ([0.0, 0.5], 0.0, 1.0)
    """
    rly, _, _ = load()
    x = np.asarray(rates, dtype=float)
    if x.ndim != 2 or x.size == 0:
        raise InvalidParameterError(f"`rates` should be a non-empty (seeds × evaluations) array. Received {x.shape}")
    cube = {"c": x[:, None, :]}  # runs × tasks (1) × evaluations

    def mean_per_eval(s: np.ndarray) -> np.ndarray:
        return np.mean(s[:, 0, :], axis=0)

    with _seeded(seed) as rng:
        point, ci = rly.get_interval_estimates(cube, mean_per_eval, reps=reps, random_state=rng)
    return point["c"], ci["c"][0], ci["c"][1]


def _check(scores: Mapping[str, Any]) -> None:
    for g, s in scores.items():
        a = np.asarray(s)
        if a.ndim != 2 or a.size == 0:
            raise InvalidParameterError(
                f"the scores of {g!r} should be a non-empty (runs × tasks) array. Received {a.shape}"
            )
