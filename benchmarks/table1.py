"""The paper's Table 1 grid at its budgets: one resumable queue of ``r2wrap train`` runs.

Every run is ``r2wrap train TASK --method M --seed S --steps N`` with the task's shipped expert
demos (none for ``sac``), 50 deterministic evaluation episodes every 2500 steps, written to
``runs/table1/<task>/<method>-seed<seed>/``. When a run finishes, its ``curve.csv``,
``summary.json`` and ``config.yaml`` are copied to ``benchmarks/results/table1/<task>/<method>-seed<seed>/``
together with ``source.txt`` (the commit whose code ran it); a run whose copy is there is never run
again, an interrupted run is resumed from its last checkpoint, so the same command continues the
grid after a crash or in the next session. Runs go one after another (one process: one core).

``--source DIR`` runs the code of another checkout (a ``git worktree`` at a fixed commit), so that
work in progress in this tree never reaches a run; the copied ``source.txt`` names that commit.

    python benchmarks/table1.py --tasks reach-v3 --methods bconly,sac,demo --seeds 0,1,2
    python benchmarks/table1.py --list          # what is done and what is queued

The paper's budgets (Table 1 of Bujalance & Moutarde 2023, the largest "iterations to converge" of
each Meta-World row): reach 25k, button-press 25k, drawer-close 15k, sweep-into 50k steps. The RLBench
rows run as the PyBullet tasks (``pybullet-reach-target-v0`` ...) at 15k steps, less than the paper's
70k–300k: see ``PYBULLET_BUDGETS`` for why.
``--env-option num_goals=1 --env-option goal_seed=0 --tag=-fixedgoal`` runs the fixed-goal form;
``--expert-version 1 --tag=-v1`` trains on reach-v3's fingers-aimed demos (``expert-v1``).
``benchmarks/table1_report.py`` writes the table.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "table1"
BUDGETS = {"reach-v3": 25_000, "button-press-v3": 25_000, "drawer-close-v3": 15_000, "sweep-into-v3": 50_000}
#: The paper's RLBench rows, rebuilt in PyBullet (``r2wrap.tasks.pybullet``). The paper's budgets
#: (70k–300k steps to converge) would take 2 cores 15–60 minutes per run and 27–108 hours for the 108
#: runs; the PyBullet tasks are also shorter than RLBench's (the experts succeed in 12–41 of 100
#: steps), so they run at 15k steps, the Meta-World drawer-close budget. Folder names drop the slash.
PYBULLET_BUDGETS = {
    "pybullet-reach-target-v0": 15_000,
    "pybullet-push-button-v0": 15_000,
    "pybullet-flip-switch-v0": 15_000,
    "pybullet-slide-block-v0": 15_000,
}
BUDGETS.update(PYBULLET_BUDGETS)
#: The Table 1 rows, run when ``--tasks`` is not given.
TABLE1_TASKS = tuple(BUDGETS)
#: Issue 12's few-demo tasks (IBRL's and MoDem's Meta-World set), run with ``--set demo_episodes=3
#: --tag=-3demos`` (or 10). Their datasets are built, not shipped: ``bash benchmarks/hard_task_datasets.sh``.
#: 25k steps, not the 100k of those papers: a 100k-step STIR² run took 31 minutes beside a second run
#: (assembly, session 7), so the 120 runs of the few-demo grid (4 tasks x 2 demo counts x 5 methods x
#: 3 seeds) would take about 30 hours on both cores. ``--steps 100000 --tag=...-100k`` runs one longer.
FEW_DEMO_BUDGETS = {"assembly-v3": 25_000, "box-close-v3": 25_000, "coffee-push-v3": 25_000, "stick-pull-v3": 25_000}
BUDGETS.update(FEW_DEMO_BUDGETS)
METHODS = ("bconly", "sac", "demo", "bc", "fd", "sail", "r2", "stir2", "rlpd", "ibrl")
KEPT = ("curve.csv", "summary.json", "config.yaml")


def env_id(task: str) -> str:
    """``reach-v3`` → ``metaworld/reach-v3``; ``pybullet-reach-target-v0`` → ``pybullet/reach-target-v0``."""
    if task.startswith("pybullet-"):
        return "pybullet/" + task.removeprefix("pybullet-")
    return f"metaworld/{task}"


def demos_id(task: str, version: int = 0) -> str:
    """The task's shipped 100-episode expert dataset (``version``: which expert, 0 the suite's own)."""
    from r2wrap.datasets import dataset_id

    return dataset_id(env_id(task), version=version)


def result_dir(task: str, method: str, seed: int, tag: str = "") -> Path:
    """Where the committed copy of one run lives."""
    return RESULTS / task / f"{method}{tag}-seed{seed}"


def finished(folder: Path, steps: int) -> bool:
    """True when ``folder/summary.json`` says the run is complete at ``steps`` or more."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return False
    return bool(summary.get("complete")) and int(summary.get("num_timesteps", 0)) >= steps


def source_commit(source: Path) -> str:
    out = subprocess.run(["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True, text=True, check=True)
    dirty = subprocess.run(
        ["git", "-C", str(source), "status", "--porcelain", "--untracked-files=no", "r2wrap"],
        capture_output=True,
        text=True,
    )
    return out.stdout.strip() + (" (with uncommitted changes in r2wrap/)" if dirty.stdout.strip() else "")


def run_one(task: str, method: str, seed: int, steps: int, args: argparse.Namespace) -> bool:
    tag = args.tag
    run_dir = ROOT / "runs" / "table1" / task / f"{method}{tag}-seed{seed}"
    dest = result_dir(task, method, seed, tag)
    if finished(dest, steps):
        return True
    cmd = [sys.executable, "-m", "r2wrap.cli.main", "train"]
    if (run_dir / "checkpoints").is_dir() and any((run_dir / "checkpoints").iterdir()):
        cmd += ["--resume", str(run_dir), "--steps", str(steps)]
    else:
        if run_dir.exists():
            shutil.rmtree(run_dir)
        cmd += [env_id(task), "--method", method, "--seed", str(seed), "--steps", str(steps)]
        cmd += ["--run-dir", str(run_dir), "--eval-every", "2500", "--eval-episodes", "50"]
        cmd += ["--checkpoint-every", "2500"]
        if method != "sac":
            cmd += ["--demos", demos_id(task, args.expert_version)]
        for s in args.sets:
            cmd += ["--set", s]
        for o in args.env_options:
            cmd += ["--env-option", o]
    cmd.append("--no-progress")
    # `python -m` puts the working directory first on sys.path: run from the source checkout, so that
    # its r2wrap (and its datasets/) is the one imported, never this tree's work in progress.
    env = dict(os.environ, PYTHONPATH=str(args.source.resolve()))
    print(time.strftime("%H:%M:%S"), " ".join(cmd[2:]), flush=True)
    t0 = time.time()
    proc = subprocess.run(cmd, env=env, cwd=args.source)
    if proc.returncode != 0 or not finished(run_dir, steps):
        print(f"FAILED ({proc.returncode}) {task} {method}{tag} seed {seed}", flush=True)
        return False
    dest.mkdir(parents=True, exist_ok=True)
    for name in KEPT:  # paths relative to the repository: the committed copy names no machine's folders
        text = (run_dir / name).read_text().replace(f"{ROOT}/", "").replace(str(args.source.resolve()), ".")
        (dest / name).write_text(text)
    (dest / "source.txt").write_text(
        f"{source_commit(args.source)}\nsets: {args.sets}\nenv options: {args.env_options}\n"
        + (f"demos: {demos_id(task, args.expert_version)}\n" if args.expert_version else "")
    )
    print(f"done {task} {method}{tag} seed {seed} in {time.time() - t0:.0f} s -> {dest.relative_to(ROOT)}", flush=True)
    return True


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", default=",".join(TABLE1_TASKS), help="comma-separated (default: the 8 Table 1 rows)")
    p.add_argument("--methods", default=",".join(METHODS), help="comma-separated, run in this order")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument(
        "--order",
        choices=("task", "seed"),
        default="task",
        help="task: every method and seed of a task before the next; seed: seed 0 of everything first",
    )
    p.add_argument("--source", type=Path, default=ROOT, help="the checkout whose r2wrap runs (default: this one)")
    p.add_argument("--set", dest="sets", action="append", default=[], help="a setting for every run (KEY=VALUE)")
    p.add_argument(
        "--expert-version",
        type=int,
        default=0,
        help="the demos' expert version (1: reach-v3's fingers-aimed expert, r2wrap/metaworld-reach-v3/expert-v1); "
        "give it a --tag",
    )
    p.add_argument("--env-option", dest="env_options", action="append", default=[], help="an env option (KEY=VALUE)")
    p.add_argument("--tag", default="", help="a suffix for the method's folder name when --set changes the recipe")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        help="a budget other than the task's (every task of the call); give it a --tag",
    )
    p.add_argument("--list", action="store_true", help="print done / queued runs and exit")
    args = p.parse_args(argv)
    if args.expert_version and not args.tag:
        p.error("--expert-version needs a --tag: its runs must not land in the shipped demos' folders")
    if args.steps is not None and (args.steps < 1 or not args.tag):
        p.error(
            f"--steps should be >= 1 and come with a --tag (its runs must not land in the budget's folders); "
            f"got {args.steps}"
        )
    tasks = [t for t in args.tasks.split(",") if t]
    methods = [m for m in args.methods.split(",") if m]
    seeds = [int(s) for s in args.seeds.split(",") if s]
    if args.order == "task":
        queue = [(t, m, s) for t in tasks for m in methods for s in seeds]
    else:
        queue = [(t, m, s) for s in seeds for t in tasks for m in methods]
    budget = {t: BUDGETS[t] if args.steps is None else args.steps for t in tasks}
    if args.list:
        for t, m, s in queue:
            state = "done" if finished(result_dir(t, m, s, args.tag), budget[t]) else "queued"
            print(f"{state:7s} {t} {m}{args.tag} seed {s} ({budget[t]} steps)")
        return 0
    failures = 0
    for t, m, s in queue:
        if not run_one(t, m, s, budget[t], args):
            failures += 1
    print(f"grid finished, {failures} failed run(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
