"""``bench report``: from a grid folder to results.csv, Table 1, curves and aggregate scores."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from r2wrap.bench.results import describe_failures, final_scores, run_table, table1
from r2wrap.bench.tables import markdown_table
from r2wrap.errors import InvalidParameterError

__all__ = ["Report", "write_report"]


@dataclass
class Report:
    """The files :func:`write_report` wrote and the numbers behind them."""

    files: list[Path] = field(default_factory=list)
    table: str = ""
    aggregates: dict[str, dict[str, float]] = field(default_factory=dict)
    improvement: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    figure2: list[dict[str, Any]] = field(default_factory=list)
    unfinished: dict[str, list[str]] = field(default_factory=dict)
    """group -> its unfinished runs, left out of ``aggregates`` and ``improvement``."""


def write_report(
    root: str | Path,
    *,
    baseline: str | None = None,
    figure2: bool = False,
    reps: int | None = None,
    echo: Callable[[str], None] | None = None,
    results_csv: str | Path | None = None,
    merge: bool = False,
) -> Report:
    """Write the report of the grid folder ``root`` into it.

    Note:
        Files: ``results.csv`` (the tidy table, one row per run and evaluation:
        :mod:`r2wrap.bench.tidy`), ``table1.md`` (final success /
        iterations to converge, mean ± std over seeds, per method and task; then every row beside the
        paper's Table 1 cell with the stability measure, :func:`r2wrap.bench.results.run_table`),
        ``curves-<task>.png``,
        ``aggregate.md`` (IQM and optimality gap over the tasks with stratified-bootstrap 95 % CIs,
        and P(improvement) of each group over ``baseline``, default the first group),
        ``aggregate.png`` and ``profiles.png``; with ``figure2``, ``figure2.png`` and ``figure2.csv``.
        ``results_csv``: the tidy table is also written there, or with ``merge`` merged into it (its
        other runs kept, those of the same name replaced), so that a results table kept elsewhere
        gains the grid's runs.

    Raises:
        InvalidParameterError: ``root`` holds no run with a curve, or an unknown ``baseline``.
    """
    from r2wrap._atomic import atomic_write_text
    from r2wrap.baselines.registry import METHODS
    from r2wrap.bench import aggregate as agg
    from r2wrap.bench import plots
    from r2wrap.bench.tidy import read_runs, write_results_csv

    echo = echo or print
    base = Path(root)
    records = read_runs(base)
    if not records:
        raise InvalidParameterError(f"`DIR` {str(root)!r} holds no run folder with a curve.csv")
    n = agg.REPS if reps is None else int(reps)
    rep = Report()
    finals = final_scores(records)
    scores, tasks, seeds_of = finals.scores, finals.tasks, finals.seeds
    rep.unfinished = finals.unfinished
    groups = list(scores)
    base_group = baseline if baseline is not None else (groups[0] if groups else "")
    if groups and base_group not in scores:  # checked before any figure is drawn
        raise InvalidParameterError(f"`--baseline` should be one of {groups}. Received {baseline!r}")

    path = base / "results.csv"
    write_results_csv(path, records)
    rep.files.append(path)
    if results_csv is not None:
        added, replaced = write_results_csv(results_csv, records, merge=merge)
        rep.files.append(Path(results_csv))
        echo(f"{results_csv}: {added} runs added, {replaced} replaced")

    rep.table = table1(records)
    status = _status(base)
    failures = describe_failures(status)
    note = (
        "Cells: final success rate / iterations to converge (environment steps; the first evaluation from "
        "which the running mean of 3 evaluations stays within 0.05 of its final value, "
        "`r2wrap.bench.iterations_to_converge`), mean ± std over seeds (population std), (seeds); "
        "`*`: a run is not finished (left out of the aggregate scores)."
    )
    every = run_table(records, order=METHODS)
    text = f"# {base.name}\n\n{rep.table}\n\n{note}\n\n## Every run, beside the paper\n\n{every}\n"
    if failures:
        text += "\nFailed runs:\n\n" + "\n".join(f"- {f}" for f in failures) + "\n"
    path = base / "table1.md"
    atomic_write_text(path, text)
    rep.files.append(path)

    rep.files += plots.plot_curves(records, base, reps=n)

    if scores:
        rep.aggregates = agg.aggregates(scores, reps=n)
        rep.improvement = agg.improvement_probabilities(scores, base_group, reps=n)
        path = base / "aggregate.md"
        atomic_write_text(path, _aggregate_md(rep, tasks, seeds_of, base_group, _left_out(finals.unfinished)))
        rep.files.append(path)
        plots.plot_aggregates(rep.aggregates, base / "aggregate.png", tasks=len(tasks))
        taus, profiles, cis = agg.performance_profiles(scores, reps=n)
        plots.plot_profiles(taus, profiles, cis, base / "profiles.png")
        rep.files += [base / "aggregate.png", base / "profiles.png"]

    if figure2:
        rep.figure2 = plots.plot_figure2(records, base / "figure2.png")
        rep.files.append(base / "figure2.png")
        path = base / "figure2.csv"
        cols = ["panel", "value", "threshold", "mean", "std", "reached", "seeds", "budget"]
        lines = [",".join(cols)] + [",".join(str(r[c]) for c in cols) for r in rep.figure2]
        atomic_write_text(path, "\n".join(lines) + "\n")
        rep.files.append(path)
    echo(text.rstrip())
    if finals.left_out:
        echo(f"\n{_left_out(finals.unfinished)}")
    for f in rep.files:
        echo(f"wrote {f}")
    return rep


def _status(base: Path) -> dict[str, Any]:
    try:
        data = json.loads((base / "bench-status.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _left_out(unfinished: dict[str, list[str]]) -> str:
    """The sentence that says which unfinished runs the aggregate scores leave out."""
    names = [n for group in unfinished.values() for n in group]
    if not names:
        return "Unfinished runs left out: none."
    return f"Unfinished runs left out of the aggregate scores: {len(names)} ({', '.join(names)})."


def _aggregate_md(rep: Report, tasks: list[str], seeds_of: dict[str, list[int]], baseline: str, left_out: str) -> str:
    lines = [
        f"# Aggregate scores over {len(tasks)} task(s): {', '.join(tasks)}",
        "",
        "Final success rate of each finished run; 95 % stratified-bootstrap CIs (rliable). " + left_out,
        "",
    ]
    header = ["method", "runs per task", "unfinished, left out", "IQM [95 % CI]", "optimality gap [95 % CI]"]
    rows = []
    for g, a in rep.aggregates.items():
        p = rep.improvement.get(g)
        pi = f"{p[0]:.2f} [{p[1]:.2f}, {p[2]:.2f}]" if p else "–"
        iqm = f"{a['iqm']:.3f} [{a['iqm_low']:.3f}, {a['iqm_high']:.3f}]"
        gap = f"{a['optimality_gap']:.3f} [{a['optimality_gap_low']:.3f}, {a['optimality_gap_high']:.3f}]"
        rows.append([g, len(seeds_of[g]), len(rep.unfinished.get(g, [])), iqm, gap, pi])
    return "\n".join([*lines, markdown_table([*header, f"P(better than {baseline}) [95 % CI]"], rows)]) + "\n"
