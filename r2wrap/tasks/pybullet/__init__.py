"""The paper's four RLBench tasks rebuilt in PyBullet on a Franka Panda (``pybullet/<task>``).

Importing this package does not import PyBullet; building a task needs ``pip install "r2wrap[pybullet]"``.
"""

from __future__ import annotations

from r2wrap.tasks.pybullet.names import PYBULLET, PYBULLET_LIMITS

__all__ = ["PYBULLET", "PYBULLET_LIMITS"]
