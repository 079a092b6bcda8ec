"""The driver of ``r2wrap bench run``: skip what is finished, run the rest, retry a crash once.

Note:
    The grid's folder holds ``bench.json`` (the runs of the grid: name, task, method, row, seed,
    swept settings), ``bench-status.json`` (each run's state, attempts and last error, rewritten after
    every change), ``.bench.lock`` (one driver per folder), ``results.csv`` (the tidy table of
    :mod:`r2wrap.bench.tidy`) and one run folder per run; a run that finishes gets a ``source.txt``
    naming the commit of the code that ran it.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import json
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from r2wrap.bench.grid import Grid, RunSpec
from r2wrap.bench.tidy import code_commit, read_runs, write_results_csv
from r2wrap.errors import InvalidParameterError

__all__ = ["INDEX", "STATUS", "GridOutcome", "run_grid"]

INDEX = "bench.json"
STATUS = "bench-status.json"
#: Attempts per run and per ``bench run``: the first and one retry.
ATTEMPTS = 2
_POLL_S = 2.0


@dataclass
class GridOutcome:
    """What :func:`run_grid` did."""

    done: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    interrupted: bool = False

    @property
    def exit_code(self) -> int:
        """130 after Ctrl-C, 1 when a run failed, else 0."""
        return 130 if self.interrupted else 1 if self.failed else 0


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    with open(out / ".bench.lock", "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise InvalidParameterError(
                f"another `r2wrap bench run` is writing {str(out)!r}; wait for it or choose another --out"
            ) from None
        yield


def write_index(grid: Grid, out: Path) -> None:
    """Write ``bench.json``: the grid's runs, for ``bench report``."""
    from r2wrap._atomic import atomic_write_text

    runs = []
    for r in grid.runs:
        entry: dict[str, Any] = {"name": r.name, "task": r.task, "method": r.method, "seed": r.seed}
        if r.row != r.method:
            entry["row"] = r.row
        runs.append({**entry, "settings": r.settings})
    text = json.dumps({"name": grid.name, "swept": grid.swept, "runs": runs}, indent=1, default=str)
    atomic_write_text(out / INDEX, text + "\n")


def run_grid(
    grid: Grid,
    out: str | Path,
    *,
    executor: str | Any = "local",
    jobs: int | None = None,
    address: str | None = None,
    progress: bool = True,
    echo: Callable[[str], None] | None = None,
    results_csv: str | Path | None = None,
) -> GridOutcome:
    """Run every run of ``grid`` not yet finished under ``out``; the same call again continues.

    Note:
        A run is skipped when its folder holds a complete run at its steps, resumed from its last
        checkpoint when it holds one, and started otherwise. A run that fails is tried once more
        (resuming); one that fails again is reported with its error while the others go on.
        Ctrl-C stops the workers: each run resumes from its last checkpoint on the next call.
        ``executor`` is a name of :data:`~r2wrap.bench.executors.EXECUTORS` (started with ``jobs``
        and ``address``, closed at the end) or an executor already started, which stays open so that
        several grids share its warm workers. ``results_csv``: a tidy ``results.csv`` elsewhere (a results
        table kept in the repository) into which the grid's finished runs are merged at the end,
        replacing the rows of runs of the same name.

    Raises:
        InvalidParameterError: ``out`` is not writable, another driver holds it, or bad executor options.
    """
    from r2wrap.bench.executors import make_executor
    from r2wrap.bench.worker import run_state

    echo = echo or print
    root = Path(out).resolve()
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidParameterError(f"`--out` {str(out)!r} cannot be created: {exc.strerror or exc}") from None
    outcome = GridOutcome()
    with _lock(root):
        write_index(grid, root)
        status: dict[str, dict[str, Any]] = {}
        queue: list[RunSpec] = []
        for spec in grid.runs:
            config = {**spec.config, "run_dir": str(root / spec.name)}
            try:
                state = run_state(root / spec.name, config)
            except InvalidParameterError as exc:
                outcome.failed[spec.name] = str(exc)
                status[spec.name] = {"state": "failed", "attempts": 0, "error": str(exc)}
                continue
            if state == "finished":
                outcome.skipped.append(spec.name)
                status[spec.name] = {"state": "finished", "attempts": 0}
            else:
                queue.append(spec)
                status[spec.name] = {"state": "queued", "attempts": 0, "found": state}
        echo(
            f"grid {grid.name}: {len(grid.runs)} runs in {root} — {len(outcome.skipped)} finished, "
            f"{len(queue)} to run" + (f", {len(outcome.failed)} refused" if outcome.failed else "")
        )
        _write_status(root, status)
        if queue:
            own = isinstance(executor, str)
            ex: Any = make_executor(executor, jobs, address) if own else executor
            display = _Display(grid, root, status, enabled=progress)
            try:
                _loop(ex, queue, root, status, outcome, display, code_commit())
            except KeyboardInterrupt:
                outcome.interrupted = True
                ex.stop()
                for s in status.values():
                    if s["state"] == "running":
                        s["state"] = "interrupted"
                echo("\ninterrupted: the workers were stopped; run the same command again to resume")
            finally:
                display.close()
                if own:
                    ex.close()
                _write_status(root, status)
        records = read_runs(root)
        write_results_csv(root / "results.csv", records)
        if results_csv is not None:
            finished = [r for r in records if r.complete]
            added, replaced = write_results_csv(results_csv, finished, merge=True)
            echo(f"{results_csv}: {added} runs added, {replaced} replaced")
    for name, error in outcome.failed.items():
        echo(f"FAILED {name}: {error}")
    echo(
        f"grid {grid.name}: {len(outcome.done)} run, {len(outcome.skipped)} kept, {len(outcome.failed)} failed; "
        f"results: {root / 'results.csv'}  (report: r2wrap bench report {root})"
    )
    return outcome


def _loop(
    ex: Any,
    queue: list[RunSpec],
    root: Path,
    status: dict[str, dict[str, Any]],
    outcome: GridOutcome,
    display: _Display,
    commit: str,
) -> None:
    pending = list(queue)
    running: dict[Any, RunSpec] = {}
    while pending or running:
        while pending and len(running) < ex.slots:
            spec = pending.pop(0)
            job = {"name": spec.name, "run_dir": str(root / spec.name), "config": spec.config}
            running[ex.submit(job)] = spec
            s = status[spec.name]
            s.update(state="running", attempts=s["attempts"] + 1, started=time.time())
            _write_status(root, status)
        for handle, result in ex.wait(_POLL_S):
            spec = running.pop(handle)
            s = status[spec.name]
            if result["status"] == "done":
                s.update(state="finished", final_success_rate=result.get("final_success_rate"), error=None)
                outcome.done.append(spec.name)
                # the commit its last part ran at, as the committed run folders record it
                (root / spec.name / "source.txt").write_text(f"{commit}\n")
                rate = result.get("final_success_rate")
                shown = f"{rate:.2f}" if isinstance(rate, int | float) else "?"
                display.write(f"done    {spec.name}  success {shown}  ({result.get('seconds', 0):.0f} s)")
            elif result.get("retry", True) and s["attempts"] < ATTEMPTS:
                s.update(state="queued", error=result["error"])
                pending.insert(0, spec)
                display.write(f"retry   {spec.name}  after: {result['error']}")
            else:
                s.update(state="failed", error=result["error"], traceback=result.get("traceback"))
                outcome.failed[spec.name] = result["error"]
                display.write(f"FAILED  {spec.name}  {result['error']}")
            _write_status(root, status)
        display.update(running.values())


def _write_status(root: Path, status: dict[str, dict[str, Any]]) -> None:
    from r2wrap._atomic import atomic_write_text

    atomic_write_text(root / STATUS, json.dumps(status, indent=1, default=str) + "\n")


def _last_step(run_dir: Path) -> int:
    """The step of the last evaluation written to ``curve.csv`` (0 when none)."""
    try:
        with open(run_dir / "curve.csv") as f:
            rows = list(csv.DictReader(f))
    except OSError:
        return 0
    return int(rows[-1]["step"]) if rows else 0


class _Display:
    """One progress bar over the grid's environment steps: runs done / running / failed, and the ETA."""

    def __init__(self, grid: Grid, root: Path, status: dict[str, dict[str, Any]], *, enabled: bool) -> None:
        from tqdm import tqdm

        self.root, self.status = root, status
        self.steps = {r.name: r.steps for r in grid.runs}
        self.total = sum(self.steps.values())
        stream: TextIO = sys.stderr
        self.bar = tqdm(
            total=self.total,
            initial=self._done_steps([]),
            unit="step",
            desc="grid",
            disable=not enabled,
            dynamic_ncols=True,
            file=stream,
            mininterval=1.0 if stream.isatty() else 60.0,
        )
        self.write_fn = tqdm.write

    def _done_steps(self, running: Any) -> int:
        finished = sum(self.steps[n] for n, s in self.status.items() if s["state"] == "finished")
        partial = sum(min(_last_step(self.root / r.name), r.steps) for r in running)
        return finished + partial

    def update(self, running: Any) -> None:
        counts = {k: sum(s["state"] == k for s in self.status.values()) for k in ("finished", "running", "failed")}
        self.bar.set_postfix_str(
            f"runs done {counts['finished']}/{len(self.status)}, "
            f"running {counts['running']}, failed {counts['failed']}",
            refresh=False,
        )
        self.bar.update(max(0, self._done_steps(list(running)) - self.bar.n))

    def write(self, line: str) -> None:
        self.write_fn(f"{time.strftime('%H:%M:%S')} {line}", file=sys.stderr)

    def close(self) -> None:
        self.bar.close()
