"""The report's figures: learning curves per task, aggregate intervals, profiles, Figure 2."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap._atomic import atomic_path
from r2wrap._deps import require
from r2wrap.bench.results import RunRecord, curve_matrix, group_records, steps_to_threshold

__all__ = ["line_colors", "plot_aggregates", "plot_curves", "plot_figure2", "plot_profiles"]


def _plt() -> Any:
    matplotlib = require("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path, **kwargs: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, **kwargs)
    _plt().close(fig)


def line_colors(count: int) -> list[str]:
    """``count`` distinct Matplotlib colours: tab10's while they last, tab20's up to 20, then repeating.

    Example:
        >>> line_colors(3)
        ['C0', 'C1', 'C2']
        >>> len(set(line_colors(14))), len(set(line_colors(25)))
        (14, 20)
    """
    if count <= 10:
        return [f"C{i}" for i in range(count)]
    from matplotlib.colors import to_hex

    cmap = _plt().get_cmap("tab20")
    return [to_hex(cmap(i % 20)) for i in range(count)]


def plot_curves(
    records: Sequence[RunRecord],
    out: Path,
    *,
    reps: int,
    seed: int = 0,
    filename: str = "curves-{task}.png",
    style: Callable[[str], Mapping[str, Any]] | None = None,
) -> list[Path]:
    """One PNG per task (``filename`` with ``{task}`` made file-safe): the mean success rate over seeds
    of each row (:func:`r2wrap.bench.results.run_label`) with a bootstrap 95 % band.

    Note:
        The legend sits to the right of the axes. Each row gets its own colour (:func:`line_colors`,
        no colour twice up to 20 rows). ``style(row)``
        returns Matplotlib line options (``color``, ``ls``) that replace the default for that row, e.g.
        one colour per method and a dashed line for one setting, the same in every figure.
    """
    from r2wrap.bench.aggregate import curve_band
    from r2wrap.bench.grid import _safe

    plt = _plt()
    written = []
    for task, groups in group_records(records).items():
        fig, ax = plt.subplots(figsize=(9, 4.2), dpi=110)
        for (group, runs), color in zip(groups.items(), line_colors(len(groups)), strict=True):
            steps, rates = curve_matrix(runs)
            if not steps:
                continue
            mean, low, high = curve_band(rates, reps=reps, seed=seed)
            options = {"color": color, "lw": 2, **(style(group) if style is not None else {})}
            (line,) = ax.plot(
                steps, mean, label=f"{group} ({len(runs)} seed{'' if len(runs) == 1 else 's'})", **options
            )
            ax.fill_between(steps, low, high, color=line.get_color(), alpha=0.2, lw=0)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("success rate (deterministic policy)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.set_title(f"{task} — mean over seeds, shaded: bootstrap 95 % CI", fontsize=9)
        # beside the axes, not on them: "best" could still cover a line's last points
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=2 if len(groups) > 14 else 1)
        fig.tight_layout()
        path = out / filename.format(task=_safe(task))
        _save(fig, path)
        written.append(path)
    return written


def plot_aggregates(stats: Mapping[str, Mapping[str, float]], path: Path, *, tasks: int) -> None:
    """IQM and optimality gap per group with their 95 % CIs (rliable's interval plot)."""
    from r2wrap.bench._rliable import load

    _plt()
    _, _, plot_utils = load()
    groups = list(stats)
    point = {g: np.array([stats[g]["iqm"], stats[g]["optimality_gap"]]) for g in groups}
    ci = {
        g: np.array(
            [
                [stats[g]["iqm_low"], stats[g]["optimality_gap_low"]],
                [stats[g]["iqm_high"], stats[g]["optimality_gap_high"]],
            ]
        )
        for g in groups
    }
    fig, _ = plot_utils.plot_interval_estimates(
        point,
        ci,
        metric_names=["IQM", "Optimality gap"],
        algorithms=groups,
        xlabel=f"final success rate ({tasks} tasks)",
        xlabel_y_coordinate=-0.5,
    )
    _save(fig, path, dpi=110, bbox_inches="tight")


def plot_profiles(
    taus: np.ndarray, profiles: Mapping[str, np.ndarray], cis: Mapping[str, np.ndarray], path: Path
) -> None:
    """rliable's performance profiles: the fraction of runs with final success > τ."""
    from r2wrap.bench._rliable import load

    plt = _plt()
    _, _, plot_utils = load()
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    plot_utils.plot_performance_profiles(
        dict(profiles),
        taus,
        performance_profile_cis=dict(cis),
        xlabel=r"final success rate $\tau$",
        ylabel=r"fraction of runs with score $> \tau$",
        ax=ax,
        legend=True,
    )
    fig.tight_layout()
    _save(fig, path)


def figure2_points(
    records: Sequence[RunRecord], key: str, fixed: Mapping[str, Any], threshold: float
) -> list[tuple[Any, list[int | None], int]]:
    """For each value of ``key`` (finished runs whose other settings equal ``fixed``): steps to ``threshold`` per seed.

    Note:
        A run still going is left out: its budget is not reached, so "never reached" would be unknown.
    """
    by: dict[Any, list[RunRecord]] = {}
    for r in records:
        if r.complete and key in r.settings and all(r.settings.get(k) == v for k, v in fixed.items()):
            by.setdefault(r.settings[key], []).append(r)
    out = []
    for value in sorted(by):
        runs = by[value]
        out.append(
            (value, [steps_to_threshold(r.steps, r.rates, threshold) for r in runs], max(r.steps[-1] for r in runs))
        )
    return out


def plot_figure2(
    records: Sequence[RunRecord],
    path: Path,
    *,
    thresholds: Sequence[float] = (0.5, 0.9),
    panels: Sequence[tuple[str, dict[str, Any], str]] = (
        ("horizon", {"bonus_scale": 1}, "horizon L (b at the bound of eq. (1))"),
        ("bonus_scale", {"horizon": 5}, "b / bound of eq. (1) (L = 5)"),
    ),
) -> list[dict[str, Any]]:
    """The paper's Figure 2: steps to reach each success threshold against L and against b.

    Note:
        A seed that never reaches the threshold within its budget counts at the budget (a lower
        bound, drawn hollow) and the point says how many seeds reached it. Returns the plotted
        points (panel, value, threshold, mean, std, reached, seeds).
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.0), dpi=110, squeeze=False)
    rows: list[dict[str, Any]] = []
    for ax, (key, fixed, label) in zip(axes[0], panels, strict=True):
        for k, th in enumerate(thresholds):
            pts = figure2_points(records, key, fixed, th)
            if not pts:
                continue
            xs = np.arange(len(pts)) + (k - (len(thresholds) - 1) / 2) * 0.08
            for x, (value, reached, budget) in zip(xs, pts, strict=True):
                ys = np.array([budget if s is None else s for s in reached], dtype=float)
                n = sum(s is not None for s in reached)
                rows.append(
                    {
                        "panel": key,
                        "value": value,
                        "threshold": th,
                        "mean": float(ys.mean()),
                        "std": float(ys.std()),
                        "reached": n,
                        "seeds": len(reached),
                        "budget": budget,
                    }
                )
                face = f"C{k}" if n == len(reached) else "none"
                ax.errorbar(x, ys.mean(), yerr=ys.std(), fmt="o", color=f"C{k}", mfc=face, capsize=3, ms=6)
                ax.annotate(
                    f"{n}/{len(reached)}", (x, ys.mean()), textcoords="offset points", xytext=(5, 4), fontsize=7
                )
            ax.plot(
                xs, [r["mean"] for r in rows[-len(pts) :]], "-", color=f"C{k}", alpha=0.6, label=f"success ≥ {th:g}"
            )
            ax.set_xticks(np.arange(len(pts)), [f"{p[0]:g}" for p in pts])
        budgets = {r["budget"] for r in rows if r["panel"] == key}
        for b in budgets:
            ax.axhline(b, ls=":", color="gray", lw=1)
        ax.set_xlabel(label)
        ax.set_ylabel("env steps to reach it (mean ± std, seeds)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        else:
            ax.text(0.5, 0.5, "no finished run yet", ha="center", va="center", transform=ax.transAxes)
    fig.suptitle(
        "steps to a success threshold; hollow: some seeds never reached it (counted at the budget)", fontsize=9
    )
    fig.tight_layout()
    _save(fig, path)
    return rows
