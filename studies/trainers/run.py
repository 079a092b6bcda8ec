"""Run the third-party-trainer grid one run at a time, skipping finished runs; or report it.

Each run is a subprocess of an example (``examples/torchrl_sac.py``, ``examples/cleanrl_sac_r2.py``)
that writes its evaluation curve; a finished run's curve goes to
``studies/trainers/results/<trainer>/<task>-seed<k>.csv`` with the commit it ran at, its log beside
it. A run whose CSV exists is skipped, so the same command resumes an interrupted grid (the run
that was cut starts again from step 0). ``--commit`` commits each finished run's files at once.

    python studies/trainers/run.py                  # the whole grid, in order
    python studies/trainers/run.py --only torchrl   # one trainer
    python studies/trainers/run.py --report         # results.csv and the tables of the README
"""

from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RESULTS = HERE / "results"
BUDGET = 25_000

# (trainer, task, seed), in the order they run: seed 0 of each row first, then the other seeds (the
# short CleanRL runs before the long TorchRL ones), so that a grid cut short still has every row.
GRID: list[tuple[str, str, int]] = [
    ("torchrl", "button-press-v3", 0),
    ("torchrl", "reach-v3", 0),
    ("cleanrl", "button-press-v3", 0),
    ("torchrl", "button-press-v3", 1),
    ("cleanrl", "button-press-v3", 1),
    ("cleanrl", "button-press-v3", 2),
    ("torchrl", "button-press-v3", 2),
    ("torchrl", "reach-v3", 1),
    ("torchrl", "reach-v3", 2),
]


def command(trainer: str, task: str, seed: int, curve: Path) -> list[str]:
    """The example's command line: R² alone (no BC term), goal-relative features, a LayerNorm critic."""
    if trainer == "torchrl":
        return [sys.executable, str(ROOT / "examples" / "torchrl_sac.py"), "--task", task, "--seed", str(seed),
                "--steps", str(BUDGET), "--bc-weight", "0", "--relative-features", "--critic-layer-norm",
                "--curve-csv", str(curve)]  # fmt: skip
    return [sys.executable, str(ROOT / "examples" / "cleanrl_sac_r2.py"), "--env-id", task, "--seed", str(seed),
            "--total-timesteps", str(BUDGET), "--relative-features", "--critic-layer-norm",
            "--curve-csv", str(curve)]  # fmt: skip


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False).stdout.strip()


def commit_files(paths: list[Path], message: str) -> None:
    """Commit only ``paths`` (another commit at the same instant can hold the index lock: retry)."""
    rel = [str(p.relative_to(ROOT)) for p in paths]
    for _ in range(10):
        add = subprocess.run(["git", "add", *rel], cwd=ROOT, capture_output=True, check=False)
        done = (
            add.returncode == 0
            and subprocess.run(
                ["git", "commit", "-m", message, "--", *rel], cwd=ROOT, capture_output=True, check=False
            ).returncode
            == 0
        )
        if done:
            return
        time.sleep(5)
    print(f"could not commit {rel}", flush=True)


def run_one(trainer: str, task: str, seed: int, commit: bool) -> None:
    out = RESULTS / trainer / f"{task}-seed{seed}.csv"
    if out.exists():
        print(f"done already: {out.relative_to(ROOT)}", flush=True)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    partial, log = out.with_suffix(".partial.csv"), out.with_suffix(".log")
    sha = git("rev-parse", "HEAD")
    example = "examples/torchrl_sac.py" if trainer == "torchrl" else "examples/cleanrl_sac_r2.py"
    dirty = bool(git("status", "--porcelain", "--", example))
    print(f"running {trainer} {task} seed {seed} at {sha[:8]}{' (example modified)' if dirty else ''}", flush=True)
    start = time.time()
    with log.open("w") as f:
        rc = subprocess.run(
            command(trainer, task, seed, partial), cwd=ROOT, stdout=f, stderr=subprocess.STDOUT
        ).returncode
    if rc != 0:
        print(f"failed (exit {rc}): see {log.relative_to(ROOT)}", flush=True)
        return
    wall = round(time.time() - start, 1)
    with partial.open() as f:
        rows = list(csv.DictReader(f))
    meta = {"trainer": trainer, "task": f"metaworld/{task}", "seed": seed, "budget": BUDGET,
            "commit": sha + ("+modified" if dirty else ""), "run_wall_seconds": wall}  # fmt: skip
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=[*meta, *rows[0]])
        writer.writeheader()
        writer.writerows({**meta, **row} for row in rows)
    partial.unlink()
    print(f"finished in {wall:.0f} s: final success rate {rows[-1]['success_rate']}", flush=True)
    if commit:
        commit_files([out, log], f"studies/trainers: {trainer} on {task}, seed {seed}, {BUDGET} steps")


# -- report ----------------------------------------------------------------------------------------
def _curves(path: Path) -> tuple[dict[tuple[str, str, str], list[tuple[int, float]]], dict[tuple[str, str], set[str]]]:
    """(task, label, seed) -> [(step, success rate)] from a tidy CSV, and (task, label) -> the commits."""
    out: dict[tuple[str, str, str], list[tuple[int, float]]] = {}
    commits: dict[tuple[str, str], set[str]] = {}
    with path.open() as f:
        for r in csv.DictReader(f):
            key = (r["task"], r.get("trainer") or r["row"], r["seed"])
            out.setdefault(key, []).append((int(r["step"]), float(r["success_rate"])))
            commits.setdefault(key[:2], set()).add(r["commit"][:7])
    return out, commits


def report() -> None:
    """Merge the runs into results.csv and print the README's tables beside SB3's ``r2-rel-ln`` rows."""
    files = sorted(p for p in RESULTS.glob("*/*-seed*.csv") if not p.name.endswith(".partial.csv"))
    rows: list[dict[str, str]] = []
    for path in files:
        with path.open() as f:
            rows += list(csv.DictReader(f))
    if rows:
        with (HERE / "results.csv").open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    ours, commits = _curves(HERE / "results.csv") if rows else ({}, {})
    table1, table1_commits = _curves(ROOT / "benchmarks" / "results" / "table1" / "results.csv")
    label = "sb3 (r2wrap train, r2-rel-ln)"
    tasks = {"metaworld/button-press-v3", "metaworld/reach-v3"}
    sb3 = {(task, label, seed): c for (task, row, seed), c in table1.items() if row == "r2-rel-ln" and task in tasks}
    commits.update({(task, label): table1_commits[(task, "r2-rel-ln")] for task in tasks})
    curves = {**sb3, **ours}
    steps = list(range(0, BUDGET + 1, 2500))
    print("| task | trainer | seeds | final (per seed) | final mean | mean of the last 3 evaluations | commit |")
    print("|---|---|---|---|---|---|---|")
    by: dict[tuple[str, str], list[list[tuple[int, float]]]] = {}
    for (task, label, _seed), curve in sorted(curves.items()):
        if max(s for s, _ in curve) >= BUDGET:
            by.setdefault((task, label), []).append(sorted(curve))
    for (task, label), runs in sorted(by.items()):
        finals = [c[-1][1] for c in runs]
        last3 = [statistics.mean(v for _, v in c[-3:]) for c in runs]
        print(f"| {task.split('/')[-1]} | {label} | {len(runs)} | {' '.join(f'{x:.2f}' for x in finals)} | "
              f"{statistics.mean(finals):.2f} | {statistics.mean(last3):.2f} | "
              f"{', '.join(sorted(commits[(task, label)]))} |")  # fmt: skip
    print("\nmean success rate over seeds at each evaluation step:\n")
    print("| task | trainer | " + " | ".join(str(s) for s in steps) + " |")
    print("|---|---|" + "---|" * len(steps))
    for (task, label), runs in sorted(by.items()):
        means = [statistics.mean(dict(c).get(s, float("nan")) for c in runs) for s in steps]
        print(f"| {task.split('/')[-1]} | {label} | " + " | ".join(f"{m:.2f}" for m in means) + " |")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", choices=["torchrl", "cleanrl"], help="run one trainer's rows only")
    p.add_argument("--commit", action="store_true", help="git-commit each finished run's CSV and log")
    p.add_argument("--report", action="store_true", help="write results.csv and print the tables; run nothing")
    a = p.parse_args()
    if a.report:
        report()
    else:
        for trainer, task, seed in GRID:
            if a.only in (None, trainer):
                run_one(trainer, task, seed, a.commit)
