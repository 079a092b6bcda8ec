"""TD3 with the demo mix (and R² labels) on a Meta-World task: does a non-SAC learner use the buffer?

    .venv/bin/python examples/td3_demo_mix.py                                  # button-press-v3, 6000 steps
    .venv/bin/python examples/td3_demo_mix.py --demo-fraction 0 --steps 6000   # the same, demos in the ring

``r2wrap train`` builds SAC-based learners only, so this script wires SB3's ``TD3`` by hand:
``replay_buffer_class=R2DemoMixReplayBuffer`` (``--no-r2``: ``DemoMixReplayBuffer``, raw rewards)
with the shipped scripted demonstrations, the project's shared settings ([64, 64], γ 0.95, lr 1e-3,
batch 64, 1000 steps before learning, τ 0.005) and Gaussian exploration noise σ = 0.1. With
``--demo-fraction 0`` the demos go into the online ring once (``R2ReplayBuffer``), as ``r2`` did
before the demo mix. Every ``--eval-every`` steps it runs ``--eval-episodes`` deterministic episodes
on an env seeded ``seed + 1_000_000`` and prints one Markdown row per evaluation.

Measured 2026-12-15 on the shared 2 cores (6000 steps, 50 episodes at 2k / 4k / 6k; 45–90 s a run):

| variant | seed 0 | seed 1 |
|---|---|---|
| ``--demo-fraction 0.5`` (R², the default here) | .00 / .08 / 1.00 | .28 / 1.00 / .00 |
| ``--demo-fraction 0`` (demos once in the ring) | .64 / .00 / .60 | .52 / .30 / .04 |
| ``--layer-norm`` (demo mix + LayerNorm critic) | .52 / .00 / .00 | .50 / .56 / .74 |

TD3 learns the task with the demo mix (1.00 at some checkpoint on both seeds, training ζ .20 and
.29 at 6k against .17 and .05 without the mix), but the deterministic success swings from one
checkpoint to the next; two seeds do not separate the variants.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import NormalActionNoise

from r2wrap.baselines.rlpd import LayerNormTD3Policy
from r2wrap.datasets import load, to_transitions
from r2wrap.sb3 import R2ReplayBuffer, add_demonstrations
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixReplayBuffer
from r2wrap.tasks import make_env
from r2wrap.training.evaluation import evaluate_success

warnings.filterwarnings("ignore")


class _Evaluate(BaseCallback):
    """Evaluate every ``every`` steps (and at the end) and print a row."""

    def __init__(self, task: str, seed: int, every: int, episodes: int) -> None:
        super().__init__()
        self.task, self.seed, self.every, self.episodes = task, seed, every, episodes
        self.rows: list[tuple[int, float]] = []
        self.start = time.perf_counter()

    def evaluate(self) -> None:
        env = make_env(self.task, seed=self.seed + 1_000_000, gamma=0.95)
        r = evaluate_success(lambda obs: self.model.predict(obs, deterministic=True)[0], env, self.episodes)
        buf = self.model.replay_buffer
        schedule = getattr(buf, "schedule", None)
        zeta = "" if schedule is None else f"{schedule.success_rate:.2f}"
        bonus = "" if schedule is None else f"{schedule.value:.1f}"
        self.rows.append((self.num_timesteps, float(r["success_rate"])))
        wall = time.perf_counter() - self.start
        print(f"| {self.num_timesteps} | {r['success_rate']:.2f} | {zeta} | {bonus} | {wall:.0f} |", flush=True)

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.evaluate()
        return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="metaworld/button-press-v3")
    parser.add_argument("--steps", type=int, default=6000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--demo-fraction", type=float, default=0.5)
    parser.add_argument("--no-r2", action="store_true", help="raw demo rewards, no R² bonus")
    parser.add_argument("--layer-norm", action="store_true", help="LayerNorm in the critic")
    parser.add_argument("--eval-every", type=int, default=2000)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    name = args.task.removeprefix("metaworld/")
    demos = to_transitions(load(f"r2wrap/metaworld-{name}/expert-v0"), bonus=0)
    env = make_env(args.task, seed=args.seed, gamma=0.95)
    r2 = {} if args.no_r2 else {"horizon": 5, "gamma": 0.95}
    if args.demo_fraction > 0:
        cls = DemoMixReplayBuffer if args.no_r2 else R2DemoMixReplayBuffer
        opts = {"relabel": not args.no_r2, "gamma": 0.95}
        rb = {"demo_fraction": args.demo_fraction, "demos": demos, "demo_options": opts, **r2}
    else:
        cls, rb = (DemoMixReplayBuffer, {"demo_fraction": 0.0}) if args.no_r2 else (R2ReplayBuffer, r2)
    act_dim = env.action_space.shape[0]
    model = TD3(
        LayerNormTD3Policy if args.layer_norm else "MlpPolicy",
        env,
        learning_rate=1e-3,
        buffer_size=100_000,
        learning_starts=1000,
        batch_size=64,
        tau=0.005,
        gamma=0.95,
        action_noise=NormalActionNoise(np.zeros(act_dim), 0.1 * np.ones(act_dim)),
        policy_kwargs={"net_arch": [64, 64]},
        replay_buffer_class=cls,
        replay_buffer_kwargs=rb,
        seed=args.seed,
    )
    if args.demo_fraction == 0:
        add_demonstrations(model.replay_buffer, demos, relabel=not args.no_r2, gamma=0.95)
    label = f"TD3, demo_fraction={args.demo_fraction}, {'raw rewards' if args.no_r2 else 'R²'}"
    label += ", LayerNorm critic" if args.layer_norm else ""
    print(f"{label} on {args.task}, seed {args.seed}, {len(demos)} demo transitions")
    print("| step | success (deterministic) | ζ (training) | bonus | wall (s) |")
    print("|---|---|---|---|---|")
    evaluator = _Evaluate(args.task, args.seed, args.eval_every, args.eval_episodes)
    model.learn(args.steps, callback=evaluator)
    if not evaluator.rows or evaluator.rows[-1][0] != model.num_timesteps:
        evaluator.evaluate()
    print(f"final success rate: {evaluator.rows[-1][1]:.2f} at step {model.num_timesteps}")


if __name__ == "__main__":
    main()
