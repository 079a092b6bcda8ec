"""The PyBullet suite's names and time limits (no PyBullet import)."""

from __future__ import annotations

from r2wrap.tasks.names import Suite

__all__ = ["PYBULLET", "PYBULLET_LIMITS"]

#: Steps before the time limit truncates an episode: 100, as the paper's RLBench episodes. The
#: scripted experts' longest successes over 100 seeds are 21, 23, 28 and 74 steps
#: (benchmarks/pybullet_experts.py).
PYBULLET_LIMITS: dict[str, int] = {
    "reach-target-v0": 100,
    "push-button-v0": 100,
    "flip-switch-v0": 100,
    "slide-block-v0": 100,
}

#: The PyBullet suite: the paper's four RLBench tasks on a Franka Panda, ``pybullet/<task>``.
PYBULLET = Suite(
    prefix="pybullet",
    limits=PYBULLET_LIMITS,
    gym_prefix="r2wrap/PyBullet-",
    entry_point="r2wrap.tasks.pybullet.env:PyBulletTask",
    env_options=("render_mode", "width", "height"),
    requirement="pybullet",
)
