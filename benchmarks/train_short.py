"""Wall time and final success rate of short ``r2wrap train`` runs, one after another.

    .venv/bin/python benchmarks/train_short.py                       # r2 and sac, button-press-v3, 4000 steps
    .venv/bin/python benchmarks/train_short.py --methods r2 --steps 15000 --recipe best   # the README's run

Each run is a separate ``r2wrap train`` process (so the figure includes start-up and dataset
loading), with ``--recipe paper`` (the authors' settings; ``--recipe best`` is r2wrap train's
default), 50 eval episodes every 2500 steps and at the end.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="metaworld/button-press-v3")
    parser.add_argument("--methods", default="r2,sac")
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--recipe", choices=("paper", "best"), default="paper", help="r2wrap train --recipe")
    parser.add_argument("--out", default=None, help="where the run folders go (default: a temporary folder)")
    args = parser.parse_args()
    out = Path(args.out or tempfile.mkdtemp(prefix="r2wrap-short-"))
    name = args.task.removeprefix("metaworld/")
    print("| method | task | steps | seed | final success (50 eps) | mean of evals | wall time (s) |")
    print("|---|---|---|---|---|---|---|")
    for method in args.methods.split(","):
        run = out / f"{method}-seed{args.seed}"
        cmd = [
            sys.executable,
            "-m",
            "r2wrap.cli.main",
            "train",
            args.task,
            "--method",
            method,
            "--steps",
            str(args.steps),
            "--seed",
            str(args.seed),
            "--run-dir",
            str(run),
            "--recipe",
            args.recipe,
            "--no-progress",
        ]
        if method != "sac":
            cmd += ["--demos", f"r2wrap/metaworld-{name}/expert-v0"]
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - start
        s = json.loads((run / "summary.json").read_text())
        rates = [float(line.split(",")[1]) for line in (run / "curve.csv").read_text().splitlines()[1:]]
        print(
            f"| {method} | {args.task} | {args.steps} | {args.seed} | {s['final_success_rate']:.2f} "
            f"| {sum(rates) / len(rates):.2f} ({', '.join(f'{r:.2f}' for r in rates)}) | {wall:.0f} |",
            flush=True,
        )
    print(f"run folders: {out}")


if __name__ == "__main__":
    main()
