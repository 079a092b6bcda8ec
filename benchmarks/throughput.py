"""Training throughput of every method against plain SB3 SAC, as ratios measured in one run.

Run: ``.venv/bin/python benchmarks/throughput.py`` (about 15 minutes on 2 idle cores). Each method
is built with :func:`r2wrap.baselines.build` on Meta-World reach-v3 (the ``best`` recipe's env
options) with the shipped demonstrations, at the shared settings ([64, 64] networks, batch 64) and
one torch thread; ``learn(100)`` (SB3's ``learning_starts`` random steps, IBRL's BC pretraining,
not timed) is followed by 1200 timed steps, every one of which trains. In each round (3 by
default, fresh models each) the methods take turns in slices of 100 steps, so a change in the
machine's speed reaches them alike; each ratio is a method's steps per second over plain SB3
SAC's (``sac``, which ``build`` makes as SB3's own ``SAC``) in the same round, and the table gives
the median over the rounds (and, steadier on a shared machine, the median ratio over all slices).
``bconly`` takes no env step: its rate is BC updates per second.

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
    """Builds every method on the task (env and demonstrations loaded once) and times their training."""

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

    def build(self, method: str) -> tuple[Any, list[Any]]:
        """``method`` built and through its untimed warm-up (``learn(warmup)``)."""
        import r2wrap
        from r2wrap.baselines import build

        env = r2wrap.make_env(self.task, seed=self.seed, gamma=0.95, **self.env_options)
        demos = None if method == "sac" else self.demos
        model, callbacks = build(method, env, demos=demos, seed=self.seed, hyper=self.hyper(method))
        model.learn(self.warmup, callback=callbacks or None)
        return model, callbacks

    @staticmethod
    def time_steps(model: Any, callbacks: list[Any], steps: int) -> tuple[float, float]:
        """Wall and CPU seconds of ``learn(steps)`` going on from where the model is."""
        wall, cpu = time.perf_counter(), time.process_time()
        model.learn(steps, callback=callbacks or None, reset_num_timesteps=False)
        return time.perf_counter() - wall, time.process_time() - cpu


def measure(bench: Bench, methods: tuple[str, ...], rounds: int, slices: int) -> dict[str, Any]:
    """``rounds`` rounds in which every method makes ``bench.steps`` steps, in ``slices`` interleaved slices.

    Within a round the methods take turns slice by slice (``sac`` 100 steps, ``demo`` 100 steps, ...,
    then the next slice, each starting one method further on), so each method's steps are spread
    over the whole round and a change of the machine's speed during the round reaches every method
    alike. Each round gets fresh models. A round's ratio is its total time's; ``slice_ratio`` is the
    median over every slice of every round (slice time of ``sac`` over the method's), which a burst
    of other work on the machine moves less.
    """
    per_round: list[dict[str, Any]] = []
    sizes = [bench.steps // slices + (i < bench.steps % slices) for i in range(slices)]
    slice_ratios: dict[str, list[float]] = {m: [] for m in methods}
    for r in range(rounds):
        models = {m: bench.build(m) for m in methods}
        spent = {m: [0.0, 0.0] for m in methods}
        load = os.getloadavg()[0]
        for i, size in enumerate(sizes):
            order = methods[i % len(methods) :] + methods[: i % len(methods)]
            wall_of: dict[str, float] = {}
            for m in order:
                model, callbacks = models[m]
                wall, cpu = bench.time_steps(model, callbacks, size)
                spent[m][0] += wall
                spent[m][1] += cpu
                wall_of[m] = wall
            for m in methods:
                slice_ratios[m].append(wall_of["sac"] / wall_of[m])
        this: dict[str, Any] = {
            m: {"steps_per_s": bench.steps / wall, "steps_per_cpu_s": bench.steps / cpu}
            for m, (wall, cpu) in spent.items()
        }
        for m in methods:
            this[m]["ratio"] = this[m]["steps_per_s"] / this["sac"]["steps_per_s"]
            this[m]["cpu_ratio"] = this[m]["steps_per_cpu_s"] / this["sac"]["steps_per_cpu_s"]
        this["load_average_1min"] = {"start": load, "end": os.getloadavg()[0]}
        per_round.append(this)
        progress(
            f"round {r + 1}/{rounds}: "
            + ", ".join(f"{m} {this[m]['ratio']:.2f}x" for m in methods if m != "sac")
            + f" (load {load:.1f})"
        )
        for model, _ in models.values():
            model.env.close()
    summary = {
        m: {k: statistics.median(r[m][k] for r in per_round) for k in per_round[0][m]}
        | {"slice_ratio": statistics.median(slice_ratios[m]), "target": TARGETS.get(m)}
        for m in methods
    }
    return {"summary": summary, "rounds": per_round, "slice_ratios": slice_ratios}


def table(summary: dict[str, dict[str, Any]]) -> str:
    lines = [
        "| method | steps/s | × SB3 SAC | × SB3 SAC (slices) | steps/CPU-s | × SB3 SAC (CPU) | target |",
        "|---|---|---|---|---|---|---|",
    ]
    for m, s in summary.items():
        target = f"≥ {s['target']:.2f}×" if s.get("target") else ""
        name = f"{m} (BC updates)" if m == "bconly" else m
        lines.append(
            f"| {name} | {s['steps_per_s']:.1f} | {s['ratio']:.2f}× | {s['slice_ratio']:.2f}× "
            f"| {s['steps_per_cpu_s']:.1f} | {s['cpu_ratio']:.2f}× | {target} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", nargs="+", default=list(METHODS), help="which methods (sac is always timed)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1200, help="timed env steps per method and round")
    parser.add_argument("--warmup", type=int, default=100, help="untimed steps first (SB3's learning_starts)")
    parser.add_argument("--slices", type=int, default=12, help="the timed steps come in this many interleaved slices")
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
    code = code_commit()  # before the run: the tree may move on while it runs
    bench = Bench(TASK, DEMOS, warmup, steps)
    result = measure(bench, methods, rounds, 2 if args.quick else args.slices)
    progress("done")
    import stable_baselines3

    out = {
        "task": TASK,
        "demos": DEMOS,
        "settings": {
            "net_arch": [64, 64],
            "batch_size": 64,
            "warmup": warmup,
            "steps": steps,
            "rounds": rounds,
            "slices": args.slices,
        },
        "torch_threads": args.threads,
        **code,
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
