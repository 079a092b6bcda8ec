"""Measure how long each Meta-World v3 scripted expert needs, to choose the episode limits.

Runs ``r2wrap.tasks.for_task(task)`` (no noise) on ``MetaWorldTask`` without a time limit, up to
Meta-World's own 500 steps, for ``--episodes`` episodes a task from ``--seed``, and prints, per task,
the success rate within 500 steps, the mean and longest successful length, and the limit the rule of
``r2wrap.tasks.names.EPISODE_LIMITS`` gives: 150, or 1.25x the longest success rounded up to 50 when
that is above 120 (at most 500).

    .venv/bin/python datasets/measure_episode_limits.py --episodes 50 --seed 0 > datasets/episode_limits.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings

import numpy as np

from r2wrap.tasks import TASKS, for_task
from r2wrap.tasks.metaworld.env import MetaWorldTask


def limit_rule(longest: int | None) -> int:
    """150 unless the longest expert success is above 120 steps; then 1.25x it, rounded up to 50."""
    if longest is None or longest <= 120:
        return 150
    return min(500, 50 * math.ceil(1.25 * longest / 50))


def measure(task: str, episodes: int, seed: int) -> dict[str, object]:
    env, expert = MetaWorldTask(task), for_task(task, seed=seed)
    lengths = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        for t in range(1, 501):
            obs, _, _, _, info = env.step(expert(obs))
            if info["success"]:
                lengths.append(t)
                break
    arr = np.array(lengths)
    longest = int(arr.max()) if arr.size else None
    return {
        "success_rate": arr.size / episodes,
        "mean_length": round(float(arr.mean()), 1) if arr.size else None,
        "longest": longest,
        "limit": limit_rule(longest),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("tasks", nargs="*", default=list(TASKS))
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="Constant")
    out = {}
    for task in args.tasks:
        out[task] = measure(task, args.episodes, args.seed)
        print(task, out[task], file=sys.stderr, flush=True)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
