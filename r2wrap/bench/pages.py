"""The results pages, generated from the tidy results tables: Table 1, the few-demo tasks and Figure 2.

``python -m r2wrap.bench.pages`` (from the repository's root) reads only
``benchmarks/results/table1/results.csv`` and ``benchmarks/results/figure2/results.csv``
(:mod:`r2wrap.bench.tidy`) and writes

- ``benchmarks/results/table1/TABLE1.md``: every table in one file;
- the generated blocks of the pages in ``docs/results/`` (between ``<!-- BEGIN results:NAME -->`` and
  ``<!-- END results:NAME -->``; the prose around them is written by hand) and the README's
  at-a-glance table (its ``table1_report:glance`` block);
- the figures, ``docs/results/_images/*.png`` (``--no-images`` leaves them as they are).

"Iterations to converge" is :func:`r2wrap.bench.iterations_to_converge`, the one definition that
``r2wrap bench report`` uses too: the first evaluation from which the 3-evaluation running mean stays
within 0.05 of its value at the last evaluation.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from r2wrap.bench.goals import GOAL_SEEDS, few_demo_goal, paper_row_goal, stability_goal
from r2wrap.bench.results import RunRecord, glance_table, run_label, run_table
from r2wrap.bench.tables import markdown_table

__all__ = ["FEW_DEMO_TASKS", "TASKS", "blocks", "demo_count", "fill", "main", "plots", "table1_md"]

#: The rows of Table 1, in the paper's order: Meta-World, then the RLBench tasks rebuilt in PyBullet.
TASKS: tuple[str, ...] = (
    "metaworld/reach-v3",
    "metaworld/button-press-v3",
    "metaworld/drawer-close-v3",
    "metaworld/sweep-into-v3",
    "pybullet/reach-target-v0",
    "pybullet/push-button-v0",
    "pybullet/flip-switch-v0",
    "pybullet/slide-block-v0",
)
#: The stability goal's tasks.
STABILITY_TASKS: tuple[str, ...] = TASKS[:3]
#: The few-demo tasks (IBRL's and MoDem's Meta-World set): no paper column.
FEW_DEMO_TASKS: tuple[str, ...] = tuple(
    f"metaworld/{t}-v3" for t in ("assembly", "box-close", "coffee-push", "stick-pull")
)
#: reach-v3's rows on Meta-World's hand-aimed demos (expert-v0) and on the fingers-aimed ones (-v1), one plot.
EXPERT_ROWS = ("bconly", "bc", "bc-v1", "stir2", "stir2-v1", "stir2-ln", "stir2-ln-v1", "r2", "r2-v1")
#: The few-demo glance's row order: BC alone, then the learners, each on the raw observation before the features.
FEW_ROWS: tuple[str, ...] = ("bconly", "bconly-rel", "rlpd", "rlpd-rel", "r2", "r2-rel-ln", "stir2", "stir2-rel")
FEW_ROWS += ("ibrl-rel", "ibrl-rel-bc20k")
#: The bootstrap resamples of the curves' bands.
REPS = 2000
#: Where things are, relative to the repository's root.
TABLE1_CSV = Path("benchmarks/results/table1/results.csv")
FIGURE2_CSV = Path("benchmarks/results/figure2/results.csv")
TABLE1_MD = Path("benchmarks/results/table1/TABLE1.md")
PAGES = Path("docs/results")
README = Path("README.md")
IMAGES = "_images"

HEAD = (
    "# Table 1 at the paper's budgets\n\n"
    "Generated from `results.csv` by `python -m r2wrap.bench.pages`; the pages with the set-up and the "
    "findings are in `docs/results/`.\n\n"
    "Final success rate of the deterministic policy over 50 evaluation episodes / iterations to converge "
    "(`r2wrap.bench.iterations_to_converge`: the first evaluation from which the 3-evaluation running mean "
    "stays within 0.05 of its value at the last evaluation), mean over the seeds present. Paper: Table 1 "
    "of Bujalance & Moutarde (2023). A `-fixedgoal` suffix: the fixed-goal form (`num_goals=1, "
    "goal_seed=0`). The `pybullet/*` rows are our PyBullet rebuilds of the paper's RLBench tasks at 15k "
    "steps; their paper column is the RLBench row (70k–300k steps). The last column is the stability "
    "measure (after first reaching .90, never dropping by more than .10 between consecutive "
    "evaluations): per seed, the step of the first evaluation at .90 or more and the largest drop from "
    "one evaluation to the next after it.\n"
)
FEW_HEAD = (
    "The first 3 or 10 episodes of each task's 100-episode expert dataset (`demo_episodes: N`, the "
    "`-3demos` / `-10demos` suffix), 25k steps (a `-100k` suffix: 100k); the same evaluation. `-rel`: "
    "the goal-relative features (`env.relative_features: true`); `-ln`: a LayerNorm critic; `-cqlW`: "
    "a conservative critic term of weight W (`cql_weight: W`); `-bcN`: STIR²'s BC weight "
    "λ_BC = N (`lambda_bc: N`; its default 2).\n"
)


# ---------------------------------------------------------------------------------------------- few-demo rows
def few_demo_row(demos: int) -> Callable[[RunRecord], str | None]:
    """The few-demo tables' row namer: a ``demos``-demo run's label less its ``-<N>demos`` suffix, else None
    (other demo counts, and longer runs such as ``-3demos-100k``).

    >>> name = few_demo_row(3)
    >>> [name(RunRecord("x", "t", "stir2", 0, {}, row=f"stir2-{v}")) for v in ("rel-3demos", "3demos-100k", "10demos")]
    ['stir2-rel', None, None]
    """
    suffix = f"-{demos}demos"

    def row(r: RunRecord) -> str | None:
        label = run_label(r)
        return label.removesuffix(suffix) if label.endswith(suffix) else None

    return row


def few_demo_glance(records: Sequence[RunRecord], demos: int) -> str:
    """Mean final success (seeds) of the ``demos``-demo rows at the few-demo budget: one row per recipe
    (the label less its ``-<N>demos`` suffix), one column per task. Longer runs (``-100k``) are left to
    the every-run table.

    >>> def rec(task, row, rate):
    ...     curve = [{"step": "0", "success_rate": "0"}, {"step": "25000", "success_rate": str(rate)}]
    ...     return RunRecord("x", task, row.split("-")[0], 0, {}, curve, True, row=row)
    >>> print(few_demo_glance([rec("metaworld/assembly-v3", "stir2-rel-3demos", 0.5),
    ...                        rec("metaworld/assembly-v3", "stir2-rel-3demos-100k", 0.9),
    ...                        rec("metaworld/assembly-v3", "bconly-3demos", 0.25),
    ...                        rec("metaworld/assembly-v3", "bconly-10demos", 0.75)], 3))
    | recipe (3 demos) | metaworld/assembly-v3 (25k) |
    |---|---|
    | `bconly` | 0.25 (1) |
    | `stir2-rel` | 0.50 (1) |
    """
    return glance_table(
        records, order=FEW_ROWS, tasks=FEW_DEMO_TASKS, row=few_demo_row(demos), header=f"recipe ({demos} demos)"
    )


def demo_count(label: str) -> int | None:
    """The demo count of a few-demo row's label, else None.

    >>> demo_count("stir2-rel-3demos"), demo_count("bconly-10demos"), demo_count("stir2-3demos-100k")
    (3, 10, 3)
    >>> demo_count("r2-rel-ln") is None
    True
    """
    m = re.search(r"-(\d+)demos(?:-|$)", label)
    return int(m.group(1)) if m else None


def demo_counts(records: Sequence[RunRecord]) -> list[int]:
    """The demo counts of the few-demo rows present, ascending."""
    return sorted({n for r in records if (n := demo_count(run_label(r))) is not None})


def few_demo_style(label: str) -> dict[str, str]:
    """A few-demo row's line: one colour per method (the same in every figure), dashed on the raw observation.

    >>> few_demo_style("stir2-rel-3demos"), few_demo_style("stir2-3demos")
    ({'color': 'C6', 'ls': '-'}, {'color': 'C6', 'ls': '--'})
    """
    from r2wrap.baselines.registry import METHODS

    method = label.split("-")[0]
    color = f"C{METHODS.index(method)}" if method in METHODS else "k"
    return {"color": color, "ls": "-" if "-rel" in label else "--"}


# ---------------------------------------------------------------------------------------------- blocks
def _split(records: Sequence[RunRecord]) -> tuple[list[RunRecord], list[RunRecord]]:
    return [r for r in records if r.task in TASKS], [r for r in records if r.task in FEW_DEMO_TASKS]


def blocks(records: Sequence[RunRecord]) -> dict[str, str]:
    """The tables of ``TABLE1.md`` by name: ``glance``, ``every`` and ``few-demo``."""
    from r2wrap.baselines.registry import METHODS

    main, few = _split(records)
    counts = demo_counts(few)
    return {
        "glance": "Mean final success (seeds), the methods without probe settings:\n\n"
        + glance_table(main, order=METHODS, tasks=TASKS),
        "every": run_table(main, order=METHODS, tasks=TASKS),
        "few-demo": FEW_HEAD
        + "".join(f"\n{few_demo_glance(few, n)}\n" for n in counts)
        + "\nThe goal (the best R² method at or above BC alone + .20 and `rlpd`), each family's best "
        f"row by mean final success among the rows with {GOAL_SEEDS} seeds or more, the seeds' finals in brackets:\n"
        + "".join(f"\n{few_demo_goal(few, FEW_DEMO_TASKS, n, few_demo_row(n))}\n" for n in counts)
        + "\nEvery run:\n\n"
        + run_table(few, order=METHODS, tasks=FEW_DEMO_TASKS),
    }


def table1_md(records: Sequence[RunRecord]) -> str:
    """``TABLE1.md``: every table of the Table 1 and few-demo grids."""
    b = blocks(records)
    return (
        f"{HEAD}\n## At a glance\n\n{b['glance']}\n\n## Every run\n\n{b['every']}\n\n"
        f"## Few-demo tasks\n\n{b['few-demo']}\n"
    )


def _figure(path: str, caption: str) -> str:
    return f"![{caption}]({IMAGES}/{path})"


def page_blocks(records: Sequence[RunRecord], figure2: Sequence[RunRecord] = ()) -> dict[str, str]:
    """The generated blocks of the pages in ``docs/results/`` by name."""
    from r2wrap.baselines.registry import METHODS
    from r2wrap.bench.grid import _safe

    main, few = _split(records)
    counts = demo_counts(few)
    table = blocks(records)
    out = {
        "table1-glance": table["glance"],
        "table1-paper-goal": paper_row_goal(main, TASKS),
        "table1-stability-goal": stability_goal(main, STABILITY_TASKS),
        "table1-figures": "\n\n".join(
            _figure(f"{_safe(t)}.png", f"{t}: the methods on the paper's settings") for t in TASKS
        ),
        "table1-every": run_table(main, order=METHODS, tasks=TASKS, commits=True),
        "few-demo-glance": "\n\n".join(few_demo_glance(few, n) for n in counts),
        "few-demo-goal": "\n\n".join(few_demo_goal(few, FEW_DEMO_TASKS, n, few_demo_row(n)) for n in counts),
        "few-demo-figures": "\n\n".join(
            _figure(f"{_safe(t)}-{n}demos.png", f"{t}, {n} demos") for n in counts for t in FEW_DEMO_TASKS
        ),
        "few-demo-every": run_table(few, order=METHODS, tasks=FEW_DEMO_TASKS, commits=True),
        "commits": commits_table([*records, *figure2]),
    }
    if figure2:
        out["figure2-table"] = figure2_tables(figure2)
        out["figure2-every"] = run_table(figure2, order=METHODS, commits=True)
    return out


def commits_table(records: Sequence[RunRecord]) -> str:
    """Which runs ran at which commit: one line per commit, with its tasks.

    Example:
        >>> info = {"commit": "ab12cd34ef"}
        >>> recs = [RunRecord(f"t/r2-seed{s}", "metaworld/t", "r2", s, {}, info=info) for s in (0, 1)]
        >>> print(commits_table(recs).splitlines()[-1])
        | `ab12cd3` | 2 | metaworld/t (2) |
    """
    by: dict[str, dict[str, int]] = {}
    for r in records:
        commit = r.info.get("commit", "") or "unknown"
        tasks = by.setdefault(commit, {})
        tasks[r.task] = tasks.get(r.task, 0) + 1
    rows = [
        [f"`{commit[:7]}`", sum(tasks.values()), ", ".join(f"{t} ({n})" for t, n in tasks.items())]
        for commit, tasks in sorted(by.items(), key=lambda kv: -sum(kv[1].values()))
    ]
    return markdown_table(["commit", "runs", "tasks (runs)"], rows)


def figure2_tables(records: Sequence[RunRecord]) -> str:
    """Figure 2's points as two tables: steps to each threshold against L (b at the bound) and against b.

    Note:
        A seed that never reaches a threshold counts at the budget, so such a mean is a lower bound
        ("≥"); (n/N): how many of the seeds reached it.
    """
    from r2wrap.bench.plots import figure2_points

    panels = (
        ("horizon", {"bonus_scale": 1}, "L (b at the bound)"),
        ("bonus_scale", {"horizon": 5}, "b / bound (L = 5)"),
    )
    out = []
    for key, fixed, header in panels:
        rows: dict[float, list[str]] = {}
        values: list[str] = []
        for threshold in (0.5, 0.9):
            cells = []
            for value, reached, budget in figure2_points(records, key, fixed, threshold):
                ys = np.array([budget if s is None else s for s in reached], dtype=float)
                n = sum(s is not None for s in reached)
                lower = "" if n == len(reached) else "≥ "
                cells.append(f"{lower}{ys.mean():.0f} ± {ys.std():.0f} ({n}/{len(reached)})")
                if threshold == 0.5:
                    values.append(f"{value:g}")
            rows[threshold] = cells
        out.append(markdown_table([header, *values], [[f"steps to {th:g}", *cells] for th, cells in rows.items()]))
    return "\n\n".join(out)


def fill(text: str, generated: dict[str, str], prefix: str = "results") -> str:
    """``text`` with each ``<!-- BEGIN <prefix>:NAME -->`` … ``END`` block replaced by ``generated[NAME]``.

    >>> fill("a\\n<!-- BEGIN results:x -->\\nold\\n<!-- END results:x -->\\nb", {"x": "new"})
    'a\\n<!-- BEGIN results:x -->\\nnew\\n<!-- END results:x -->\\nb'
    >>> fill("<!-- BEGIN results:x -->\\n<!-- END results:x -->", {"x": "t"})
    '<!-- BEGIN results:x -->\\nt\\n<!-- END results:x -->'
    """

    def swap(m: re.Match[str]) -> str:
        name = m.group(1)
        return f"{m.group(0).splitlines()[0]}\n{generated[name]}\n<!-- END {prefix}:{name} -->"

    pattern = rf"<!-- BEGIN {prefix}:([\w-]+) -->\n(?:.*?\n)?<!-- END {prefix}:\1 -->"
    return re.sub(pattern, lambda m: swap(m) if m.group(1) in generated else m.group(0), text, flags=re.S)


def block_names(text: str, prefix: str = "results") -> list[str]:
    """The names of the generated blocks in ``text``.

    >>> block_names("<!-- BEGIN results:a -->\\n<!-- END results:a -->")
    ['a']
    """
    return re.findall(rf"<!-- BEGIN {prefix}:([\w-]+) -->", text)


# ---------------------------------------------------------------------------------------------- figures
def plots(
    records: Sequence[RunRecord], out: Path, *, reps: int = REPS, figure2: Sequence[RunRecord] = ()
) -> list[Path]:
    """The pages' figures under ``out``: ``<task>.png`` per Table 1 task (the methods on the paper's
    settings), ``<task>-<N>demos.png`` per few-demo task and demo count (every row: solid with the
    goal-relative features, dashed without), reach-v3's probes by family and its rows on each
    expert's demos; with ``figure2`` runs, ``figure2.png`` and ``figure2-curves.png``."""
    from r2wrap.bench.plots import plot_curves, plot_figure2

    main, few = _split(records)
    written = plot_curves([r for r in main if not r.tagged], out, reps=reps, filename="{task}.png")
    for n in demo_counts(few):
        chosen = [r for r in few if demo_count(run_label(r)) == n]
        written += plot_curves(chosen, out, reps=reps, filename=f"{{task}}-{n}demos.png", style=few_demo_style)
    reach = [r for r in main if r.task == "metaworld/reach-v3"]
    for name, methods in {"r2": ("r2", "rlpd", "demo"), "stir2": ("stir2", "ibrl", "bconly")}.items():
        chosen = [r for r in reach if r.method in methods]
        if chosen:
            written += plot_curves(chosen, out, reps=reps, filename=f"{{task}}-probes-{name}.png")
    experts = [r for r in reach if run_label(r) in EXPERT_ROWS]
    if any(run_label(r).endswith("-v1") for r in experts):
        written += plot_curves(experts, out, reps=reps, filename="{task}-experts.png")
    if figure2:
        plot_figure2(figure2, out / "figure2.png")
        written.append(out / "figure2.png")
        written += plot_curves(figure2, out, reps=reps, filename="figure2-curves.png")
    return written


# ---------------------------------------------------------------------------------------------- command line
def generate(
    root: Path, *, images: bool = True, reps: int = REPS, echo: Callable[[str], None] = print
) -> dict[Path, str]:
    """Regenerate every results file under the repository ``root``; returns the text files written."""
    from r2wrap.bench.tidy import read_results_csv

    records = read_results_csv(root / TABLE1_CSV)
    figure2 = read_results_csv(root / FIGURE2_CSV) if (root / FIGURE2_CSV).is_file() else []
    written: dict[Path, str] = {root / TABLE1_MD: table1_md(records)}
    generated = page_blocks(records, figure2)
    for page in sorted((root / PAGES).glob("*.md")):
        written[page] = fill(page.read_text(), generated)
    if (root / README).is_file():
        readme = {"glance": blocks(records)["glance"], "paper-goal": generated["table1-paper-goal"]}
        written[root / README] = fill((root / README).read_text(), readme, "table1_report")
    for path, text in written.items():
        old = path.read_text() if path.is_file() else None
        if old != text:
            path.write_text(text)
        echo(f"{path.relative_to(root)}: {'written' if old != text else 'unchanged'}")
    if images:
        for path in plots(records, root / PAGES / IMAGES, reps=reps, figure2=figure2):
            echo(f"wrote {path.relative_to(root)}")
    return written


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m r2wrap.bench.pages [--root DIR] [--no-images] [--reps N]``."""
    p = argparse.ArgumentParser(
        prog="python -m r2wrap.bench.pages",
        description="Regenerate TABLE1.md, the results pages in docs/results/ (their generated blocks), the "
        "README's at-a-glance table and the figures, from benchmarks/results/*/results.csv only.",
    )
    p.add_argument("--root", type=Path, default=Path("."), help="the repository's root (default: the current folder)")
    p.add_argument("--no-images", action="store_true", help="leave the figures as they are (tables only)")
    p.add_argument("--reps", type=int, default=REPS, help=f"bootstrap resamples of the curves' bands (default {REPS})")
    args = p.parse_args(argv)
    if not (args.root / TABLE1_CSV).is_file():
        p.error(f"no {TABLE1_CSV} under --root {str(args.root)!r}: run from the repository's root")
    generate(args.root.resolve(), images=not args.no_images, reps=args.reps)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
