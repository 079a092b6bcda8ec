"""The PyBullet suite's task names and time limits (no PyBullet import)."""

from __future__ import annotations

from typing import Any

__all__ = ["PYBULLET_LIMITS"]

#: Steps before the time limit truncates an episode: 100, as the paper's RLBench episodes. The
#: scripted experts' longest successes over 100 seeds are 21, 23, 28 and 74 steps
#: (datasets/pybullet_experts.py).
PYBULLET_LIMITS: dict[str, int] = dict.fromkeys(
    ("reach-target-v0", "push-button-v0", "flip-switch-v0", "slide-block-v0"), 100
)


def __getattr__(name: str) -> Any:
    from r2wrap.tasks._deprecated import check_moved, moved

    check_moved(__name__, name, ("PYBULLET",))
    from r2wrap.tasks import pybullet  # the suite's entry is its package's

    return moved(__name__, name, pybullet)
