"""The runs of a grid folder read back, and the Table 1 cells computed from them.

Everything here is plain numpy and csv, so the table can be checked by hand (see the tests).
"""

from __future__ import annotations

import csv
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap._validate import check_int, check_number
from r2wrap.bench.tables import markdown_table
from r2wrap.errors import InvalidParameterError

__all__ = [
    "CONVERGE_TOL",
    "CONVERGE_WINDOW",
    "CURVE_COLUMNS",
    "TIMING_COLUMNS",
    "FinalScores",
    "RunRecord",
    "collect_runs",
    "final_scores",
    "glance_table",
    "iterations_to_converge",
    "run_label",
    "run_table",
    "stability",
    "steps_to_threshold",
    "table1",
    "train_success",
]

#: The running mean over this many evaluations defines convergence ...
CONVERGE_WINDOW = 3
#: ... and it must stay within this of where it ends.
CONVERGE_TOL = 0.05
#: The columns of a run's ``curve.csv``, one row per evaluation (``r2wrap.training``'s evaluation).
CURVE_COLUMNS: tuple[str, ...] = ("step", "success_rate", "successes", "episodes", "ci_low", "ci_high")
CURVE_COLUMNS += ("mean_return", "mean_length", "bonus", "zeta", "eval_seconds", "train_success")
#: Columns that measure time, so differ between two executions of the same runs.
TIMING_COLUMNS: tuple[str, ...] = ("eval_seconds", "wall_time_s")


def iterations_to_converge(
    steps: Sequence[float], rates: Sequence[float], window: int = CONVERGE_WINDOW, tol: float = CONVERGE_TOL
) -> int:
    """The step from which a learning curve has converged: Table 1's "iterations to converge".

    Note:
        With m_i the running mean of the success rates at evaluations i-window+1 .. i (fewer at the
        start) and m_end its value at the last evaluation, the result is the step of the first
        evaluation i such that \\|m_j − m_end\\| ≤ ``tol`` for every j ≥ i: from there on the smoothed
        curve stays within ``tol`` of where it ends. It always exists (the last evaluation
        qualifies), so a run that never settles converges at its last evaluation. Steps are
        environment steps (gradient updates for ``bconly``).

    Example:
        >>> iterations_to_converge([0, 1000, 2000, 3000, 4000, 5000, 6000], [0, .2, .6, .9, 1, .9, 1])
        5000
        >>> iterations_to_converge([0, 2500, 5000], [1.0, 1.0, 0.98])
        0
        >>> iterations_to_converge([0, 2500], [0.5])
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `steps` and `rates` should have the same length >= 1. Received 2 and 1

    Args:
        steps: the evaluation steps, increasing.
        rates: the success rate at each.
        window: evaluations in the running mean (>= 1).
        tol: how far from the final running mean counts as converged (>= 0).

    Raises:
        InvalidParameterError: empty or unequal lengths, ``window`` < 1, or ``tol`` < 0.
    """
    s, r = np.asarray(steps, dtype=float), np.asarray(rates, dtype=float)
    if s.ndim != 1 or s.shape != r.shape or s.size == 0:
        raise InvalidParameterError(
            f"`steps` and `rates` should have the same length >= 1. Received {s.size} and {r.size}"
        )
    check_int("window", window)
    check_number("tol", tol)
    csum = np.concatenate([[0.0], np.cumsum(r)])
    idx = np.arange(r.size)
    lo = np.maximum(0, idx - window + 1)
    mean = (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)
    off = np.abs(mean - mean[-1]) > tol + 1e-12
    # the first index after the last one that is off
    first = int(np.flatnonzero(off)[-1]) + 1 if off.any() else 0
    return int(s[first])


def steps_to_threshold(steps: Sequence[float], rates: Sequence[float], threshold: float) -> int | None:
    """The first evaluation step whose success rate reaches ``threshold`` (None: never), Figure 2's y.

    Example:
        >>> steps_to_threshold([0, 1000, 2000], [0.1, 0.6, 0.95], 0.5), steps_to_threshold([0, 1000], [0, .4], .5)
        (1000, None)
    """
    for step, rate in zip(steps, rates, strict=True):
        if rate >= threshold - 1e-12:
            return int(step)
    return None


def stability(steps: Sequence[float], rates: Sequence[float], level: float = 0.90) -> tuple[int | None, float]:
    """The stability measure of one run: the first step at ``level`` or above, and the largest
    drop between consecutive evaluations from there on (0.0 if none; ``(None, nan)`` if never reached).

    Example:
        >>> stability([0, 1, 2, 3, 4], [0.0, 0.92, 1.0, 0.34, 0.5])
        (1, 0.66)
        >>> stability([0, 1], [0.0, 0.5])
        (None, nan)
    """
    first = next((i for i, r in enumerate(rates) if r >= level - 1e-12), None)
    if first is None:
        return None, float("nan")
    drops = [a - b for a, b in itertools.pairwise(rates[first:])]
    return int(steps[first]), round(max([0.0, *drops]), 4)


@dataclass
class RunRecord:
    """One run of a grid, read back from its folder or from a tidy ``results.csv``.

    Attributes:
        name: the run folder, relative to the grid's folder.
        task, method, seed: what ran.
        settings: the grid's swept settings (the values the run's name gives).
        curve: ``curve.csv``'s rows, values as written.
        complete: the run reached its budget.
        row: the row's name when it is not the method's (a labelled recipe: ``r2-rel-ln``).
        info: the run's other columns of the tidy table (:mod:`r2wrap.bench.tidy`), as text.
    """

    name: str
    task: str
    method: str
    seed: int
    settings: dict[str, Any]
    curve: list[dict[str, str]] = field(default_factory=list)
    complete: bool = False
    row: str = ""
    info: dict[str, str] = field(default_factory=dict)

    @property
    def steps(self) -> list[int]:
        """The evaluation steps."""
        return [int(float(r["step"])) for r in self.curve]

    @property
    def rates(self) -> list[float]:
        """The success rate at each evaluation."""
        return [float(r["success_rate"]) for r in self.curve]

    @property
    def group(self) -> str:
        """The row (the method, or a labelled recipe) and its swept settings: one line of a table or plot."""
        extra = " ".join(f"{k}={_fmt(v)}" for k, v in self.settings.items())
        base = self.row or self.method
        return f"{base} {extra}" if extra else base

    @property
    def tagged(self) -> bool:
        """True for a run with swept settings or a labelled recipe: not its method's plain row."""
        return bool(self.settings) or self.row not in ("", self.method)


def _fmt(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def collect_runs(root: str | Path) -> tuple[list[RunRecord], list[str]]:
    """The runs under ``root`` with a ``curve.csv``, and the swept settings' names.

    Note:
        A grid folder written by ``bench run`` lists its runs in ``bench.json``; any other folder of
        run folders (``r2wrap compare``'s, or ``r2wrap train`` runs gathered by hand) is searched for
        ``config.yaml`` files and read without swept settings.

    Raises:
        InvalidParameterError: ``root`` is not a folder.
    """
    base = Path(root)
    if not base.is_dir():
        raise InvalidParameterError(f"`DIR` {str(root)!r} is not a folder")
    index = base / "bench.json"
    if index.is_file():
        data = json.loads(index.read_text())
        entries = list(data["runs"])
        swept = list(data.get("swept", []))
    else:
        entries, swept = _discover(base), []
    records = []
    for e in entries:
        folder = base / e["name"]
        rec = RunRecord(e["name"], e["task"], e["method"], int(e["seed"]), dict(e.get("settings") or {}))
        rec.row = str(e.get("row") or "")
        try:
            with open(folder / "curve.csv") as f:
                rec.curve = list(csv.DictReader(f))
        except OSError:
            continue
        try:
            summary = json.loads((folder / "summary.json").read_text())
            rec.complete = bool(summary.get("complete"))
        except (OSError, ValueError):
            rec.complete = False
        if rec.curve:
            records.append(rec)
    return records, swept


def _discover(base: Path) -> list[dict[str, Any]]:
    from r2wrap.training.config import load_yaml

    out = []
    for cfg in sorted(base.rglob("config.yaml")):
        options = load_yaml(cfg).get("options", {})
        if "task" not in options:
            continue
        method, seed = str(options.get("method", "?")), int(options.get("seed", 0))
        entry = {"name": str(cfg.parent.relative_to(base)), "task": options["task"], "method": method, "seed": seed}
        # `<method>-<tag>-seed<N>` (a labelled recipe): the folder's name less the seed names its own row
        folder = cfg.parent.name
        head, tail = f"{method}-", f"-seed{seed}"
        if folder.startswith(head) and folder.endswith(tail) and len(folder) > len(head) + len(tail):
            entry["row"] = folder[: -len(tail)]
        out.append(entry)
    return out


def _groups(records: Sequence[RunRecord]) -> dict[tuple[str, str], list[RunRecord]]:
    out: dict[tuple[str, str], list[RunRecord]] = {}
    for rec in records:
        out.setdefault((rec.group, rec.task), []).append(rec)
    return out


def table1(records: Sequence[RunRecord], *, decimals: int = 2) -> str:
    """A Markdown table in the paper's Table 1 form: final success / iterations to converge.

    Note:
        One row per method (and swept settings), one column per task; each cell is the mean ± std
        over seeds (population std, as ``r2wrap compare``) of the last evaluation's success rate,
        then of :func:`iterations_to_converge`, then the number of seeds. Incomplete runs are
        marked with ``*`` (their last evaluation is not at the budget).

    Example:
        >>> recs = [RunRecord("a", "t", "r2", s, {}, [{"step": "0", "success_rate": "0"},
        ...         {"step": "1000", "success_rate": str(v)}], True) for s, v in enumerate([1.0, 0.5])]
        >>> print(table1(recs))
        | method | t |
        |---|---|
        | r2 | 0.75 ± 0.25 / 1000 ± 0 (2) |
    """
    tasks = list(dict.fromkeys(r.task for r in records))
    groups = list(dict.fromkeys(r.group for r in records))
    cells = _groups(records)
    table = []
    for g in groups:
        row = [g]
        for t in tasks:
            runs = cells.get((g, t), [])
            if not runs:
                row.append("–")
                continue
            finals = np.array([r.rates[-1] for r in runs])
            iters = np.array([iterations_to_converge(r.steps, r.rates) for r in runs], dtype=float)
            star = "" if all(r.complete for r in runs) else "*"
            row.append(
                f"{finals.mean():.{decimals}f} ± {finals.std():.{decimals}f} / "
                f"{iters.mean():.0f} ± {iters.std():.0f} ({len(runs)}){star}"
            )
        table.append(row)
    return markdown_table(["method", *tasks], table)


@dataclass(frozen=True)
class FinalScores:
    """The score matrices of :func:`final_scores` and what was left out of them.

    Attributes:
        scores: group -> final success rates, array (seeds × tasks).
        tasks: the tasks (columns), those every group has.
        seeds: group -> the seeds (rows).
        unfinished: group -> the names of its unfinished runs, left out.
    """

    scores: dict[str, np.ndarray]
    tasks: list[str]
    seeds: dict[str, list[int]]
    unfinished: dict[str, list[str]] = field(default_factory=dict)

    @property
    def left_out(self) -> int:
        """How many unfinished runs were left out."""
        return sum(len(names) for names in self.unfinished.values())


def final_scores(records: Sequence[RunRecord]) -> FinalScores:
    """Final success rates as rliable's score matrices: group -> array (seeds × tasks).

    Note:
        An unfinished run (``complete`` False) is left out: its last evaluation is not a final score,
        and counting it would pull the aggregates towards where training stopped. Then only tasks
        every group has, and for each group only the seeds it finished on every one of them, enter
        (rliable needs full matrices); the returned seeds say which, ``unfinished`` which runs were
        left out.

    Example:
        >>> curve = lambda v: [{"step": "0", "success_rate": "0"}, {"step": "1000", "success_rate": str(v)}]
        >>> recs = [RunRecord(f"t/r2-seed{s}", "t", "r2", s, {}, curve(v), s < 2) for s, v in enumerate([1, 1, 0])]
        >>> fs = final_scores(recs)
        >>> fs.scores["r2"].tolist(), fs.seeds, fs.left_out, fs.unfinished
        ([[1.0], [1.0]], {'r2': [0, 1]}, 1, {'r2': ['t/r2-seed2']})
    """
    unfinished: dict[str, list[str]] = {}
    for r in records:
        if not r.complete:
            unfinished.setdefault(r.group, []).append(r.name)
    finished = [r for r in records if r.complete]
    tasks = [t for t in dict.fromkeys(r.task for r in finished)]
    by: dict[str, dict[str, dict[int, float]]] = {}
    for r in finished:
        by.setdefault(r.group, {}).setdefault(r.task, {})[r.seed] = r.rates[-1]
    common = [t for t in tasks if all(t in per_task for per_task in by.values())]
    scores, seeds_of = {}, {}
    for g, per_task in by.items():
        seeds = sorted(set.intersection(*(set(per_task[t]) for t in common))) if common else []
        if seeds:
            scores[g] = np.array([[per_task[t][s] for t in common] for s in seeds], dtype=float)
            seeds_of[g] = seeds
    return FinalScores(scores, common, seeds_of, unfinished)


def curve_matrix(runs: Sequence[RunRecord]) -> tuple[list[int], np.ndarray]:
    """The evaluation steps all ``runs`` share and their success rates, array (runs × steps)."""
    common = sorted(set.intersection(*(set(r.steps) for r in runs)))
    rows = [[dict(zip(r.steps, r.rates, strict=True))[s] for s in common] for r in runs]
    return common, np.array(rows, dtype=float).reshape(len(runs), len(common))


def group_records(records: Sequence[RunRecord]) -> dict[str, dict[str, list[RunRecord]]]:
    """task -> row label (:func:`run_label`) -> runs (seeds), in first-appearance order."""
    out: dict[str, dict[str, list[RunRecord]]] = {}
    for r in records:
        out.setdefault(r.task, {}).setdefault(run_label(r), []).append(r)
    return out


def describe_failures(status: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """One line per failed run of a ``bench-status.json``."""
    return [f"{name}: {s.get('error')}" for name, s in status.items() if s.get("state") == "failed"]


def run_label(record: RunRecord) -> str:
    """A run's row name: the method, a labelled recipe (``stir2-ln-q10``), then any swept settings.

    Example:
        >>> run_label(RunRecord("t/stir2-ln-q10-seed0", "t", "stir2", 0, {}, row="stir2-ln-q10"))
        'stir2-ln-q10'
        >>> run_label(RunRecord("t/r2-horizon5-seed0", "t", "r2", 0, {"horizon": 5}))
        'r2 horizon=5'
    """
    return record.group


def _ordered(
    records: Sequence[RunRecord], order: Sequence[str], tasks: Sequence[str] = ()
) -> dict[str, dict[str, list[RunRecord]]]:
    """task -> row label -> runs: the tasks in ``tasks`` (then the others), the methods in ``order`` (then
    the others), each method's plain row before its tagged recipes."""
    out = group_records(records)

    def key(item: tuple[str, list[RunRecord]]) -> tuple[int, int, str]:
        label, runs = item
        m = runs[0].method
        return (list(order).index(m) if m in order else len(order), label != m, label)

    def task_key(t: str) -> int:
        return list(tasks).index(t) if t in tasks else len(tasks)

    return {t: dict(sorted(out[t].items(), key=key)) for t in sorted(out, key=task_key)}


def _k(step: float) -> str:
    return f"{step / 1000:.3g}k"


def train_success(record: RunRecord) -> float | None:
    """The training episodes' success at a run's last evaluation: ``curve.csv``'s ``train_success``
    (every method, runs since it was added), else R²'s ζ (``zeta``), else None.

    Example:
        >>> train_success(RunRecord("a", "t", "r2", 0, {}, [{"step": "0", "success_rate": "0", "zeta": "0.4"}]))
        0.4
    """
    last = record.curve[-1] if record.curve else {}
    for key in ("train_success", "zeta"):
        value = last.get(key)
        if value not in (None, ""):
            return float(value)
    return None


def run_table(
    records: Sequence[RunRecord],
    *,
    order: Sequence[str] = (),
    tasks: Sequence[str] = (),
    level: float = 0.90,
    commits: bool = False,
) -> str:
    """Every row of a grid (tagged recipes included) with the paper's cell and the stability measure.

    Note:
        Columns: final success mean ± std over seeds / mean :func:`iterations_to_converge` (seeds); the
        mean of the last 3 evaluations; the training episodes' success at the end (:func:`train_success`,
        mean over the seeds that have it, "–" if none); the paper's Table 1 cell
        (:func:`r2wrap.bench.paper.paper_cell`, plain methods only); each seed's final; and each seed's
        :func:`stability` (the first step at ``level`` and the largest drop after it). ``*`` marks a row
        with an unfinished run. With ``commits``, a last column names the commits its runs ran at
        (the tidy table's ``commit``, in ``info``).

    Example:
        >>> curve = [{"step": str(s), "success_rate": str(v)} for s, v in [(0, 0), (2500, .95), (5000, .8)]]
        >>> print(run_table([RunRecord("a", "metaworld/reach-v3", "r2", 0, {}, curve, True)]).splitlines()[-1])
        | metaworld/reach-v3 | `r2` | 0.80 / 5k (n=1) | 0.58 | – | 0.90 / 25k | 0.80 | 2.5k / 0.15 |
    """
    from r2wrap.bench.paper import paper_cell

    header = ["task", "method", "final ± std / converge (seeds)", "last-3 mean", "training success", "paper"]
    header += [
        "per-seed final",
        f"per seed: first ≥ {level:.2f} / largest drop after",
        *(["ran at"] if commits else []),
    ]
    table = []
    for task, rows in _ordered(records, order, tasks).items():
        for label, runs in rows.items():
            finals = np.array([r.rates[-1] for r in runs])
            conv = float(np.mean([iterations_to_converge(r.steps, r.rates) for r in runs]))
            spread = f" ± {finals.std():.2f}" if len(runs) > 1 else ""
            star = "" if all(r.complete for r in runs) else "*"
            last3 = np.mean([np.mean(r.rates[-3:]) for r in runs])
            paper = paper_cell(task, label) if label == runs[0].method else "–"
            trained = [t for t in (train_success(r) for r in runs) if t is not None]
            train_txt = (
                f"{np.mean(trained):.2f}" + (f" ({len(trained)})" if len(trained) < len(runs) else "")
                if trained
                else "–"
            )
            cells = []
            for r in runs:
                at, drop = stability(r.steps, r.rates, level)
                cells.append("never" if at is None else f"{_k(at)} / {drop:.2f}")
            final = f"{finals.mean():.2f}{spread} / {_k(conv)} (n={len(runs)}){star}"
            row = [task, f"`{label}`", final, f"{last3:.2f}", train_txt, paper, ", ".join(f"{f:.2f}" for f in finals)]
            table.append([*row, ", ".join(cells), *([_commits(runs)] if commits else [])])
    return markdown_table(header, table)


def _commits(runs: Sequence[RunRecord]) -> str:
    """The short commits of ``runs``, each once, in the order of the runs ("?" for a run that names none)."""
    return ", ".join(f"`{c[:7]}`" if c != "?" else c for c in dict.fromkeys(r.info.get("commit") or "?" for r in runs))


def _plain_row(record: RunRecord) -> str | None:
    """The glance table's default row: the method, for a run without settings or a recipe's label."""
    return None if record.tagged else run_label(record)


def glance_table(
    records: Sequence[RunRecord],
    *,
    order: Sequence[str] = (),
    tasks: Sequence[str] = (),
    row: Callable[[RunRecord], str | None] | None = None,
    header: str = "method",
) -> str:
    """One row per method (tagged recipes left out), one column per task with its budget: the mean
    final success rate over seeds and the number of seeds.

    Note:
        ``row(record)`` names a run's row, or returns None to leave it out (default: the method, for
        runs without settings). Rows follow ``order``, then the others by name; the columns ``tasks``,
        then the others in first-appearance order. ``*`` marks a cell with an unfinished run.

    Example:
        >>> curve = [{"step": "0", "success_rate": "0"}, {"step": "15000", "success_rate": "0.5"}]
        >>> print(glance_table([RunRecord("a", "t", "r2", s, {}, curve, True) for s in (0, 1)]))
        | method | t (15k) |
        |---|---|
        | `r2` | 0.50 (2) |
        >>> tagged = RunRecord("b", "t", "r2", 0, {}, curve, True, row="r2-x")
        >>> print(glance_table([tagged], row=run_label, header="recipe"))
        | recipe | t (15k) |
        |---|---|
        | `r2-x` | 0.50 (1) |
    """
    name_of = row if row is not None else _plain_row
    by: dict[str, dict[str, list[RunRecord]]] = {}
    for r in records:
        if (name := name_of(r)) is not None:
            by.setdefault(r.task, {}).setdefault(name, []).append(r)
    cols = sorted(by, key=lambda t: list(tasks).index(t) if t in tasks else len(tasks))
    names = sorted(
        {n for t in cols for n in by[t]}, key=lambda m: (list(order).index(m) if m in order else len(order), m)
    )
    budget = {t: max(r.steps[-1] for runs in by[t].values() for r in runs) for t in cols}
    table = []
    for m in names:
        cells = []
        for t in cols:
            runs = by[t].get(m)
            star = "" if all(r.complete for r in runs or ()) else "*"
            cells.append(f"{np.mean([r.rates[-1] for r in runs]):.2f} ({len(runs)}){star}" if runs else "–")
        table.append([f"`{m}`", *cells])
    return markdown_table([header, *(f"{t} ({_k(budget[t])})" for t in cols)], table)
