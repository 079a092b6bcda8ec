"""Learning results as one tidy table: a row per evaluation of every run, with what the run trained with.

The table (``results.csv``) has one row per evaluation; the run's own columns repeat on each of its
rows, so any subset (a task, a recipe, a commit) is a filter and any figure a group-by:

- ``run`` (the run folder, relative to the grid's folder), ``task``, ``row`` (the row of the tables:
  the method, or a labelled recipe such as ``r2-rel-ln``), ``method``, ``seed``;
- ``commit``: the commit whose code ran it (the run folder's ``source.txt``);
- ``budget`` (the run's steps) and the settings that tell rows apart, resolved: ``demos``,
  ``demo_episodes`` (empty: all), ``relative_features``, ``critic_layer_norm``, ``n_critics``,
  ``learning_rate``, ``lambda_bc``, ``cql_weight``, ``bc_updates`` (empty where the method has no
  such setting);
- ``swept``: the grid's swept settings as JSON (what the run's name gives; ``{}`` for a labelled
  recipe); ``settings``: every setting the run gave beyond its method's defaults, as JSON, spelt as
  a grid file spells them (``critic_layer_norm``, ``env.relative_features``, ``demo_episodes``);
- the evaluation, as ``curve.csv`` wrote it (:data:`r2wrap.bench.results.CURVE_COLUMNS`: ``step``,
  ``success_rate``, ``successes``, ``episodes``, ``ci_low``, ``ci_high`` (its 95 % interval),
  ``mean_return``, ``mean_length``, ``bonus``, ``zeta``, ``eval_seconds``, ``train_success``; empty
  where the run's code did not record it);
- ``complete`` (1: the run reached its budget), ``wall_time_s`` and ``versions`` (the run's
  Python packages).

``python -m r2wrap.bench.tidy RUNS... --out results.csv [--merge]`` writes it from folders of run
folders; :func:`read_results_csv` reads it back as :class:`~r2wrap.bench.results.RunRecord`\\ s, so the
tables and figures need only the CSV.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import re
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from r2wrap.bench.results import CURVE_COLUMNS, RunRecord, collect_runs
from r2wrap.errors import InvalidParameterError

__all__ = [
    "KEY_SETTINGS",
    "RUN_COLUMNS",
    "TIDY_COLUMNS",
    "code_commit",
    "main",
    "read_grid_csv",
    "read_results_csv",
    "read_runs",
    "tidy_text",
    "write_results_csv",
]

#: The settings with a column of their own (resolved: the method's default where the run gave none).
KEY_SETTINGS: tuple[str, ...] = (
    "demo_episodes",
    "relative_features",
    "critic_layer_norm",
    "n_critics",
    "learning_rate",
    "lambda_bc",
    "cql_weight",
    "bc_updates",
)
#: The columns that belong to the run, repeated on each of its evaluations.
RUN_COLUMNS: tuple[str, ...] = ("run", "task", "row", "method", "seed", "commit", "budget", "demos")
RUN_COLUMNS += (*KEY_SETTINGS, "swept", "settings")
_TAIL: tuple[str, ...] = ("complete", "wall_time_s", "versions")
#: Every column of the tidy ``results.csv``, in order.
TIDY_COLUMNS: tuple[str, ...] = (*RUN_COLUMNS, *CURVE_COLUMNS, *_TAIL)
_HEX = re.compile(r"\b[0-9a-f]{7,40}\b")


# ---------------------------------------------------------------------------------------------- folders
def read_runs(root: str | Path, *, commit: str | None = None) -> list[RunRecord]:
    """The runs under ``root`` (a grid folder or any folder of run folders) with their tidy columns.

    Note:
        Each record's ``info`` holds its run columns, read from the run folder's ``config.yaml``,
        ``summary.json`` and ``source.txt`` (the commit: its first line's hash, ``+dirty`` when it
        says the code had uncommitted changes); ``commit`` replaces the commit of runs whose folder
        names none.

    Raises:
        InvalidParameterError: ``root`` is not a folder.
    """
    base = Path(root)
    records, _ = collect_runs(base)
    for rec in records:
        rec.info = run_columns(rec, base / rec.name, commit=commit)
    return records


def run_columns(record: RunRecord, folder: Path | None = None, *, commit: str | None = None) -> dict[str, str]:
    """The tidy run columns of one run (``run`` ... ``settings``, ``wall_time_s``, ``versions``), from its
    folder's files when ``folder`` is given."""
    from r2wrap.training.config import load_yaml

    config: dict[str, Any] = {}
    summary: dict[str, Any] = {}
    if folder is not None and (folder / "config.yaml").is_file():
        config = load_yaml(folder / "config.yaml")
    if folder is not None:
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            summary = {}
    options = dict(config.get("options") or {})
    resolved = dict(config.get("resolved_hyper") or {})
    hyper = dict(options.get("hyper") or {})
    env = dict(options.get("env_options") or {})
    out = {
        "run": record.name,
        "task": record.task,
        "row": record.row or record.method,
        "method": record.method,
        "seed": str(record.seed),
        "commit": (_source_commit(folder / "source.txt") if folder is not None else "") or commit or "",
        "budget": _cell(options.get("steps", summary.get("steps"))),
        "demos": _cell(options.get("demos")),
        "demo_episodes": _cell(options.get("demo_episodes")),
        "relative_features": _cell(bool(env.get("relative_features", False))),
    }
    for key in KEY_SETTINGS[2:]:
        out[key] = _cell(resolved.get(key, hyper.get(key)))
    out["swept"] = json.dumps(record.settings, separators=(",", ":"), default=str)  # the run name's order
    out["settings"] = _json(given_settings(record.task, record.method, options))
    out["wall_time_s"] = _cell(summary.get("wall_time_s"))
    versions = summary.get("versions") or {}
    out["versions"] = " ".join(f"{k}={v}" for k, v in sorted(versions.items())) if isinstance(versions, dict) else ""
    return out


def given_settings(task: str, method: str, options: dict[str, Any]) -> dict[str, Any]:
    """What a run's options set beyond its method's defaults, spelt as a grid file spells it.

    Example:
        >>> given_settings("metaworld/reach-v3", "r2", {"demos": "r2wrap/metaworld-reach-v3/expert-v0",
        ...     "demo_episodes": 3, "hyper": {"critic_layer_norm": True}, "env_options": {"relative_features": True}})
        {'critic_layer_norm': True, 'demo_episodes': 3, 'env.relative_features': True}
        >>> given_settings("metaworld/reach-v3", "r2", {"demos": "r2wrap/metaworld-reach-v3/expert-v1"})
        {'demos': 'r2wrap/metaworld-reach-v3/expert-v1'}
    """
    out: dict[str, Any] = {}
    if options.get("recipe") is not None:
        out["recipe"] = options["recipe"]
    if options.get("demo_episodes") is not None:
        out["demo_episodes"] = options["demo_episodes"]
    if "demos" in options and options["demos"] != _default_demos(task, method):
        out["demos"] = options["demos"]
    for key, value in (options.get("hyper") or {}).items():
        out[key] = value
    for key, value in (options.get("env_options") or {}).items():
        out[f"env.{key}"] = value
    return dict(sorted(out.items()))


def _default_demos(task: str, method: str) -> str | None:
    """The demos a grid's ``demos: auto`` gives: the task's shipped expert dataset, none for ``sac``."""
    if method == "sac":
        return None
    from r2wrap.datasets.ids import dataset_id

    try:
        return dataset_id(task)
    except InvalidParameterError:
        return None


def _source_commit(path: Path) -> str:
    """The commit named on the first line of a run's ``source.txt`` ('' when none)."""
    try:
        first = path.read_text().splitlines()[0]
    except (OSError, IndexError):
        return ""
    found = _HEX.search(first)
    if not found:
        return ""
    return found.group(0) + ("+dirty" if "uncommitted" in first else "")


def code_commit() -> str:
    """The commit of the r2wrap being imported (``+dirty`` with uncommitted changes in ``r2wrap/``),
    or ``r2wrap <version>`` outside a git checkout."""
    import r2wrap

    pkg = Path(r2wrap.__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "-C", str(pkg), "rev-parse", "HEAD"], capture_output=True, text=True, check=True, timeout=30
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(pkg), "status", "--porcelain", "--untracked-files=no", "--", "."],
            capture_output=True,
            text=True,
            timeout=30,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return f"r2wrap {r2wrap.__version__}"
    return head + ("+dirty" if dirty else "") if _HEX.fullmatch(head) else f"r2wrap {r2wrap.__version__}"


def _cell(value: Any) -> str:
    """A scalar as the table writes it: JSON's spelling (``true``, ``0.001``), '' for None."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return json.dumps(value)


def _json(value: dict[str, Any]) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


# ---------------------------------------------------------------------------------------------- the table
def tidy_text(records: Iterable[RunRecord]) -> str:
    """The tidy table of ``records`` as CSV text, sorted by run name, each run's evaluations in order.

    Raises:
        InvalidParameterError: a curve has a column the table has no place for (it would be lost).
    """
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=TIDY_COLUMNS, lineterminator="\n")
    w.writeheader()
    for rec in sorted(records, key=lambda r: r.name):
        info = rec.info or run_columns(rec)
        unknown = sorted({k for point in rec.curve for k in point} - set(CURVE_COLUMNS))
        if unknown:
            raise InvalidParameterError(
                f"the curve of run {rec.name!r} has column(s) {unknown} that the tidy table does not hold; "
                f"known: {', '.join(CURVE_COLUMNS)}"
            )
        for point in rec.curve:
            row = {k: info.get(k, "") for k in RUN_COLUMNS}
            row.update({k: point.get(k) or "" for k in CURVE_COLUMNS})
            row.update(complete=str(int(rec.complete)), wall_time_s=info.get("wall_time_s", ""))
            row["versions"] = info.get("versions", "")
            w.writerow(row)
    return buf.getvalue()


def read_results_csv(path: str | Path) -> list[RunRecord]:
    """The runs of a tidy ``results.csv``, in the file's order, each with its evaluations.

    Raises:
        InvalidParameterError: the file is missing or lacks a column of :data:`TIDY_COLUMNS`.
    """
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            missing = [c for c in TIDY_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise InvalidParameterError(
                    f"the results table {str(path)!r} is not a tidy one: it lacks the column(s) {missing}"
                )
            rows = list(reader)
    except OSError as exc:
        raise InvalidParameterError(f"the results table {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    records: dict[str, RunRecord] = {}
    for row in rows:
        rec = records.get(row["run"])
        if rec is None:
            rec = RunRecord(
                row["run"],
                row["task"],
                row["method"],
                int(row["seed"]),
                json.loads(row["swept"] or "{}"),
                complete=row["complete"] == "1",
                row="" if row["row"] == row["method"] else row["row"],
                info={k: row[k] for k in (*RUN_COLUMNS, "wall_time_s", "versions")},
            )
            records[row["run"]] = rec
        rec.curve.append({k: row[k] for k in CURVE_COLUMNS})
    return list(records.values())


def write_results_csv(path: str | Path, records: Sequence[RunRecord], *, merge: bool = False) -> tuple[int, int]:
    """Write ``records`` as a tidy ``results.csv`` at ``path``; returns (runs added, runs replaced).

    Note:
        With ``merge``, the runs already in the file stay, but for those of the same ``run`` name,
        which ``records`` replace (a run trained again, or further); without it the file holds
        ``records`` only.
    """
    from r2wrap._atomic import atomic_write_text

    target = Path(path)
    kept: dict[str, RunRecord] = {}
    if merge and target.is_file():
        kept = {r.name: r for r in read_results_csv(target)}
    new = {r.name: r for r in records}
    replaced = sum(name in kept for name in new)
    kept.update(new)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(target, tidy_text(kept.values()))
    return len(new) - replaced, replaced


def read_grid_csv(path: str | Path, *, grid: Any = None, commit: str | None = None) -> list[RunRecord]:
    """The runs of a grid's ``results.csv`` in the layout before the tidy one (``run, task, method, seed``,
    one column per swept setting, the curve's columns, ``complete``), for a grid whose run folders are gone.

    Note:
        ``grid`` (a :class:`~r2wrap.bench.grid.Grid`) gives each run's settings, budget and demos from the
        spec of the same name; ``commit`` the commit they ran at. A swept value is read as JSON where it
        parses (``5``, ``0.25``), else as text.

    Raises:
        InvalidParameterError: the file cannot be read, or a run that ``grid`` does not list.
    """
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            fields = list(reader.fieldnames or [])
            rows = list(reader)
    except OSError as exc:
        raise InvalidParameterError(f"the results table {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    swept = fields[fields.index("seed") + 1 : fields.index("step")] if {"seed", "step"} <= set(fields) else []
    specs = {spec.name: spec for spec in grid.runs} if grid is not None else {}
    records: dict[str, RunRecord] = {}
    for row in rows:
        rec = records.get(row["run"])
        if rec is None:
            values = {k: _value(row[k]) for k in swept}
            rec = RunRecord(row["run"], row["task"], row["method"], int(row["seed"]), values)
            rec.complete = row.get("complete") == "1"
            if specs and rec.name not in specs:
                raise InvalidParameterError(f"the grid {grid.name!r} has no run {rec.name!r} (from {str(path)!r})")
            rec.info = run_columns(rec, commit=commit)
            if rec.name in specs:
                spec = specs[rec.name]
                rec.row = "" if spec.row == spec.method else spec.row
                rec.info.update(_spec_columns(spec))
            records[rec.name] = rec
        rec.curve.append({k: row.get(k) or "" for k in CURVE_COLUMNS})
    return list(records.values())


def _spec_columns(spec: Any) -> dict[str, str]:
    """The run columns a grid's :class:`~r2wrap.bench.grid.RunSpec` gives (settings as given, not resolved)."""
    config = spec.config
    hyper, env = config.get("hyper") or {}, config.get("env_options") or {}
    out = {
        "row": spec.row,
        "budget": _cell(config.get("steps")),
        "demos": _cell(config.get("demos")),
        "demo_episodes": _cell(config.get("demo_episodes")),
        "relative_features": _cell(bool(env.get("relative_features", False))),
        "settings": _json(given_settings(spec.task, spec.method, config)),
    }
    out.update({key: _cell(hyper[key]) for key in KEY_SETTINGS[2:] if key in hyper})
    return out


def _value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


# ---------------------------------------------------------------------------------------------- command line
def main(argv: Sequence[str] | None = None) -> int:
    """``python -m r2wrap.bench.tidy RUNS... --out results.csv [--merge] [--commit C]``."""
    p = argparse.ArgumentParser(
        prog="python -m r2wrap.bench.tidy",
        description="Write the tidy results table (one row per evaluation) of folders of run folders.",
    )
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUNS",
        help="a grid folder (bench run), any folder of run folders, or a grid's results.csv in the layout "
        "before the tidy one (see --grid)",
    )
    p.add_argument("--out", required=True, metavar="CSV", help="the tidy results.csv to write")
    p.add_argument(
        "--merge", action="store_true", help="keep the runs already in CSV, replacing those of the same name"
    )
    p.add_argument("--commit", help="the commit of runs whose folder has no source.txt")
    p.add_argument("--grid", metavar="GRID.yaml", help="for an earlier results.csv: the grid file its runs came from")
    args = p.parse_args(argv)
    try:
        grid = None
        if args.grid:
            from r2wrap.bench.grid import load_grid

            grid = load_grid(args.grid)
        records = [
            r
            for src in args.runs
            for r in (
                read_grid_csv(src, grid=grid, commit=args.commit)
                if Path(src).is_file()
                else read_runs(src, commit=args.commit)
            )
        ]
        if not records:
            raise InvalidParameterError(f"`RUNS` {args.runs} hold no run folder with a curve.csv")
        added, replaced = write_results_csv(args.out, records, merge=args.merge)
    except InvalidParameterError as exc:
        p.error(str(exc))
    points = sum(len(r.curve) for r in records)
    print(f"{args.out}: {len(records)} runs, {points} evaluations ({added} runs added, {replaced} replaced)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
