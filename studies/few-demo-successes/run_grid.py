"""Run benchmarks/few_demo_successes.yaml one run at a time, in a fixed order, committing each finished run.

The order: each row in the grid file's order; within a row seed 0 on the four tasks, then seed 1, then 2.
Each run is ``r2wrap bench run`` of a one-run copy of the grid (same row, task folder and seed, so the
same run folder: an interrupted run resumes from its last checkpoint, a finished one is skipped), merged
into the tidy ``results.csv`` here and committed. Rerun the same command to resume::

    MINARI_DATASETS_PATH=<where hard_task_datasets.sh wrote> \\
        .venv/bin/python studies/few-demo-successes/run_grid.py --out runs/few-demo-successes
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
GRID = ROOT / "benchmarks" / "few_demo_successes.yaml"
CSV = HERE / "results.csv"


def one_run_grids(grid: dict) -> list[tuple[str, str, int, dict]]:
    """(row, task, seed, grid of that run alone), in the order the study runs them."""
    out = []
    for row, entry in grid["methods"].items():
        for seed in entry.get("seeds", grid["seeds"]):
            for task in entry.get("tasks", list(grid["tasks"])):
                one = {**grid, "methods": {row: {**entry, "tasks": [task], "seeds": [seed]}}}
                out.append((row, task, seed, one))
    return out


def finished_runs() -> set[str]:
    """The runs results.csv holds complete (skipped: their folder would only say so again)."""
    if not CSV.is_file():
        return set()
    with CSV.open(newline="") as f:
        return {r["run"] for r in csv.DictReader(f) if r["complete"] in ("1", "True", "true")}


def commit(repo: Path, message: str) -> None:
    changed = subprocess.run(["git", "status", "--porcelain", "--", str(CSV)], cwd=repo, capture_output=True, text=True)
    if not changed.stdout.strip():
        return  # nothing new in results.csv
    for attempt in range(10):  # another commit may hold the index for a moment
        add = subprocess.run(["git", "add", str(CSV)], cwd=repo, capture_output=True, text=True)
        done = add.returncode == 0 and (
            subprocess.run(["git", "commit", "-q", "-m", message, "--", str(CSV)], cwd=repo).returncode == 0
        )
        if done:
            return
        time.sleep(5 + 5 * attempt)
    print(f"could not commit {CSV}: {message}", file=sys.stderr)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="the grid folder (run folders)")
    parser.add_argument("--code", default=str(ROOT), help="the checkout whose r2wrap trains (default: this one)")
    parser.add_argument("--no-commit", action="store_true", help="merge into results.csv, commit nothing")
    args = parser.parse_args()
    grid = yaml.safe_load(GRID.read_text())
    env = {**os.environ, "PYTHONPATH": args.code}
    r2wrap = [sys.executable, "-m", "r2wrap.cli.main"]
    for row, task, seed, one in one_run_grids(grid):
        folder = grid["tasks"][task].get("folder", task.replace("/", "-"))
        if f"{folder}/{row}-seed{seed}" in finished_runs():
            continue
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            yaml.safe_dump(one, f, sort_keys=False)
        start = time.time()
        cmd = [*r2wrap, "bench", "run", f.name, "--jobs", "1", "--out", args.out, "--csv", str(CSV), "--no-progress"]
        rc = subprocess.run(cmd, cwd=args.code, env=env).returncode
        Path(f.name).unlink()
        print(f"{task} {row} seed {seed}: rc {rc}, {time.time() - start:.0f} s", flush=True)
        if rc == 0 and not args.no_commit:
            commit(ROOT, f"studies/few-demo-successes: {task.split('/')[-1]} {row} seed {seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
