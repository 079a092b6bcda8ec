"""The study's table: final success per task of each success-store row beside BC alone and the rows it extends.

Reads the study's tidy ``results.csv`` and the committed few-demo runs
(``benchmarks/results/table1/results.csv``) and prints a Markdown table: the mean final success over the
seeds finished (their number in brackets), then the goal check (the best R² row at least BC alone + 0.20
on 2 of the 4 tasks, and never below BC alone)::

    .venv/bin/python studies/few-demo-successes/summary.py
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TASKS = ("assembly-v3", "box-close-v3", "coffee-push-v3", "stick-pull-v3")
OLD_ROWS = ("bconly-3demos", "bconly-rel-3demos", "stir2-rel-3demos", "r2-rel-ln-3demos")
BC_ALONE = ("bconly-3demos", "bconly-rel-3demos")
R2_ROWS = ("stir2-rel-ss2000-3demos", "r2-rel-ln-ss2000-3demos", "stir2-rel-3demos", "r2-rel-ln-3demos")


def finals(path: Path, rows: tuple[str, ...] | None = None) -> dict[tuple[str, str], list[float]]:
    """(task, row) -> the final success of each complete run."""
    last: dict[str, tuple[int, float, str, str]] = {}
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            if rows is not None and r["row"] not in rows:
                continue
            if r["complete"] not in ("1", "True", "true") or r["budget"] != "25000":
                continue
            step = int(r["step"])
            if r["run"] not in last or step > last[r["run"]][0]:
                last[r["run"]] = (step, float(r["success_rate"]), r["task"].split("/")[-1], r["row"])
    out: dict[tuple[str, str], list[float]] = defaultdict(list)
    for step, success, task, row in last.values():
        if step == 25000:
            out[task, row].append(success)
    return out


def main() -> None:
    data = {**finals(ROOT / "benchmarks" / "results" / "table1" / "results.csv", OLD_ROWS)}
    study = HERE / "results.csv"
    if study.is_file():
        data.update(finals(study))
    rows = sorted({row for _, row in data}, key=lambda r: (r not in OLD_ROWS, r))
    print("| row | " + " | ".join(TASKS) + " |")
    print("|---|" + "---|" * len(TASKS))
    for row in rows:
        cells = []
        for task in TASKS:
            v = data.get((task, row), [])
            cells.append(f"{sum(v) / len(v):.2f} ({len(v)})" if v else "–")
        print(f"| {row} | " + " | ".join(cells) + " |")
    met, below = 0, []
    for task in TASKS:
        bc = max((sum(v) / len(v) for r in BC_ALONE if (v := data.get((task, r)))), default=None)
        best = max((sum(v) / len(v) for r in R2_ROWS if (v := data.get((task, r)))), default=None)
        if bc is None or best is None:
            continue
        met += best >= bc + 0.20
        if best < bc:
            below.append(task)
        print(f"\n{task}: best R² row {best:.2f}, BC alone (better of raw and -rel) {bc:.2f}", end="")
    print(f"\n\ngoal: +0.20 over BC alone on {met} of 4 tasks (2 needed); below BC alone on {below or 'none'}")


if __name__ == "__main__":
    main()
