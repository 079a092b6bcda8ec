"""Training throughput of every method against plain SB3 SAC, as ratios measured in one run.

Run: ``.venv/bin/python benchmarks/throughput.py`` (about 15 minutes on 2 idle cores). Each method
is built with :func:`r2wrap.baselines.build` on Meta-World reach-v3 (the ``best`` recipe's env
options) with the shipped demonstrations, at the shared settings ([64, 64] networks, batch 64) and
one torch thread; ``learn(100)`` (SB3's ``learning_starts`` random steps, IBRL's BC pretraining,
not timed) is followed by ``learn(1200)``, timed: every one of those steps trains. The methods take
turns within each round, and the rounds repeat (3 by default), so a change in the machine's speed
hits them alike; each ratio is a method's steps per second over plain SB3 SAC's (``sac``, which
``build`` makes as SB3's own ``SAC``) in the same round, and the table gives the median over the
rounds. ``bconly`` takes no env step: its rate is BC updates per second.

The wall-clock rate is what a run sees; the CPU-time rate (this process's CPU seconds) moves less
when other processes share the cores. Writes ``benchmarks/results/throughput.json`` (with the
commit the r2wrap code came from and the load average before and after) and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

warnings.filterwarnings("ignore")

RESULTS = Path(__file__).parent / "results" / "throughput.json"
TASK = "metaworld/reach-v3"
DEMOS = "r2wrap/metaworld-reach-v3/expert-v0"
METHODS = ("sac", "demo", "fd", "bc", "sail", "r2", "stir2", "bconly", "rlpd", "ibrl")
#: The floors this benchmark checks (ratio of plain SB3 SAC's steps per second).
TARGETS = {"r2": 0.97, "stir2": 0.75, "rlpd": 0.65}
START = time.perf_counter()


def progress(text: str) -> None:
    """One line on stderr, with the time since the start (the table goes to stdout)."""
    print(f"[{time.perf_counter() - START:6.0f} s] {text}", file=sys.stderr, flush=True)


def code_commit() -> dict[str, Any]:
    """The commit of the r2wrap package imported here, and whether its tree had changes."""
    import r2wrap

    root = Path(r2wrap.__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--", "r2wrap"], capture_output=True, text=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "r2wrap_changed": None, "root": str(root)}
    return {"commit": commit, "r2wrap_changed": bool(dirty), "root": str(root)}


class Bench:
    """Builds and times one method on the task (env and demonstrations made once)."""

    def __init__(self, task: str, demos: str, warmup: int, steps: int, seed: int = 0) -> None:
        import r2wrap
        from r2wrap import datasets
        from r2wrap.baselines.registry import recipe_env_options

        self.task, self.warmup, self.steps, self.seed = task, warmup, steps, seed
        self.env_options = recipe_env_options(task)
        env = r2wrap.make_env(task, seed=seed, gamma=0.95, **self.env_options)
        self.demos = datasets.fit_to_env(datasets.to_transitions(datasets.load(demos), bonus=0), env)
        env.close()

    def hyper(self, method: str) -> dict[str, Any]:
        return {"net_arch": [64, 64], "batch_size": 64, "learning_starts": self.warmup}

    def run(self, method: str) -> dict[str, float]:
        import r2wrap
        from r2wrap.baselines import build

        env = r2wrap.make_env(self.task, seed=self.seed, gamma=0.95, **self.env_options)
        demos = None if method == "sac" else self.demos
        model, callbacks = build(method, env, demos=demos, seed=self.seed, hyper=self.hyper(method))
        model.learn(self.warmup, callback=callbacks or None)
        wall, cpu = time.perf_counter(), time.process_time()
        model.learn(self.steps, callback=callbacks or None, reset_num_timesteps=False)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        env.close()
        return {"steps_per_s": self.steps / wall, "steps_per_cpu_s": self.steps / cpu}


def measure(bench: Bench, methods: tuple[str, ...], rounds: int) -> dict[str, Any]:
    """``rounds`` rounds of every method in turn; each round's rates and ratios to ``sac``."""
    per_round: list[dict[str, dict[str, float]]] = []
    for r in range(rounds):
        this: dict[str, dict[str, float]] = {}
        for method in methods:
            this[method] = bench.run(method)
            progress(f"round {r + 1}/{rounds} {method}: {this[method]['steps_per_s']:.1f} steps/s")
        for rates in this.values():
            rates["ratio"] = rates["steps_per_s"] / this["sac"]["steps_per_s"]
            rates["cpu_ratio"] = rates["steps_per_cpu_s"] / this["sac"]["steps_per_cpu_s"]
        per_round.append(this)
    summary = {
        m: {k: statistics.median(r[m][k] for r in per_round) for k in per_round[0][m]} | {"target": TARGETS.get(m)}
        for m in methods
    }
    return {"summary": summary, "rounds": per_round}


def table(summary: dict[str, dict[str, Any]]) -> str:
    lines = [
        "| method | steps/s | × SB3 SAC | steps/CPU-s | × SB3 SAC (CPU) | target |",
        "|---|---|---|---|---|---|",
    ]
    for m, s in summary.items():
        target = f"≥ {s['target']:.2f}×" if s.get("target") else ""
        name = f"{m} (BC updates)" if m == "bconly" else m
        lines.append(
            f"| {name} | {s['steps_per_s']:.1f} | {s['ratio']:.2f}× | {s['steps_per_cpu_s']:.1f} "
            f"| {s['cpu_ratio']:.2f}× | {target} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=list(METHODS), help="which methods (sac is always timed)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1200, help="timed env steps per method and round")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps first (SB3's learning_starts)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--quick", action="store_true", help="a short smoke run (numbers not meaningful)")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(args.threads)
    methods = tuple(dict.fromkeys(["sac", *args.methods]))
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        parser.error(f"unknown methods {unknown}; valid: {', '.join(METHODS)}")
    rounds, steps, warmup = (1, 60, 20) if args.quick else (args.rounds, args.steps, args.warmup)
    load_before = os.getloadavg()
    bench = Bench(TASK, DEMOS, warmup, steps)
    result = measure(bench, methods, rounds)
    progress("done")
    import stable_baselines3

    out = {
        "task": TASK,
        "demos": DEMOS,
        "settings": {"net_arch": [64, 64], "batch_size": 64, "warmup": warmup, "steps": steps, "rounds": rounds},
        "torch_threads": args.threads,
        **code_commit(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S %z"),
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "torch": torch.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },
        **result,
    }
    if not args.quick:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(table(result["summary"]))


if __name__ == "__main__":
    main()
