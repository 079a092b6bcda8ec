"""``r2wrap bench``: run a grid of training runs (local pool or Ray) and report on it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from r2wrap.errors import InvalidParameterError

HELP = "run a grid of training runs (tasks × methods × seeds × settings) and report aggregate statistics"

EPILOG = """\
examples:
  r2wrap bench run benchmarks/figure2.yaml --jobs 1 --out runs/figure2
  r2wrap bench report runs/figure2 --figure2
  r2wrap bench run benchmarks/table1.yaml --executor ray --address auto --out /shared/runs/table1
  r2wrap bench report runs/table1 --baseline sac
  r2wrap bench run benchmarks/few_demo.yaml --out runs/table1 --csv benchmarks/results/table1/results.csv
  r2wrap bench report runs/table1 --csv benchmarks/results/table1/results.csv --merge

`bench run` skips finished runs, resumes interrupted ones from their last checkpoint and retries a
failed run once; run the same command again after a crash or Ctrl-C. Each run is an `r2wrap train`
run folder under OUT/<task>/<row>[-<setting><value>...]-seed<seed>/. Each grid folder gets a tidy
results.csv (one row per evaluation, with the run's settings and commit); --csv merges the finished
runs into a results table kept elsewhere.
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command with its ``run`` and ``report`` actions."""
    p = subparsers.add_parser(
        "bench", help=HELP, description=HELP, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="action", required=True, metavar="{run,report}")
    r = sub.add_parser("run", help="run (or continue) every run of a grid file")
    r.add_argument("grid", metavar="GRID.yaml", help="the grid file (see r2wrap.bench.grid for its keys)")
    r.add_argument("--executor", default="local", help="local (a process pool, the default) or ray")
    r.add_argument("--jobs", type=int, help="runs at once (default: the number of cores; Ray: the cluster's CPUs)")
    r.add_argument("--address", help="Ray: `auto` or ray://HOST:PORT joins a cluster (default: start a local one)")
    r.add_argument("--out", metavar="DIR", help="the grid folder (default runs/<grid name>)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar (one line per finished run)")
    r.add_argument(
        "--list", action="store_true", help="print each run and its state (finished/resumable/new); run nothing"
    )
    r.add_argument(
        "--csv",
        metavar="CSV",
        help="merge the finished runs into this tidy results.csv at the end (runs of the same name replaced)",
    )
    r.set_defaults(func=run)
    q = sub.add_parser("report", help="results.csv, Table 1, learning curves and aggregate scores of a grid folder")
    q.add_argument("dir", metavar="DIR", help="a grid folder (from `bench run`) or any folder of run folders")
    q.add_argument(
        "--baseline", help="the method (group) others are compared with in P(improvement) (default: the first)"
    )
    q.add_argument("--figure2", action="store_true", help="also the paper's Figure 2 (steps to .5/.9 against L and b)")
    q.add_argument("--reps", type=int, help="bootstrap resamples (default 2000)")
    q.add_argument("--csv", metavar="CSV", help="also write the tidy results table here (see --merge)")
    q.add_argument(
        "--merge", action="store_true", help="with --csv: keep CSV's other runs, replacing those of the same name"
    )
    q.set_defaults(func=report)
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``r2wrap bench run``."""
    from r2wrap.bench.grid import load_grid
    from r2wrap.bench.runner import run_grid

    grid = load_grid(args.grid)
    out = Path(args.out) if args.out else Path("runs") / grid.name
    if args.list:
        from r2wrap.bench.worker import run_state

        for spec in grid.runs:
            try:
                state = run_state(out / spec.name, {**spec.config, "run_dir": str(out / spec.name)})
            except InvalidParameterError as exc:
                state = f"refused: {exc}"
            print(f"{state:9s}  {spec.name}  ({spec.steps} steps)")
        print(f"{len(grid.runs)} runs under {out}")
        return 0
    outcome = run_grid(
        grid,
        out,
        executor=args.executor,
        jobs=args.jobs,
        address=args.address,
        progress=not args.no_progress,
        results_csv=args.csv,
    )
    return outcome.exit_code


def report(args: argparse.Namespace) -> int:
    """Run ``r2wrap bench report``."""
    from r2wrap.bench.report import write_report

    if args.merge and not args.csv:
        raise InvalidParameterError("`--merge` needs `--csv CSV`: the results table to merge the runs into")
    write_report(
        args.dir, baseline=args.baseline, figure2=args.figure2, reps=args.reps, results_csv=args.csv, merge=args.merge
    )
    return 0
