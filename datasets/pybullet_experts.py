"""Success rate and episode lengths of the PyBullet scripted experts over seeded episodes.

    .venv/bin/python datasets/pybullet_experts.py                  # 100 episodes of each task, seeds 0..99
    .venv/bin/python datasets/pybullet_experts.py --episodes 20 pybullet/flip-switch-v0

Each episode is ``make_env(task)`` (R² form, the task's time limit) reset with seed ``i`` and run
with ``r2wrap.tasks.for_task(task)`` (no noise) until it ends. Prints one line per task: successes,
the rate, the mean/longest successful length and the time limit, and the seeds that failed.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from r2wrap.tasks import PYBULLET, episode_limit, for_task, make_env


def run(task: str, episodes: int, noise: float) -> tuple[int, list[int], list[int]]:
    """Successes, the successful lengths and the failed seeds of ``episodes`` seeded episodes."""
    env, expert = make_env(task, gamma=0.95), for_task(task, noise=noise, seed=0)  # gamma: r2wrap train's
    lengths, failed = [], []
    for seed in range(episodes):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        steps = 0
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert(obs))
            steps += 1
        if info["is_success"]:
            lengths.append(steps)
        else:
            failed.append(seed)
    env.close()
    return len(lengths), lengths, failed


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="*", default=list(PYBULLET.tasks))
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--noise", type=float, default=0.0)
    args = parser.parse_args()
    head = f"success ({args.episodes} seeds, noise {args.noise:g})"
    print(f"| task | {head} | mean length | longest | limit | failed seeds |")
    print("|---|---|---|---|---|---|")
    for task in args.tasks:
        wins, lengths, failed = run(task, args.episodes, args.noise)
        mean = f"{np.mean(lengths):.1f}" if lengths else "-"
        longest = max(lengths) if lengths else "-"
        print(
            f"| `{task}` | {wins}/{args.episodes} = {wins / args.episodes:.2f} | {mean} | {longest} "
            f"| {episode_limit(task)} | {failed[:10]}{' ...' if len(failed) > 10 else ''} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
