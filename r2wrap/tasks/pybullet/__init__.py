"""The paper's four RLBench tasks rebuilt in PyBullet on a Franka Panda (``pybullet/<task>``): the suite's entry.

Importing this package does not import PyBullet; building a task needs ``pip install "r2wrap[pybullet]"``.
The env is :class:`r2wrap.tasks.pybullet.env.PyBulletTask`, the expert
:class:`r2wrap.tasks.pybullet.experts.WaypointExpert`.
"""

from __future__ import annotations

from r2wrap.tasks._suite import Suite
from r2wrap.tasks.pybullet.experts import WaypointExpert
from r2wrap.tasks.pybullet.names import PYBULLET_LIMITS

__all__ = ["PYBULLET", "PYBULLET_LIMITS"]

#: The PyBullet suite: the paper's four RLBench tasks on a Franka Panda, ``pybullet/<task>``.
PYBULLET = Suite(
    prefix="pybullet",
    limits=PYBULLET_LIMITS,
    gym_prefix="r2wrap/PyBullet-",
    entry_point="r2wrap.tasks.pybullet.env:PyBulletTask",
    env_options=("render_mode", "width", "height"),
    requirement="pybullet",
    expert=WaypointExpert,
    simulator="pybullet",
)
