"""Success rate over training of the comparison learners on one Meta-World task (shipped demos).

    python benchmarks/learning_probe.py --task button-press-v3 --methods bconly,stir2 --steps 10000 \
        --seeds 0,1 --eval-every 2000 --eval-episodes 50

Each (method, seed) runs in this one process, one after another (the machine has 2 shared cores).
Every ``--eval-every`` steps (BC-only: updates) the deterministic policy is evaluated on
``--eval-episodes`` fresh goals of ``make_env(task, seed=seed + 1000)``. ``--hyper key=value`` (repeatable)
overrides :func:`r2wrap.baselines.defaults` for every method that knows the key. The table and a
JSON file (``--out``) hold the success rates per checkpoint.
"""

from __future__ import annotations

import argparse
import ast
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

from r2wrap.baselines import build, defaults
from r2wrap.datasets import dataset_id, load, to_transitions
from r2wrap.tasks import make_env
from r2wrap.training.evaluation import evaluate_success


def evaluate(model: Any, env: Any, episodes: int) -> float:
    """Deterministic success rate (the trainer's own evaluation)."""
    return evaluate_success(lambda obs: model.predict(obs, deterministic=True)[0], env, episodes)["success_rate"]


class Checkpoints(BaseCallback):
    """Evaluate every ``every`` timesteps; keep (timestep, success rate)."""

    def __init__(self, env: Any, every: int, episodes: int) -> None:
        super().__init__()
        self.env, self.every, self.episodes = env, every, episodes
        self.rates: list[tuple[int, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.rates.append((self.num_timesteps, evaluate(self.model, self.env, self.episodes)))
        return True


def run(
    task: str, method: str, seed: int, args: argparse.Namespace, hyper: dict[str, Any], demos: Any
) -> dict[str, Any]:
    env = make_env(task, seed=seed, gamma=0.95)  # the learners' gamma, for the env's R² report
    demos = None if method == "sac" else demos
    own = {k: v for k, v in hyper.items() if k in defaults(method)}
    # the paper's recipe, as the committed probes ran (raw observations: the demos are not extended)
    model, callbacks = build(method, env, demos=demos, seed=seed, hyper=own, recipe="paper")
    probe = Checkpoints(make_env(task, seed=seed + 1000, gamma=0.95), args.eval_every, args.eval_episodes)
    t0 = time.perf_counter()
    model.learn(args.steps, callback=[*callbacks, probe])
    return {"method": method, "seed": seed, "hyper": own, "rates": probe.rates, "seconds": time.perf_counter() - t0}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="button-press-v3")
    p.add_argument("--methods", default="bconly,stir2")
    p.add_argument("--seeds", default="0")
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--eval-every", type=int, default=2000)
    p.add_argument("--eval-episodes", type=int, default=50)
    p.add_argument("--hyper", action="append", default=[], help="key=value (a Python literal)")
    p.add_argument("--out", default="")
    args = p.parse_args()
    th.set_num_threads(1)  # [64, 64] nets: one thread is faster than two on the shared cores
    hyper = {k: ast.literal_eval(v) for k, v in (h.split("=", 1) for h in args.hyper)}
    demos = to_transitions(load(dataset_id(args.task)), bonus=0)  # raw rewards: each method labels its own
    results = []
    for method in args.methods.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            r = run(args.task, method, seed, args, hyper, demos)
            results.append(r)
            rates = " ".join(f"{t}:{v:.2f}" for t, v in r["rates"])
            print(f"{args.task} {method:7s} seed {seed}  {rates}  ({r['seconds']:.0f} s)", flush=True)
            if args.out:  # after every run, so a crash keeps what finished
                Path(args.out).parent.mkdir(parents=True, exist_ok=True)
                Path(args.out).write_text(
                    json.dumps({"task": args.task, "argv": vars(args), "results": results}, indent=1)
                )
    for method in args.methods.split(","):
        final = [r["rates"][-1][1] for r in results if r["method"] == method and r["rates"]]
        print(f"{method:7s} final success (mean over seeds): {np.mean(final):.2f}  {final}")


if __name__ == "__main__":
    main()
