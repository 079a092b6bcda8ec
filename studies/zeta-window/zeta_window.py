"""The R² bonus over the first episodes of drawer-close, ζ over a partly filled window.

    .venv/bin/python studies/zeta-window/zeta_window.py                     # 100 random-policy episodes, seeds 0-7
    .venv/bin/python studies/zeta-window/zeta_window.py --episodes 200 --seeds 0,1

A uniformly random policy plays ``metaworld/drawer-close-v3`` in R² form (150-step limit, the
episode ends on success); random exploration closes the drawer now and then from early on. The
outcomes go into two schedules with the authors' settings (b = max_bonus(100, 5, 0.95) = 17.1,
window 100, adaptive, decay): **before**, ζ divided by the number of episodes seen so far (one early
success gives ζ = 1 and a bonus of 0, which ``R2ReplayBuffer`` would write over every stored bonus,
the demonstrations' included); **after**, :class:`r2wrap.BonusSchedule` as it
is now (ζ is "the fraction of successful episodes over the last 100 episodes", the paper's section
2.1, so episodes not played yet count as failures). One row a seed: the
bonus right after the first success, the mean over the episodes and the lowest. About 5 s of CPU a
seed (100 episodes).
"""

from __future__ import annotations

import argparse
import time
from collections import deque

import numpy as np

import r2wrap

#: The authors' discount: the schedules' b is eq. (1)'s bound at it, and the env's R² report uses it too.
GAMMA = 0.95


class SeenSoFar:
    """The schedule's bonus with ζ over the episodes recorded so far (the old rule; no decay)."""

    def __init__(self, bonus: float, window: int) -> None:
        self.bonus, self.recent = bonus, deque(maxlen=window)

    @property
    def value(self) -> float:
        zeta = sum(self.recent) / len(self.recent) if self.recent else 0.0
        return self.bonus * (1.0 - zeta)

    def record(self, success: bool) -> None:
        self.recent.append(bool(success))


def random_outcomes(episodes: int, seed: int) -> list[bool]:
    """Success of each of ``episodes`` random-policy episodes of drawer-close."""
    env = r2wrap.make_env("metaworld/drawer-close-v3", seed=seed, gamma=GAMMA)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    out: list[bool] = []
    while len(out) < episodes:
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            out.append(bool(info["r2"]["success"]))
            env.reset()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seeds", default="0,1,2,3,4,5,6,7")
    args = parser.parse_args()
    start = time.perf_counter()
    b = r2wrap.max_bonus(100.0, 5, GAMMA)
    print(f"drawer-close-v3, random policy, {args.episodes} episodes a seed; b = {b:.2f}, window 100")
    print(
        "| seed | successes | first success (episode) | bonus after it: before / after "
        f"| mean bonus, episodes 1-{args.episodes}: before / after | lowest bonus: before / after |"
    )
    print("|---|---|---|---|---|---|")
    for seed in (int(x) for x in args.seeds.split(",")):
        outcomes = random_outcomes(args.episodes, seed)
        before, after = SeenSoFar(b, 100), r2wrap.BonusSchedule(b, window=100)
        values_before, values_after = [], []
        for success in outcomes:  # the value in force when each episode ends, then its outcome is recorded
            values_before.append(before.value)
            values_after.append(after.value)
            before.record(success)
            after.record(success)
        vb, va = np.array([*values_before, before.value]), np.array([*values_after, after.value])
        first = int(np.argmax(outcomes)) if any(outcomes) else None
        right_after = "-" if first is None else f"{vb[first + 1]:.2f} / {va[first + 1]:.2f}"
        print(
            f"| {seed} | {sum(outcomes)} | {'-' if first is None else first + 1} | {right_after} "
            f"| {vb[:-1].mean():.2f} / {va[:-1].mean():.2f} | {vb.min():.2f} / {va.min():.2f} |"
        )
    print(f"({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
