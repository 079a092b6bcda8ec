"""The PyBullet suite's names and time limits (no PyBullet import)."""

from __future__ import annotations

from r2wrap.tasks.names import Suite

__all__ = ["PYBULLET", "PYBULLET_LIMITS"]

#: Steps before the time limit truncates an episode (the scripted experts' longest episodes are
#: measured by benchmarks/pybullet_experts.py; each limit leaves them room).
PYBULLET_LIMITS: dict[str, int] = {
    "reach-target-v0": 100,
    "push-button-v0": 100,
    "flip-switch-v0": 100,
    "slide-block-v0": 150,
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
