"""Success rate of the scripted Fetch experts over seeded episodes, in R² form.

    .venv/bin/python datasets/robotics_experts.py                 # 100 episodes a task, seeds 0..99
    .venv/bin/python datasets/robotics_experts.py --episodes 20 --tasks robotics/FetchPush-v4
    .venv/bin/python datasets/robotics_experts.py --write         # and rewrite the committed JSON

Each episode is ``make_env(task)`` reset with ``seed=i`` and run with ``r2wrap.tasks.for_task(task)``
(no action noise) until it ends: a success ends it (terminated, reward R), the 50-step limit
truncates it. Prints a Markdown table (success rate with a 95 % Wilson interval, mean length of the
successful episodes, env steps per second); ``--write`` also writes it as JSON to the committed
``datasets/robotics_experts.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from r2wrap.tasks import for_task, make_env
from r2wrap.tasks.robotics import ROBOTICS
from r2wrap.training.envs import import_suite_quietly

OUT = Path(__file__).resolve().parent / "robotics_experts.json"


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The 95 % Wilson score interval of a success rate."""
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def measure(task: str, episodes: int) -> dict[str, object]:
    env = make_env(task, gamma=1.0)
    expert = for_task(task)
    lengths, successes, steps = [], 0, 0
    start = time.perf_counter()
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        t = 0
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert(obs))
            t += 1
        steps += t
        if info["is_success"]:
            successes += 1
            lengths.append(t)
    elapsed = time.perf_counter() - start
    env.close()
    low, high = wilson(successes, episodes)
    return {
        "task": task,
        "episodes": episodes,
        "successes": successes,
        "success_rate": successes / episodes,
        "wilson_95": [round(low, 3), round(high, 3)],
        "mean_length_of_successes": round(float(np.mean(lengths)), 1) if lengths else None,
        "steps_per_s": round(steps / elapsed, 1),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--tasks", nargs="*", default=list(ROBOTICS.tasks))
    parser.add_argument("--write", action="store_true", help=f"also write the table to {OUT} (a tracked file)")
    args = parser.parse_args()
    warnings.filterwarnings("ignore", message="Constant")
    import_suite_quietly(ROBOTICS.tasks[0])
    rows = [measure(task, args.episodes) for task in args.tasks]
    print("| task | success (seeds 0..N-1) | 95 % Wilson | mean length of successes | env steps/s |")
    print("|---|---|---|---|---|")
    for r in rows:
        low, high = r["wilson_95"]  # type: ignore[misc]
        print(
            f"| `{r['task']}` | {r['success_rate']:.2f} ({r['successes']}/{r['episodes']}) | {low:.2f}–{high:.2f} "
            f"| {r['mean_length_of_successes']} | {r['steps_per_s']:.0f} |"
        )
    if args.write:
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(rows, indent=2) + "\n")
        print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
