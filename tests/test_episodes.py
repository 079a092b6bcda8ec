"""EpisodeRelabeler: per-env bookkeeping, one schedule for all sub-envs."""

from __future__ import annotations

import numpy as np
import pytest

from r2wrap import EpisodeRelabeler, InvalidParameterError
from tests._reference import relabel_loop


def test_interleaved_envs_are_kept_apart() -> None:
    rl = EpisodeRelabeler(n_envs=2, horizon=2, bonus=10.0, adaptive=False, decay=False)
    # env 0 succeeds at step 3, env 1 is truncated at step 4
    for t in range(4):
        if t < 3:
            rl.push(0, reward=100.0 * (t == 2), terminated=t == 2, truncated=False, success=t == 2, tag=(0, t))
        rl.push(1, reward=0.0, terminated=False, truncated=t == 3, success=False, tag=(1, t))
    eps = {e.env_index: e for e in rl.pop()}
    np.testing.assert_array_equal(eps[0].rewards, [10, 10, 100])
    np.testing.assert_array_equal(eps[0].fields["tag"][:, 0], [0, 0, 0])
    np.testing.assert_array_equal(eps[1].rewards, [0, 0, 0, 0])
    assert eps[1].truncated and not eps[1].success and eps[1].bonus == 0.0
    assert rl.pop() == []


def test_push_batch_matches_reference_and_shares_bonus_within_a_step() -> None:
    rng = np.random.default_rng(0)
    rl = EpisodeRelabeler(n_envs=3, horizon=3, bonus=12.0, window=4, decay=False)
    lengths = [0, 0, 0]
    limits = rng.integers(2, 8, size=3)
    finished = []
    for _ in range(60):
        lengths = [n + 1 for n in lengths]
        success = rng.random(3) < 0.3
        truncated = np.array([n >= lim for n, lim in zip(lengths, limits, strict=True)]) & ~success
        before = rl.schedule.value
        ended = rl.push_batch(
            rewards=100.0 * success, terminated=success, truncated=truncated, success=success, obs=np.arange(3)
        )
        assert all(ep.bonus in (0.0, before) for ep in ended)  # one value for all episodes of this step
        finished += ended
        for ep in ended:
            lengths[ep.env_index] = 0
    assert len(finished) > 10
    for ep in finished:
        assert np.all(ep.fields["obs"] == ep.env_index)
        np.testing.assert_allclose(ep.rewards, relabel_loop(list(ep.raw_rewards), ep.success, 3, ep.bonus))
    assert rl.schedule.episodes == len(finished)


def test_bad_inputs_store_nothing() -> None:
    rl = EpisodeRelabeler(n_envs=2, bonus=1.0)
    with pytest.raises(InvalidParameterError, match=r"`env_index` should be in \[0, 2\). Received 2"):
        rl.push(2, reward=0.0, terminated=False, truncated=False, success=False)
    with pytest.raises(InvalidParameterError, match=r"`reward` should be finite. Received nan"):
        rl.push(0, reward=float("nan"), terminated=False, truncated=False, success=False)
    assert rl.running_length(0) == 0
    with pytest.raises(InvalidParameterError, match=r"`rewards` should have one entry per env \(2\)"):
        rl.push_batch(rewards=[0.0], terminated=[False], truncated=[False], success=[False])
    with pytest.raises(InvalidParameterError, match="should be finite"):
        rl.push_batch(rewards=[0.0, np.inf], terminated=[False] * 2, truncated=[False] * 2, success=[False] * 2)
    assert rl.running_length(0) == rl.running_length(1) == 0
    with pytest.raises(InvalidParameterError, match="`n_envs` should be an integer >= 1. Received 0"):
        EpisodeRelabeler(n_envs=0)
    with pytest.raises(InvalidParameterError, match="either `schedule` or `bonus`"):
        EpisodeRelabeler(schedule=rl.schedule, bonus=2.0)


@pytest.mark.parametrize(
    "kwargs",
    [{"horizon": np.int64(5)}, {"bonus": np.float32(1.0)}, {"success_reward": np.float32(100.0)}],
    ids=["horizon np.int64", "bonus np.float32", "success_reward np.float32"],
)
def test_numpy_scalars_are_accepted(kwargs: dict) -> None:
    EpisodeRelabeler(1, **kwargs)
