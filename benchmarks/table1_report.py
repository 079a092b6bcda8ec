"""Table 1 of the paper from the runs of ``benchmarks/table1.py``: final success / iterations to converge.

Reads ``benchmarks/results/table1/<task>/<method>-seed<seed>/curve.csv`` and writes, next to them,
``TABLE1.md`` (ours beside the paper's, mean ± std over the seeds present) and one
``<task>.png`` per task (mean success rate per method, shaded min–max over seeds).

"Iterations to converge" is :func:`r2wrap.bench.iterations_to_converge`, the one definition that
``r2wrap bench report`` uses too, applied the same way to every run: the first evaluation from which
the 3-evaluation running mean stays within 0.05 of its value at the last evaluation.

    python benchmarks/table1_report.py
"""

from __future__ import annotations

import csv
import statistics
from pathlib import Path

import numpy as np

from r2wrap.bench import iterations_to_converge

RESULTS = Path(__file__).resolve().parent / "results" / "table1"
TASKS = (
    "reach-v3",
    "button-press-v3",
    "drawer-close-v3",
    "sweep-into-v3",
    "pybullet-reach-target-v0",
    "pybullet-push-button-v0",
    "pybullet-flip-switch-v0",
    "pybullet-slide-block-v0",
)
#: Table 1 of Bujalance & Moutarde (2023): (final success, iterations to converge). The RLBench rows
#: stand beside our PyBullet rebuilds of the same tasks, run at 15k steps (the paper: 70k–300k).
PAPER = {
    "pybullet-reach-target-v0": {
        "demo": (1.0, 95e3),
        "bc": (1.0, 95e3),
        "sail": (1.0, 90e3),
        "fd": (1.0, 70e3),
        "r2": (1.0, 70e3),
    },
    "pybullet-push-button-v0": {
        "demo": (0.60, 170e3),
        "bc": (0.70, 170e3),
        "sail": (0.95, 140e3),
        "fd": (0.95, 140e3),
        "r2": (0.95, 140e3),
    },
    "pybullet-flip-switch-v0": {
        "demo": (0.40, 160e3),
        "bc": (0.80, 160e3),
        "sail": (0.90, 160e3),
        "fd": (0.95, 120e3),
        "r2": (0.90, 120e3),
    },
    "pybullet-slide-block-v0": {
        "demo": (0.75, 300e3),
        "bc": (0.75, 300e3),
        "sail": (0.80, 300e3),
        "fd": (0.80, 300e3),
        "r2": (0.75, 300e3),
    },
    "sweep-into-v3": {
        "demo": (0.0, 50e3),
        "bc": (0.40, 50e3),
        "sail": (0.30, 50e3),
        "fd": (0.30, 50e3),
        "r2": (0.30, 50e3),
    },
    "drawer-close-v3": {
        "demo": (1.0, 15e3),
        "bc": (1.0, 10e3),
        "sail": (1.0, 10e3),
        "fd": (1.0, 10e3),
        "r2": (1.0, 15e3),
    },
    "button-press-v3": {
        "demo": (0.80, 25e3),
        "bc": (1.0, 5e3),
        "sail": (0.85, 25e3),
        "fd": (0.90, 15e3),
        "r2": (0.85, 15e3),
    },
    "reach-v3": {
        "demo": (0.90, 25e3),
        "bc": (0.95, 15e3),
        "sail": (0.90, 25e3),
        "fd": (0.95, 15e3),
        "r2": (0.90, 25e3),
    },
}
#: The budget of each task, for the column heads (``benchmarks/table1.py``'s BUDGETS).
BUDGETS_K = {
    "reach-v3": "25k",
    "button-press-v3": "25k",
    "drawer-close-v3": "15k",
    "sweep-into-v3": "50k",
    **{t: "15k" for t in TASKS if t.startswith("pybullet-")},
}
#: Issue 12's few-demo tasks (``benchmarks/table1.py``'s FEW_DEMO_BUDGETS): no paper column.
FEW_DEMO_TASKS = ("assembly-v3", "box-close-v3", "coffee-push-v3", "stick-pull-v3")
ORDER = ("bconly", "sac", "demo", "bc", "fd", "sail", "r2", "stir2", "rlpd", "ibrl")


def read_curve(path: Path) -> tuple[list[int], list[float]]:
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [int(r["step"]) for r in rows], [float(r["success_rate"]) for r in rows]


def runs(task: str) -> dict[str, list[tuple[list[int], list[float]]]]:
    """``{method folder name: [(steps, rates) per seed]}`` for one task."""
    found: dict[str, list[tuple[list[int], list[float]]]] = {}
    for curve in sorted((RESULTS / task).glob("*-seed*/curve.csv")):
        method = curve.parent.name.rsplit("-seed", 1)[0]
        found.setdefault(method, []).append(read_curve(curve))
    return found


def _key(method: str) -> tuple[int, str]:
    base = method.split("-")[0]
    return (ORDER.index(base) if base in ORDER else len(ORDER), method)


def _fmt_runs(curves: list[tuple[list[int], list[float]]]) -> str:
    finals = [r[-1] for _, r in curves]
    conv = [iterations_to_converge(s, r) for s, r in curves]
    spread = f" ± {statistics.pstdev(finals):.2f}" if len(finals) > 1 else ""
    return f"{np.mean(finals):.2f}{spread} / {np.mean(conv) / 1000:.1f}k (n={len(curves)})"


def stability(steps: list[int], rates: list[float], level: float = 0.90) -> tuple[int | None, float]:
    """Issue 12's stability goal for one run: the first step at ``level`` or above, and the largest drop
    between consecutive evaluations from there on (0.0 if none; ``(None, nan)`` if never reached).

    >>> stability([0, 1, 2, 3, 4], [0.0, 0.92, 1.0, 0.34, 0.5])
    (1, 0.66)
    >>> stability([0, 1], [0.0, 0.5])
    (None, nan)
    """
    first = next((i for i, r in enumerate(rates) if r >= level), None)
    if first is None:
        return None, float("nan")
    drops = [a - b for a, b in zip(rates[first:], rates[first + 1 :], strict=False)]
    return steps[first], round(max([0.0, *drops]), 4)


def _fmt_stability(curves: list[tuple[list[int], list[float]]]) -> str:
    cells = []
    for s, r in curves:
        at, drop = stability(s, r)
        cells.append("never" if at is None else f"{at / 1000:g}k / {drop:.2f}")
    return ", ".join(cells)


def table(tasks: tuple[str, ...] = TASKS) -> str:
    lines = [
        "| task | method | ours: final ± std / converge (seeds) | last-3 mean | paper | per-seed final "
        "| per seed: first ≥ .90 / largest drop after |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        found = runs(task)
        for method in sorted(found, key=_key):
            curves = found[method]
            paper = PAPER.get(task, {}).get(method.split("-")[0])
            paper_txt = f"{paper[0]:.2f} / {paper[1] / 1000:.0f}k" if paper and "-" not in method else "–"
            last3 = np.mean([np.mean(r[-3:]) for _, r in curves])
            per_seed = ", ".join(f"{r[-1]:.2f}" for _, r in curves)
            lines.append(
                f"| {task} | `{method}` | {_fmt_runs(curves)} | {last3:.2f} | {paper_txt} | {per_seed} "
                f"| {_fmt_stability(curves)} |"
            )
    return "\n".join(lines)


def matrix(tasks: tuple[str, ...] = TASKS) -> str:
    """At a glance: one row per method (no probes), one column per task measured, the mean final success
    (and the number of seeds)."""
    found = {task: runs(task) for task in tasks}
    measured = [t for t in tasks if found[t]]
    methods = [m for m in ORDER if any(m in found[t] for t in measured)]
    head = "| method | " + " | ".join(f"{t} ({BUDGETS_K.get(t, '?')})" for t in measured) + " |"
    lines = [head, "|---|" + "---|" * len(measured)]
    for m in methods:
        cells = []
        for t in measured:
            curves = found[t].get(m)
            cells.append(f"{np.mean([r[-1] for _, r in curves]):.2f} ({len(curves)})" if curves else "–")
        lines.append(f"| `{m}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(task: str) -> Path | None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    found = runs(task)
    if not found:
        return None
    fig, ax = plt.subplots(figsize=(7.5, 4.4), dpi=110)
    for method in sorted(found, key=_key):
        curves = found[method]
        steps = sorted(set.intersection(*(set(s) for s, _ in curves)))
        rates = np.array([[r[s.index(x)] for x in steps] for s, r in curves])
        (line,) = ax.plot(steps, rates.mean(axis=0), lw=2, label=f"{method} ({len(curves)} seeds)")
        ax.fill_between(steps, rates.min(axis=0), rates.max(axis=0), color=line.get_color(), alpha=0.15)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate (deterministic policy, 50 episodes)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    name = task.replace("pybullet-", "pybullet/", 1) if task.startswith("pybullet-") else f"metaworld/{task}"
    ax.set_title(f"{name} — mean over seeds, shaded min–max", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out = RESULTS / f"{task}.png"
    fig.savefig(out)
    plt.close(fig)
    return out


def main() -> int:
    text = (
        "# Table 1 at the paper's budgets (generated by `python benchmarks/table1_report.py`)\n\n"
        "Final success rate of the deterministic policy over 50 evaluation episodes / iterations to converge "
        "(`r2wrap.bench.iterations_to_converge`: the first evaluation from which the 3-evaluation running mean "
        "stays within 0.05 of its value at the last evaluation), "
        "mean over the seeds present. Paper: Table 1 of Bujalance & Moutarde (2023). "
        "A `-fixedgoal` suffix: the fixed-goal form (`num_goals=1, goal_seed=0`). "
        "The `pybullet-*` rows are our PyBullet rebuilds of the paper's RLBench tasks at 15k steps; their "
        "paper column is the RLBench row (70k–300k steps). The last column is issue 12's stability goal "
        "(after first reaching .90, never dropping by more than .10 between consecutive evaluations): per "
        "seed, the step of the first evaluation at .90 or more and the largest drop from one evaluation to "
        "the next after it.\n\n## At a glance\n\nMean final success (seeds), the methods without probe settings:\n\n"
        + matrix()
        + "\n\n## Every run\n\n"
        + table()
        + "\n\n"
        "## Few-demo tasks (issue 12, section 3)\n\n"
        "The first 3 or 10 episodes of each task's 100-episode expert dataset (`--set demo_episodes=N`, the "
        "`-3demos` / `-10demos` suffix), 25k steps; the same evaluation.\n\n" + table(FEW_DEMO_TASKS) + "\n"
    )
    (RESULTS / "TABLE1.md").write_text(text)
    print(text)
    for task in TASKS + FEW_DEMO_TASKS:
        out = plot(task)
        if out:
            print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
