"""Evaluation: success counting, the eval schedule, and that evaluating never changes training."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from r2wrap.errors import InvalidParameterError
from r2wrap.testing.envs import TaggedEnv
from r2wrap.training import TrainConfig, train
from r2wrap.training.evaluation import evaluate_success, wilson_interval
from r2wrap.wrapper import RewardRelabelWrapper

TINY = {"learning_starts": 30, "net_arch": [8], "batch_size": 8, "buffer_size": 400}
TASK = "r2wrap.testing.envs:TaggedEnv"


def test_success_anywhere_in_the_episode_counts() -> None:
    # success that does not persist (sweep-into) still counts, and a truncation never does
    env = TaggedEnv(success_at=[2, None, 4], max_episode_steps=5)
    r = evaluate_success(lambda obs: np.zeros(1), env, 3)
    assert (r["successes"], r["episodes"], r["mean_length"]) == (2, 3, 5.0)
    env = RewardRelabelWrapper(TaggedEnv(success_at=[2, None]), gamma=0.95)
    r = evaluate_success(lambda obs: np.zeros(1), env, 2)
    assert r["success_rate"] == 0.5 and r["mean_return"] == 50.0 and r["mean_length"] == 6.0


def test_an_env_without_time_limit_is_reported() -> None:
    with pytest.raises(InvalidParameterError, match="give the env a time limit"):
        evaluate_success(
            lambda obs: np.zeros(1), TaggedEnv(success_at=None, max_episode_steps=10**9), 1, max_episode_steps=50
        )


def test_wilson_interval_contains_the_rate() -> None:
    for k, n in [(0, 50), (25, 50), (50, 50), (1, 3)]:
        lo, hi = wilson_interval(k, n)
        assert 0 <= lo <= k / n <= hi <= 1


def _final_buffer(run: Path) -> object:
    ckpt = run / "checkpoints" / (run / "checkpoints" / "LATEST").read_text().strip()
    with open(ckpt / "replay_buffer.pkl", "rb") as f:
        return pickle.load(f)


def test_evaluating_more_often_changes_nothing_in_training(tmp_path: Path) -> None:
    results = []
    for every in (40, 7):
        cfg = TrainConfig(
            TASK,
            method="sac",
            steps=90,
            eval_every=every,
            eval_episodes=2,
            checkpoint_every=0,
            run_dir=str(tmp_path / f"every{every}"),
            hyper=TINY,
            env_options={"success_at": [3, None]},
            progress=False,
        )
        results.append(train(cfg))
    a, b = results
    assert [r["step"] for r in a.history] == [0, 40, 80, 90]
    assert [r["step"] for r in b.history][:3] == [0, 7, 14] and b.history[-1]["step"] == 90
    buf_a, buf_b = _final_buffer(a.run.path), _final_buffer(b.run.path)
    for name in ("observations", "actions", "rewards"):
        np.testing.assert_array_equal(getattr(buf_a, name), getattr(buf_b, name), err_msg=name)
