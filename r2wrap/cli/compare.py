"""``r2wrap compare``: several methods × seeds on one task, a table and a plot of mean ± spread."""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap.cli._options import add_assignments, add_evaluation
from r2wrap.errors import InvalidParameterError

HELP = "train several methods over several seeds on one task; write a table and a plot"

EPILOG = """\
examples:
  r2wrap compare metaworld/button-press-v3 --methods sac,demo,r2 --seeds 0,1,2 --steps 10000
  r2wrap compare metaworld/reach-v3 --methods r2,stir2,bconly --seeds 0,1 --steps 5000 --out runs/cmp

Runs go one after another (never in parallel) into OUT/<method>-seed<seed>/; a finished run is
kept, an unfinished one is resumed, so the command can be run again after a crash. Methods other
than `sac` get the task's expert dataset unless --demos says otherwise.
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``compare`` sub-command."""
    p = subparsers.add_parser(
        "compare", help=HELP, description=HELP, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("task", help="a task (metaworld/reach-v3), a Gymnasium id or a module:Class entry point")
    p.add_argument("--methods", default="sac,demo,r2", help="comma-separated methods (default sac,demo,r2)")
    p.add_argument("--seeds", default="0,1,2", help="comma-separated seeds (default 0,1,2)")
    p.add_argument("--steps", type=int, default=10_000, help="environment steps per run (default 10000)")
    p.add_argument("--demos", help="dataset id (default: the task's expert dataset)")
    add_evaluation(p)
    p.add_argument(
        "--recipe",
        help="whose defaults, as for `r2wrap train` (default best: the best measured; paper: the paper's settings)",
    )
    p.add_argument("--out", metavar="DIR", help="the comparison folder (default runs/compare/<task>)")
    add_assignments(p, "--set", "sets", "a setting for every run (repeatable), as for `r2wrap train`")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)
    return p


def _csv_list(name: str, text: str, cast: type) -> list[Any]:
    try:
        items = [cast(x.strip()) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InvalidParameterError(f"`--{name}` should be a comma-separated list. Received {text!r}") from None
    if not items or len(set(items)) != len(items):
        raise InvalidParameterError(f"`--{name}` should list distinct values. Received {text!r}")
    return items


def _default_demos(task: str) -> str | None:
    try:
        from r2wrap.datasets import dataset_id

        return dataset_id(task)
    except (InvalidParameterError, ImportError):
        return None


def table(results: dict[str, list[dict[str, Any]]]) -> str:
    """A Markdown table of the final success rate per method: mean ± std over seeds, and each seed.

    Example:
        >>> print(table({"r2": [{"seed": 0, "final": 0.9, "last3": 0.8}, {"seed": 1, "final": 0.7, "last3": 0.6}]}))
        | method | seeds | final success, mean ± std | mean of last 3 evaluations | per seed |
        |---|---|---|---|---|
        | r2 | 2 | 0.80 ± 0.10 | 0.70 | 0.90, 0.70 |
    """
    from r2wrap.bench.tables import markdown_table

    table = []
    for method, rows in results.items():
        finals = np.array([r["final"] for r in rows])
        last3 = np.array([r["last3"] for r in rows])
        per_seed = ", ".join(f"{r['final']:.2f}" for r in rows)
        table.append([method, len(rows), f"{finals.mean():.2f} ± {finals.std():.2f}", f"{last3.mean():.2f}", per_seed])
    header = ["method", "seeds", "final success, mean ± std", "mean of last 3 evaluations", "per seed"]
    return markdown_table(header, table)


def _plot(path: Path, curves: dict[str, list[list[dict[str, Any]]]], title: str) -> None:
    from r2wrap._deps import require

    matplotlib = require("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for method, histories in curves.items():
        steps = sorted(set.intersection(*(set(int(r["step"]) for r in h) for h in histories)))
        rates = np.array(
            [[next(r["success_rate"] for r in h if int(r["step"]) == s) for s in steps] for h in histories]
        )
        mean = rates.mean(axis=0)
        (line,) = ax.plot(steps, mean, lw=2, label=f"{method} (mean of {len(histories)} seeds)")
        ax.fill_between(steps, rates.min(axis=0), rates.max(axis=0), color=line.get_color(), alpha=0.2)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate (deterministic policy)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.set_title(f"{title} — shaded: min–max over seeds", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    """Run ``r2wrap compare``."""
    from r2wrap._atomic import atomic_write_text
    from r2wrap.baselines.registry import resolve_method
    from r2wrap.cli.train import build_config, check_before_training
    from r2wrap.training.checkpoint import latest_checkpoint
    from r2wrap.training.run import RunFolder
    from r2wrap.training.trainer import train

    methods = [resolve_method(m) for m in _csv_list("methods", args.methods, str)]
    if len(set(methods)) != len(methods):
        raise InvalidParameterError(f"`--methods` should list distinct values. Received {args.methods!r}")
    seeds = _csv_list("seeds", args.seeds, int)
    out = Path(args.out) if args.out else Path("runs") / "compare" / args.task.replace("/", "-").replace(":", "-")
    demos = args.demos or _default_demos(args.task)
    configs = []
    for method in methods:  # every config is checked before the first run starts
        for seed in seeds:
            ns = argparse.Namespace(
                task=args.task,
                method=method,
                recipe=args.recipe,
                demos=None if method == "sac" else demos,
                steps=args.steps,
                seed=seed,
                config=None,
                eval_every=args.eval_every,
                eval_episodes=args.eval_episodes,
                eval_seed=None,
                checkpoint_every=None,
                run_dir=str(out / f"{method}-seed{seed}"),
                sets=args.sets,
                env_sets=[],
                no_progress=args.no_progress,
            )
            configs.append(build_config(ns))
    for cfg in configs:  # the datasets and the env, once per method, before the first run starts
        if cfg.seed == seeds[0]:
            check_before_training(cfg)
    results: dict[str, list[dict[str, Any]]] = {m: [] for m in methods}
    curves: dict[str, list[list[dict[str, Any]]]] = {m: [] for m in methods}
    for cfg in configs:
        folder = RunFolder(cfg.run_dir)
        done = folder.summary_json.is_file() and _complete(folder, cfg.steps)
        if done:
            print(f"kept {folder.path} (finished)")
            history = _read_curve(folder.curve_csv)
        else:
            resume = latest_checkpoint(folder.checkpoints) is not None
            history = train(cfg.replace(steps=cfg.steps), resume=resume, echo=print).history
        rates = [float(r["success_rate"]) for r in history]
        results[cfg.method].append({"seed": cfg.seed, "final": rates[-1], "last3": float(np.mean(rates[-3:]))})
        curves[cfg.method].append(history)
    out.mkdir(parents=True, exist_ok=True)
    md = table(results)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["method", "seed", "final_success_rate", "mean_last3"])
    for method, rows in results.items():
        for r in rows:
            w.writerow([method, r["seed"], r["final"], round(r["last3"], 6)])
    atomic_write_text(out / "comparison.csv", buf.getvalue())
    atomic_write_text(out / "comparison.md", f"# {args.task}, {args.steps} steps\n\n{md}\n")
    _plot(out / "comparison.png", curves, f"{args.task}, {args.steps} steps")
    print(md)
    print(f"wrote {out / 'comparison.md'}, {out / 'comparison.csv'}, {out / 'comparison.png'}")
    return 0


def _complete(folder: Any, steps: int) -> bool:
    import json

    try:
        summary = json.loads(folder.summary_json.read_text())
    except (OSError, ValueError):
        return False
    return bool(summary.get("complete")) and int(summary.get("num_timesteps", 0)) >= steps


def _read_curve(path: Path) -> list[dict[str, Any]]:
    with open(path) as f:
        return [{"step": int(r["step"]), "success_rate": float(r["success_rate"])} for r in csv.DictReader(f)]
