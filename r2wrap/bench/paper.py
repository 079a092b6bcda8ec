"""The paper's Table 1 (Bujalance & Moutarde, AAMAS 2023): final success / iterations to converge.

Keyed by this project's task ids. The paper's RLBench rows stand beside the PyBullet rebuilds of the
same tasks (``pybullet/...``), which run at smaller budgets (``benchmarks/table1.yaml`` says why), so a
``pybullet/...`` cell compares our task with RLBench's, not the same environment.
"""

from __future__ import annotations

__all__ = ["PAPER_TABLE1", "paper_cell"]

#: task id -> method -> (final success rate, iterations to converge). Methods by this project's names:
#: ``demo`` SAC-Demo, ``bc`` SAC-BC, ``sail`` SAC-SAIL, ``fd`` SAC-fD, ``r2`` SAC-R².
PAPER_TABLE1: dict[str, dict[str, tuple[float, int]]] = {
    "metaworld/reach-v3": {
        "demo": (0.90, 25_000),
        "bc": (0.95, 15_000),
        "sail": (0.90, 25_000),
        "fd": (0.95, 15_000),
        "r2": (0.90, 25_000),
    },
    "metaworld/button-press-v3": {
        "demo": (0.80, 25_000),
        "bc": (1.0, 5_000),
        "sail": (0.85, 25_000),
        "fd": (0.90, 15_000),
        "r2": (0.85, 15_000),
    },
    "metaworld/drawer-close-v3": {
        "demo": (1.0, 15_000),
        "bc": (1.0, 10_000),
        "sail": (1.0, 10_000),
        "fd": (1.0, 10_000),
        "r2": (1.0, 15_000),
    },
    "metaworld/sweep-into-v3": {
        "demo": (0.0, 50_000),
        "bc": (0.40, 50_000),
        "sail": (0.30, 50_000),
        "fd": (0.30, 50_000),
        "r2": (0.30, 50_000),
    },
    "pybullet/reach-target-v0": {
        "demo": (1.0, 95_000),
        "bc": (1.0, 95_000),
        "sail": (1.0, 90_000),
        "fd": (1.0, 70_000),
        "r2": (1.0, 70_000),
    },
    "pybullet/push-button-v0": {
        "demo": (0.60, 170_000),
        "bc": (0.70, 170_000),
        "sail": (0.95, 140_000),
        "fd": (0.95, 140_000),
        "r2": (0.95, 140_000),
    },
    "pybullet/flip-switch-v0": {
        "demo": (0.40, 160_000),
        "bc": (0.80, 160_000),
        "sail": (0.90, 160_000),
        "fd": (0.95, 120_000),
        "r2": (0.90, 120_000),
    },
    "pybullet/slide-block-v0": {
        "demo": (0.75, 300_000),
        "bc": (0.75, 300_000),
        "sail": (0.80, 300_000),
        "fd": (0.80, 300_000),
        "r2": (0.75, 300_000),
    },
}


def paper_cell(task: str, method: str) -> str:
    """The paper's "final / iterations" for ``method`` on ``task``, or "–" where the paper has none.

    Example:
        >>> paper_cell("metaworld/reach-v3", "r2"), paper_cell("pybullet/slide-block-v0", "fd")
        ('0.90 / 25k', '0.80 / 300k')
        >>> paper_cell("metaworld/reach-v3", "stir2"), paper_cell("my/task", "r2")
        ('–', '–')
    """
    found = PAPER_TABLE1.get(task, {}).get(method)
    return f"{found[0]:.2f} / {found[1] // 1000}k" if found else "–"
