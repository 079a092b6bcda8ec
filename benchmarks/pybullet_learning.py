"""A short learning check on a PyBullet task: SAC without demos against SAC-R² with the shipped demos.

    .venv/bin/python benchmarks/pybullet_learning.py --method sac      # reach-target, 4000 steps, seed 0
    .venv/bin/python benchmarks/pybullet_learning.py --method r2
    .venv/bin/python benchmarks/pybullet_learning.py --method stir2 --steps 6000 --seed 1

One run per call: ``r2wrap.baselines.build(method, make_env(task, seed=s, gamma=0.95), demos=...,
seed=s, recipe="paper")`` (the paper's recipe unless ``--recipe best``: [64, 64] nets, lr 1e-3,
batch 64, γ 0.95, 1000 steps before learning; one torch thread) trained for ``--steps`` env steps,
then its deterministic policy evaluated on
``--episodes`` fresh placements (env seed s + 1000). ``sac`` gets no demos; the others get the
task's shipped 100-episode dataset. Prints one Markdown table row.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from typing import Any

import torch

from r2wrap.baselines import build
from r2wrap.datasets import dataset_id, load, to_transitions
from r2wrap.tasks import make_env


def evaluate(model: Any, task: str, seed: int, episodes: int) -> float:
    """Success rate of the deterministic policy over ``episodes`` seeded episodes."""
    env = make_env(task, seed=seed, gamma=0.95)
    wins = 0
    for _ in range(episodes):
        obs, _ = env.reset()
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done = terminated or truncated
        wins += bool(info["is_success"])
    return wins / episodes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="pybullet/reach-target-v0")
    parser.add_argument("--method", default="r2")
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument(
        "--recipe",
        choices=("paper", "best"),
        default="paper",
        help="whose defaults (r2wrap.baselines.defaults): paper, as the README's figures ran, or best",
    )
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    torch.set_num_threads(1)
    start = time.perf_counter()
    demos = None if args.method == "sac" else to_transitions(load(dataset_id(args.task)))
    env = make_env(args.task, seed=args.seed, gamma=0.95)
    model, callbacks = build(args.method, env, demos=demos, seed=args.seed, recipe=args.recipe)
    model.learn(args.steps, callback=callbacks)
    rate = evaluate(model, args.task, args.seed + 1000, args.episodes)
    wall = time.perf_counter() - start
    cells = [f"`{args.method}`", f"`{args.task}`", str(args.steps), str(args.seed)]
    print("| " + " | ".join([*cells, f"{rate:.2f} ({args.episodes} episodes)", f"{wall:.0f} s"]) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
