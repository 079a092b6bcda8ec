"""Render each PyBullet task's scene into docs/images/pybullet-<task>.png (the start and the solved end).

    .venv/bin/python docs/_scripts/pybullet_images.py           # seed 1, 400x300 per frame

Each image is two frames side by side, rendered by the env (``render_mode="rgb_array"``, PyBullet's
software renderer): the scene after ``reset(seed=1)``, and the last step of the scripted expert's
episode (the success step).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from r2wrap.tasks import PYBULLET, for_task, make_env

OUT = Path(__file__).resolve().parents[1] / "images"


def frames(task: str, seed: int, width: int, height: int) -> tuple[np.ndarray, np.ndarray, int]:
    """The first and the last frame of the expert's episode, and its length."""
    env = make_env(task, render_mode="rgb_array", width=width, height=height, gamma=0.99)
    expert = for_task(task)
    obs, _ = env.reset(seed=seed)
    first = env.render()
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        obs, _, terminated, truncated, _ = env.step(expert(obs))
        steps += 1
    last = env.render()
    env.close()
    return first, last, steps


def main() -> int:
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--width", type=int, default=400)
    parser.add_argument("--height", type=int, default=300)
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    for task in PYBULLET.tasks:
        first, last, steps = frames(task, args.seed, args.width, args.height)
        gap = np.full((args.height, 8, 3), 255, dtype=np.uint8)
        path = OUT / f"pybullet-{task.split('/')[1].removesuffix('-v0')}.png"
        plt.imsave(path, np.concatenate([first, gap, last], axis=1))
        print(f"{path.relative_to(OUT.parent.parent)}: start, and the success at step {steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
