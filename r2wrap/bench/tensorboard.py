"""A run's TensorBoard scalars read back: SB3's logs under ``<run>/tensorboard/``, averaged per window of steps."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from r2wrap._deps import require

__all__ = ["read_scalars", "window_means"]


def read_scalars(run_dir: str | Path, tags: Sequence[str]) -> dict[str, list[tuple[int, float]]]:
    """``tag -> [(step, value), ...]`` (by step) from every event file under ``run_dir/tensorboard``.

    A tag the log does not hold maps to ``[]``.

    Raises:
        FileNotFoundError: no event file under ``run_dir/tensorboard``.
    """
    require("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    root = Path(run_dir) / "tensorboard"
    files = sorted(root.rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"{run_dir}: no TensorBoard event file under {root} (rerun the run to get its log)")
    out: dict[str, list[tuple[int, float]]] = {t: [] for t in tags}
    for f in files:
        ea = EventAccumulator(str(f), size_guidance={"scalars": 0})
        ea.Reload()
        held = set(ea.Tags()["scalars"])
        for t in tags:
            if t in held:
                out[t] += [(e.step, e.value) for e in ea.Scalars(t)]
    return {t: sorted(v) for t, v in out.items()}


def window_means(points: Sequence[tuple[int, float]], ends: Sequence[int], width: int) -> np.ndarray:
    """The mean of the points with ``end − width < step ≤ end``, for each of ``ends``; NaN where none.

    Example:
        >>> window_means([(10, 1.0), (100, 3.0), (150, 5.0)], [100, 200, 300], 100).tolist()
        [2.0, 5.0, nan]
    """
    steps = np.array([s for s, _ in points], dtype=float)
    values = np.array([v for _, v in points], dtype=float)
    e = np.asarray(ends, dtype=float)[:, None]
    inside = (steps[None, :] > e - width) & (steps[None, :] <= e)
    counts = inside.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(counts > 0, (inside @ values) / counts, np.nan)
