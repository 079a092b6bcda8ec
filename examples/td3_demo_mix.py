"""TD3 with R²'s demo mix: the demonstrations kept apart and drawn as a share of every batch.

python examples/td3_demo_mix.py --task metaworld/button-press-v3 --steps 6000
python examples/td3_demo_mix.py --demo-fraction 0      # the demos written once into the replay ring

``r2wrap train`` builds SAC-based learners only; this wires SB3's ``TD3`` by hand.
``replay_buffer_class=R2DemoMixReplayBuffer`` holds the shipped demonstrations in a store of their
own with their R² labels and relabels the agent's own successes; ``--no-r2`` takes
``DemoMixReplayBuffer`` instead (the same mix, raw rewards). With ``--demo-fraction 0`` the demos go
into the online ring once (``R2ReplayBuffer`` and ``add_demonstrations``). Every ``--eval-every``
steps the deterministic policy plays ``--eval-episodes`` episodes on an env seeded ``seed +
1_000_000`` and a Markdown row is printed.

What to expect (button-press-v3, 6000 steps, 50 episodes at 2k / 4k / 6k; 45–90 s a run on one core
of a 2-core x86 CPU, measured at commit 47f2bbb): with the mix, seed 0 goes .00 / .08 / 1.00 and seed
1 .28 / 1.00 / .00; with the demos once in the ring, .64 / .00 / .60 and .52 / .30 / .04. TD3 learns
the task with the mix, but its deterministic success swings from one evaluation to the next.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

from r2wrap.baselines.rlpd import LayerNormTD3Policy
from r2wrap.datasets import dataset_id, load, to_transitions
from r2wrap.sb3 import R2ReplayBuffer, add_demonstrations
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixReplayBuffer
from r2wrap.tasks import make_env
from r2wrap.training.evaluation import evaluate_success


@dataclass
class Args:
    task: str = "metaworld/button-press-v3"
    """a Meta-World task of r2wrap.tasks, in R² form (its shipped expert dataset is the demos)"""
    steps: int = 6000
    """env steps to train for"""
    seed: int = 0
    """seed of the env's goals and of TD3"""
    demo_fraction: float = 0.5
    """share of every batch drawn from the demonstrations (0: the demos go into the replay ring once)"""
    no_r2: bool = False
    """raw demo rewards and no relabelling (the same demo mix without R²)"""
    layer_norm: bool = False
    """LayerNorm in the critic"""
    gamma: float = 0.95
    """the discount (the bound of the bonus depends on it)"""
    eval_every: int = 2000
    """env steps between evaluations"""
    eval_episodes: int = 50
    """deterministic evaluation episodes each time"""
    threads: int = 1
    """torch threads (small nets train fastest on one)"""


def parse(cls: type[Args]) -> Args:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in fields(cls):
        flag = "--" + f.name.replace("_", "-")
        if isinstance(f.default, bool):
            p.add_argument(flag, action="store_true")
        else:
            p.add_argument(flag, type=type(f.default), default=f.default)
    return cls(**vars(p.parse_args()))


class Evaluate(BaseCallback):
    """Evaluate every ``every`` steps and print a Markdown row (the step, success, ζ, the bonus)."""

    def __init__(self, args: Args) -> None:
        super().__init__()
        self.args, self.rows, self.start = args, [], time.perf_counter()

    def evaluate(self) -> float:
        a = self.args
        env = make_env(a.task, seed=a.seed + 1_000_000, gamma=a.gamma)
        rate = evaluate_success(lambda o: self.model.predict(o, deterministic=True)[0], env, a.eval_episodes)
        schedule = getattr(self.model.replay_buffer, "schedule", None)
        zeta = "" if schedule is None else f"{schedule.success_rate:.2f}"
        bonus = "" if schedule is None else f"{schedule.value:.1f}"
        self.rows.append((self.num_timesteps, float(rate["success_rate"])))
        wall = time.perf_counter() - self.start
        print(f"| {self.num_timesteps} | {rate['success_rate']:.2f} | {zeta} | {bonus} | {wall:.0f} |", flush=True)
        return float(rate["success_rate"])

    def _on_step(self) -> bool:
        if self.num_timesteps % self.args.eval_every == 0:
            self.evaluate()
        return True


def replay_buffer(args: Args, demos: Any) -> tuple[type, dict[str, Any]]:
    """The buffer class and its kwargs: the demo mix (R² or raw), or the plain ring the demos go into once."""
    r2 = {} if args.no_r2 else {"horizon": 5, "gamma": args.gamma}
    if args.demo_fraction > 0:
        cls = DemoMixReplayBuffer if args.no_r2 else R2DemoMixReplayBuffer
        options = {"relabel": not args.no_r2, "gamma": args.gamma}
        return cls, {"demo_fraction": args.demo_fraction, "demos": demos, "demo_options": options, **r2}
    return (DemoMixReplayBuffer, {"demo_fraction": 0.0}) if args.no_r2 else (R2ReplayBuffer, r2)


if __name__ == "__main__":
    args = parse(Args)
    import torch

    torch.set_num_threads(args.threads)
    demos = to_transitions(load(dataset_id(args.task)), bonus=0)  # raw rewards: the buffer labels them
    env = make_env(args.task, seed=args.seed, gamma=args.gamma)
    dim = env.action_space.shape[0]
    buffer_class, buffer_kwargs = replay_buffer(args, demos)
    model = TD3(
        LayerNormTD3Policy if args.layer_norm else "MlpPolicy", env, learning_rate=1e-3, buffer_size=100_000,
        learning_starts=min(1000, args.steps // 2), batch_size=64, tau=0.005, gamma=args.gamma,
        action_noise=NormalActionNoise(np.zeros(dim), 0.1 * np.ones(dim)), policy_kwargs={"net_arch": [64, 64]},
        replay_buffer_class=buffer_class, replay_buffer_kwargs=buffer_kwargs, seed=args.seed,
    )  # fmt: skip
    if args.demo_fraction == 0:
        add_demonstrations(model.replay_buffer, demos, relabel=not args.no_r2, gamma=args.gamma)
    print(f"TD3 on {args.task}, demo_fraction={args.demo_fraction}, {'raw rewards' if args.no_r2 else 'R²'}")
    print("| step | success (deterministic) | ζ (training) | bonus | wall (s) |")
    print("|---|---|---|---|---|")
    evaluator = Evaluate(args)
    model.learn(args.steps, callback=evaluator)
    rate = evaluator.rows[-1][1] if evaluator.rows and evaluator.rows[-1][0] == model.num_timesteps else None
    rate = evaluator.evaluate() if rate is None else rate
    print(f"success rate over {args.eval_episodes} episodes: {rate:.2f} at step {model.num_timesteps}")
