"""The measured goals of the results pages, each judged from the runs: a table with its verdict per task.

- :func:`paper_row_goal`: plain SAC-R² (``r2``: R²'s labels and the demo mix, no BC term) at or above
  the paper's SAC-R² row (Table 1 of Bujalance & Moutarde 2023).
- :func:`stability_goal`: the best R² method at .95 or more within 10k steps, never dropping by more
  than .10 between consecutive evaluations after first reaching .90.
- :func:`few_demo_goal`: with few demos, the best R² method at or above BC alone + .20 and RLPD.

Each counts only finished runs, and only rows with :data:`GOAL_SEEDS` seeds or more (one seed can
swing by .6 on these tasks, so a probe row on one seed does not decide a verdict).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from r2wrap.bench.results import RunRecord, group_records, run_label, stability
from r2wrap.bench.tables import markdown_table

__all__ = [
    "GOAL_FAMILIES",
    "GOAL_MARGIN",
    "GOAL_SEEDS",
    "R2_METHODS",
    "few_demo_goal",
    "frac",
    "paper_row_goal",
    "stability_goal",
]

#: The methods that train on R²'s labels.
R2_METHODS: tuple[str, ...] = ("r2", "stir2", "ibrl")
#: The few-demo goal's families: BC alone, RLPD, and the methods that write R² labels.
GOAL_FAMILIES: dict[str, tuple[str, ...]] = {"BC alone": ("bconly",), "rlpd": ("rlpd",), "best R² method": R2_METHODS}
#: The few-demo goal's margin over BC alone.
GOAL_MARGIN = 0.20
#: The seeds a row needs to stand for its family in a goal.
GOAL_SEEDS = 3
#: The stability goal: this success rate ...
STABLE_LEVEL = 0.95
#: ... by this step, and after first reaching .90 no drop between evaluations larger than ...
STABLE_BY = 10_000
STABLE_DROP = 0.10
_EPS = 1e-9  # a value exactly at a bar meets it despite float rounding


def frac(x: float) -> str:
    """A success rate as the goal tables write it.

    Example:
        >>> frac(0.3), frac(1.0), frac(0.125)
        ('.30', '1.00', '.12')
    """
    return f"{x:.2f}".removeprefix("0")


def _finals(runs: Sequence[RunRecord]) -> list[float]:
    return [r.rates[-1] for r in runs]


def _cell(best: tuple[str, list[float]] | None) -> str:
    return "–" if best is None else f"{frac(float(np.mean(best[1])))} `{best[0]}` [{' '.join(map(frac, best[1]))}]"


def _rows(
    records: Sequence[RunRecord],
    task_of: dict[str, dict[str, list[RunRecord]]],
    task: str,
    methods: Sequence[str],
    min_seeds: int,
    row: Callable[[RunRecord], str | None] = run_label,
) -> dict[str, list[float]]:
    """The finals of each row of ``methods`` on ``task`` with ``min_seeds`` finished seeds or more."""
    out = {}
    for runs in task_of.get(task, {}).values():
        done = [r for r in runs if r.complete]
        name = row(runs[0])
        if name is not None and runs[0].method in methods and len(done) >= min_seeds:
            out[name] = _finals(done)
    return out


def few_demo_goal(
    records: Sequence[RunRecord],
    tasks: Sequence[str],
    demos: int,
    row: Callable[[RunRecord], str | None],
    *,
    min_seeds: int = GOAL_SEEDS,
) -> str:
    """The few-demo goal per task: the best R² method (``r2``, ``stir2``, ``ibrl``, any recipe) at or above
    the best BC-alone row + 0.20 and the best ``rlpd`` row, means over the finished seeds.

    Note:
        ``row(record)`` names a run's row, or None for runs of other demo counts and budgets. Each cell
        is a family's best row by mean final success with every seed's final. Only finished runs count
        (an unfinished run's last evaluation is not its final score), and only rows with ``min_seeds``
        of them (a family without one: "–", the verdict "not measured"). Where BC alone is above 0.80
        no success rate can meet the goal, and the verdict says so.

    Example:
        >>> def rec(method, row, seed, rate, complete=True):
        ...     curve = [{"step": "0", "success_rate": "0"}, {"step": "25000", "success_rate": str(rate)}]
        ...     return RunRecord("x", "box-close", method, seed, {}, curve, complete, row=row)
        >>> runs = [rec("bconly", "bconly", 0, 0.3), rec("rlpd", "rlpd-rel", 0, 0.0), rec("stir2", "stir2-rel", 0, 0.5),
        ...         rec("stir2", "stir2-rel", 1, 0.6), rec("r2", "r2-rel-ln", 0, 0.9, complete=False)]
        >>> print(few_demo_goal(runs, ["box-close"], 3, run_label, min_seeds=1))
        | task (3 demos, 25k) | BC alone | rlpd | best R² method | ≥ BC alone + .20 and ≥ rlpd |
        |---|---|---|---|---|
        | box-close | .30 `bconly` [.30] | .00 `rlpd-rel` [.00] | .55 `stir2-rel` [.50 .60] | met |
    """
    by = group_records([r for r in records if r.task in tasks and row(r) is not None])
    budget = max((r.steps[-1] for runs in by.values() for rs in runs.values() for r in rs), default=0)
    header = [
        f"task ({demos} demos, {budget // 1000}k)",
        *GOAL_FAMILIES,
        f"≥ BC alone + {frac(GOAL_MARGIN)} and ≥ rlpd",
    ]
    table = []
    for task in (t for t in tasks if t in by):
        best: list[tuple[str, list[float]] | None] = []
        for methods in GOAL_FAMILIES.values():
            found = _rows(records, by, task, methods, min_seeds, row)
            best.append(max(found.items(), key=lambda kv: float(np.mean(kv[1]))) if found else None)
        bc, rl, r2 = best
        unmeasured = "not measured" + (f" on {min_seeds} seeds" if min_seeds > 1 else "")
        if bc is not None and np.mean(bc[1]) + GOAL_MARGIN > 1.0 + _EPS:
            verdict = f"not met: out of reach, BC alone + {frac(GOAL_MARGIN)} > 1"
        elif bc is None or rl is None or r2 is None:
            verdict = unmeasured
        else:
            r2_mean = float(np.mean(r2[1]))
            met = r2_mean >= np.mean(bc[1]) + GOAL_MARGIN - _EPS and r2_mean >= np.mean(rl[1])
            verdict = "met" if met else "not met"
        table.append([task, *(_cell(b) for b in best), verdict])
    return markdown_table(header, table)


def paper_row_goal(records: Sequence[RunRecord], tasks: Sequence[str], *, min_seeds: int = GOAL_SEEDS) -> str:
    """Plain SAC-R² (method ``r2``, any recipe) at or above the paper's SAC-R² final success, per task.

    Note:
        Columns: the paper's cell; the ``r2`` row (the paper's settings); the best ``r2`` row by mean
        final success among those with ``min_seeds`` finished seeds; the verdict for the best row
        (its mean at or above the paper's final) and whether every seed is.

    Example:
        >>> def rec(row, seed, rate):
        ...     curve = [{"step": "0", "success_rate": "0"}, {"step": "25000", "success_rate": str(rate)}]
        ...     return RunRecord("x", "metaworld/reach-v3", "r2", seed, {}, curve, True, row=row)
        >>> runs = [rec("r2", s, 0.1) for s in range(3)] + [rec("r2-rel", s, v) for s, v in enumerate([.8, 1, 1])]
        >>> print(paper_row_goal(runs, ["metaworld/reach-v3"]).splitlines()[-1])
        | metaworld/reach-v3 | .90 | .10 `r2` [.10 .10 .10] | .93 `r2-rel` [.80 1.00 1.00] | met (2 of 3 seeds) |
    """
    from r2wrap.bench.paper import PAPER_TABLE1

    by = group_records(records)
    table = []
    for task in (t for t in tasks if t in by):
        paper = PAPER_TABLE1.get(task, {}).get("r2")
        found = _rows(records, by, task, ("r2",), min_seeds)
        plain = ("r2", found["r2"]) if "r2" in found else None
        best = max(found.items(), key=lambda kv: float(np.mean(kv[1]))) if found else None
        if paper is None or best is None:
            verdict = "not measured"
        else:
            ok = [f >= paper[0] - _EPS for f in best[1]]
            met = float(np.mean(best[1])) >= paper[0] - _EPS
            seeds = "every seed" if all(ok) else f"{sum(ok)} of {len(ok)} seeds"
            verdict = f"met ({seeds})" if met else "not met"
        shown = "–" if paper is None else frac(paper[0])
        table.append([task, shown, _cell(plain), _cell(best), verdict])
    header = ["task", "paper's SAC-R²", "`r2` (the paper's settings)", "best `r2` row", "best row ≥ paper's"]
    return markdown_table(header, table)


def stable(steps: Sequence[int], rates: Sequence[float]) -> bool:
    """One run meets the stability goal: ≥ .95 by 10k steps, no drop over .10 after first reaching .90.

    Example:
        >>> stable([0, 2500, 5000, 7500], [0.0, 0.96, 0.9, 1.0]), stable([0, 2500, 5000], [0.0, 0.96, 0.8])
        (True, False)
        >>> stable([0, 12500], [0.0, 1.0])
        False
    """
    first = next((s for s, r in zip(steps, rates, strict=True) if r >= STABLE_LEVEL - _EPS), None)
    _, drop = stability(steps, rates)
    return first is not None and first <= STABLE_BY and drop <= STABLE_DROP + _EPS


def stability_goal(records: Sequence[RunRecord], tasks: Sequence[str], *, min_seeds: int = GOAL_SEEDS) -> str:
    """The stability goal per task: the R² rows (``r2``, ``stir2``, ``ibrl``) with ``min_seeds`` finished
    seeds or more that meet it on every seed (:func:`stable`), and the others with how many seeds do.

    Example:
        >>> def rec(row, seed, rates):
        ...     curve = [{"step": str(2500 * i), "success_rate": str(v)} for i, v in enumerate(rates)]
        ...     return RunRecord("x", "t", "stir2", seed, {}, curve, True, row=row)
        >>> runs = [rec("stir2-rel", s, [0, 1, 1]) for s in range(3)] + [rec("stir2", s, [0, 1, .5]) for s in range(3)]
        >>> print(stability_goal(runs, ["t"]).splitlines()[-1])
        | t | `stir2-rel` | `stir2` 0/3 | met |
    """
    by = group_records(records)
    table = []
    for task in (t for t in tasks if t in by):
        meets: list[str] = []
        others: list[str] = []
        for label, runs in by[task].items():
            done = [r for r in runs if r.complete]
            if runs[0].method not in R2_METHODS or len(done) < min_seeds:
                continue
            ok = sum(stable(r.steps, r.rates) for r in done)
            (meets if ok == len(done) else others).append(
                f"`{label}`" + ("" if ok == len(done) else f" {ok}/{len(done)}")
            )
        verdict = "met" if meets else "not met" if others else "not measured"
        table.append([task, ", ".join(meets) or "–", ", ".join(others) or "–", verdict])
    header = ["task", "rows that meet it on every seed", "the other R² rows (seeds that meet it)", "verdict"]
    return markdown_table(header, table)
