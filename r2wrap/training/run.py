"""The run folder: where a training run writes its curve, plot, logs, config and summary."""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from r2wrap._atomic import atomic_path, atomic_write_text
from r2wrap._deps import require
from r2wrap.errors import InvalidParameterError

__all__ = ["CURVE_COLUMNS", "RunFolder", "atomic_write_text", "default_run_dir"]

#: The columns of ``curve.csv``, in order (``bonus`` and ``zeta`` are empty without R²). ``success_rate``
#: is the deterministic evaluation; ``train_success`` the training episodes' success over the last 100
#: (SB3's ``ep_success_buffer``, exploration noise included; every method, empty before the first
#: episode ends and in runs written before it existed).
CURVE_COLUMNS: tuple[str, ...] = (
    "step",
    "success_rate",
    "successes",
    "episodes",
    "ci_low",
    "ci_high",
    "mean_return",
    "mean_length",
    "bonus",
    "zeta",
    "eval_seconds",
    "train_success",
)


def default_run_dir(task: str, method: str, seed: int, root: str | Path = "runs") -> Path:
    """``runs/<task>/<method>-seed<seed>-<UTC time>`` (the task name made path-safe).

    Example:
        >>> str(default_run_dir("metaworld/reach-v3", "r2", 0)).startswith("runs/metaworld-reach-v3/r2-seed0-")
        True
    """
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "-", task).strip("-") or "task"
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    return Path(root) / safe / f"{method}-seed{seed}-{stamp}"


class RunFolder:
    """The files of one run.

    Note:
        Layout: ``config.yaml`` (every option and the resolved settings), ``curve.csv`` (one row per
        evaluation, columns :data:`CURVE_COLUMNS`), ``curve.png``, ``summary.json``,
        ``tensorboard/`` (SB3's logs plus ``eval/success_rate``), ``checkpoints/`` and, at the end,
        ``model.zip`` (the final policy, ``SAC.load``-able). The CSV and the summary are rewritten
        atomically after every evaluation, so a killed run leaves a readable curve.

    Example:
        >>> import tempfile
        >>> run = RunFolder(tempfile.mkdtemp()); run.prepare()
        >>> run.write_curve([{"step": 0, "success_rate": 0.5, "episodes": 2}])
        >>> run.curve_csv.read_text().splitlines()[1]
        '0,0.5,,2,,,,,,,,'
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    config_yaml = property(lambda self: self.path / "config.yaml")
    curve_csv = property(lambda self: self.path / "curve.csv")
    curve_png = property(lambda self: self.path / "curve.png")
    summary_json = property(lambda self: self.path / "summary.json")
    tensorboard = property(lambda self: self.path / "tensorboard")
    checkpoints = property(lambda self: self.path / "checkpoints")
    model_zip = property(lambda self: self.path / "model.zip")

    # ------------------------------------------------------------------ checks before training
    def prepare(self) -> None:
        """Create the folder and prove it is writable (before any training starts).

        Raises:
            InvalidParameterError: the folder cannot be created or written (naming why).
        """
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.checkpoints.mkdir(exist_ok=True)
            probe = self.path / f".write-test-{os.getpid()}"
            with open(probe, "wb") as f:
                f.write(b"r2wrap")
                f.flush()
                os.fsync(f.fileno())
            probe.unlink()
        except OSError as exc:
            raise InvalidParameterError(
                f"`run_dir` {str(self.path)!r} is not writable ({exc.strerror or exc}); choose another with --run-dir"
            ) from None

    def check_free_space(self, needed_bytes: int) -> None:
        """Refuse to start when the disk cannot hold the checkpoints.

        Raises:
            InvalidParameterError: less free space than ``needed_bytes``.
        """
        free = shutil.disk_usage(self.path).free
        if free < needed_bytes:
            raise InvalidParameterError(
                f"not enough free space for run_dir {str(self.path)!r}: a run with checkpoints needs about "
                f"{_mb(needed_bytes)}, the disk has {_mb(free)} free; free some space, choose another --run-dir "
                "or use a smaller `buffer_size`"
            )

    # ------------------------------------------------------------------ outputs
    def write_config(self, config: Mapping[str, Any]) -> None:
        """Write ``config.yaml``."""
        yaml = require("yaml")
        atomic_write_text(self.config_yaml, yaml.safe_dump(_plain(config), sort_keys=False))

    def read_config(self) -> dict[str, Any]:
        """Read ``config.yaml`` back (for ``--resume``).

        Note:
            A folder written before runs had a ``recipe`` ran the authors' settings: its options read
            back with ``recipe: paper``, so a resume continues it with the settings it began with.

        Raises:
            InvalidParameterError: the folder has no readable ``config.yaml``.
        """
        from r2wrap.training.config import load_yaml

        if not self.config_yaml.is_file():
            raise InvalidParameterError(f"{str(self.path)!r} is not a run folder: it has no config.yaml")
        config = load_yaml(self.config_yaml)
        options = config.get("options")
        if isinstance(options, dict) and "recipe" not in options:
            options["recipe"] = "paper"
        return config

    def write_curve(self, history: Sequence[Mapping[str, Any]]) -> None:
        """Write ``curve.csv`` from the evaluation history."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=CURVE_COLUMNS, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        for row in history:
            writer.writerow({k: _csv_value(row.get(k)) for k in CURVE_COLUMNS})
        atomic_write_text(self.curve_csv, buf.getvalue())

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """Write ``summary.json``."""
        atomic_write_text(self.summary_json, json.dumps(_plain(summary), indent=2) + "\n")

    def write_plot(self, history: Sequence[Mapping[str, Any]], title: str, label: str = "", smooth: int = 3) -> None:
        """Write ``curve.png``: each evaluation with its 95 % interval, and the running mean."""
        plot_curves(self.curve_png, [history], [label or "success"], title=title, smooth=smooth)


def plot_curves(
    path: Path,
    histories: Sequence[Sequence[Mapping[str, Any]]],
    labels: Sequence[str],
    *,
    title: str,
    smooth: int = 3,
) -> None:
    """Plot success-rate curves (matplotlib, Agg backend), written atomically to ``path``."""
    matplotlib = require("matplotlib")
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for history, label in zip(histories, labels, strict=True):
        if not history:
            continue
        steps = [int(r["step"]) for r in history]
        rates = [float(r["success_rate"]) for r in history]
        low = [rate - float(r.get("ci_low", rate)) for rate, r in zip(rates, history, strict=True)]
        high = [float(r.get("ci_high", rate)) - rate for rate, r in zip(rates, history, strict=True)]
        n = history[-1].get("episodes", "?")
        line = ax.errorbar(
            steps,
            rates,
            yerr=[low, high],
            fmt="o",
            ms=3.5,
            alpha=0.45,
            capsize=2,
            label=f"{label}: each evaluation ({n} episodes, 95 % CI)",
        )
        k = max(1, int(smooth))
        mean = [
            sum(rates[max(0, i - k + 1) : i + 1]) / len(rates[max(0, i - k + 1) : i + 1]) for i in range(len(rates))
        ]
        ax.plot(steps, mean, "-", lw=2, color=line[0].get_color(), label=f"{label}: mean of last {k} evaluations")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate (deterministic policy)")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp)
    plt.close(fig)


def _mb(n: int) -> str:
    return f"{n / 2**20:,.0f} MiB" if n >= 2**20 else f"{n / 1024:,.0f} KiB"


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, float):
        return round(value, 6)
    return value


def _plain(value: Any) -> Any:
    """Values YAML/JSON can hold (tuples to lists, numpy scalars to Python)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and callable(value.item):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return repr(value)
