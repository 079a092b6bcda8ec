"""Env steps per second of the PyBullet tasks against Meta-World's reach-v3, in one process.

    .venv/bin/python benchmarks/pybullet_speed.py                 # 5 rounds of 2000 steps per env
    .venv/bin/python benchmarks/pybullet_speed.py --rounds 3 --steps 1000

Every env is ``r2wrap.make_env(task, seed=0)`` (R² form, its time limit), stepped with the same
seeded random actions and reset whenever an episode ends, so a step's cost includes its share of
the resets. A PyBullet step is 10 physics steps of 1/240 s plus one IK solve; a Meta-World step is
MuJoCo's 5 substeps. The envs take turns round by round, so a change in the load hits all of them
alike. The figure is CPU time of this process (``time.process_time``, the fairer one when other
processes share the cores); wall-clock rates are printed beside it. Prints a Markdown table: the
median over rounds of steps/s and the cost of a step relative to Meta-World's.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np

from r2wrap.tasks import PYBULLET, make_env

BASELINE = "metaworld/reach-v3"


def _run(env: object, actions: np.ndarray) -> tuple[float, float]:
    """CPU and wall seconds for ``len(actions)`` steps, resets included."""
    cpu, wall = time.process_time(), time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)  # type: ignore[attr-defined]
        if terminated or truncated:
            env.reset()  # type: ignore[attr-defined]
    return time.process_time() - cpu, time.perf_counter() - wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    tasks = [BASELINE, *PYBULLET.tasks]
    envs = {task: make_env(task, seed=0, gamma=0.99) for task in tasks}
    for env in envs.values():
        env.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, size=(args.steps, 4)).astype(np.float32)
    cpu: dict[str, list[float]] = {t: [] for t in tasks}
    wall: dict[str, list[float]] = {t: [] for t in tasks}
    for _ in range(args.rounds):
        for task, env in envs.items():
            c, w = _run(env, actions)
            cpu[task].append(args.steps / c)
            wall[task].append(args.steps / w)
    base = float(np.median(cpu[BASELINE]))
    print(f"{args.rounds} rounds x {args.steps} random-action steps per env (resets included)\n")
    print("| env | steps/s (CPU) | steps/s (wall) | cost of a step vs Meta-World |")
    print("|---|---|---|---|")
    for task in tasks:
        rate = float(np.median(cpu[task]))
        print(f"| `{task}` | {rate:.0f} | {np.median(wall[task]):.0f} | {base / rate:.2f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
