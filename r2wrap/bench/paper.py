"""The paper's Table 1 (Bujalance & Moutarde, AAMAS 2023): final success / iterations to converge.

Keyed by this project's task ids. The paper's RLBench rows stand beside the PyBullet rebuilds of the
same tasks (``pybullet/...``), which run at smaller budgets (``benchmarks/table1.yaml`` says why), so a
``pybullet/...`` cell compares our task with RLBench's, not the same environment.
"""

from __future__ import annotations

__all__ = ["PAPER_METHODS", "PAPER_TABLE1", "paper_cell"]

#: The paper's columns, in its order, by this project's method names: ``demo`` SAC-Demo, ``bc`` SAC-BC,
#: ``sail`` SAC-SAIL, ``fd`` SAC-fD, ``r2`` SAC-R².
PAPER_METHODS: tuple[str, ...] = ("demo", "bc", "sail", "fd", "r2")

# The paper's rows as it prints them: per column, the final success rate and the thousands of
# iterations to converge.
_ROWS: dict[str, tuple[tuple[float, int], ...]] = {
    "metaworld/reach-v3": ((0.90, 25), (0.95, 15), (0.90, 25), (0.95, 15), (0.90, 25)),
    "metaworld/button-press-v3": ((0.80, 25), (1.0, 5), (0.85, 25), (0.90, 15), (0.85, 15)),
    "metaworld/drawer-close-v3": ((1.0, 15), (1.0, 10), (1.0, 10), (1.0, 10), (1.0, 15)),
    "metaworld/sweep-into-v3": ((0.0, 50), (0.40, 50), (0.30, 50), (0.30, 50), (0.30, 50)),
    "pybullet/reach-target-v0": ((1.0, 95), (1.0, 95), (1.0, 90), (1.0, 70), (1.0, 70)),
    "pybullet/push-button-v0": ((0.60, 170), (0.70, 170), (0.95, 140), (0.95, 140), (0.95, 140)),
    "pybullet/flip-switch-v0": ((0.40, 160), (0.80, 160), (0.90, 160), (0.95, 120), (0.90, 120)),
    "pybullet/slide-block-v0": ((0.75, 300), (0.75, 300), (0.80, 300), (0.80, 300), (0.75, 300)),
}

#: task id -> method -> (final success rate, iterations to converge), for the methods of :data:`PAPER_METHODS`.
PAPER_TABLE1: dict[str, dict[str, tuple[float, int]]] = {
    task: {method: (final, k * 1000) for method, (final, k) in zip(PAPER_METHODS, row, strict=True)}
    for task, row in _ROWS.items()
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
