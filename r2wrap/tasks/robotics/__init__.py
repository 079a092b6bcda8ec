"""Gymnasium-Robotics' Fetch tasks (``robotics/<Fetch task>``): the suite's entry.

Importing this package does not import Gymnasium-Robotics; building a task needs
``pip install "r2wrap[robotics]"``. The env is :class:`r2wrap.tasks.robotics.env.FetchTask`, the
expert :class:`r2wrap.tasks.robotics.experts.FetchExpert`.
"""

from __future__ import annotations

from typing import Any

from r2wrap.tasks._deprecated import check_moved, moved
from r2wrap.tasks._suite import Suite
from r2wrap.tasks.robotics.experts import FetchExpert
from r2wrap.tasks.robotics.names import FETCH_TASKS

__all__ = ["FETCH_TASKS", "ROBOTICS"]

#: The Gymnasium-Robotics suite: ``robotics/<Fetch task>``.
ROBOTICS = Suite(
    prefix="robotics",
    limits=FETCH_TASKS,
    gym_prefix="r2wrap/Robotics-",
    entry_point="r2wrap.tasks.robotics.env:FetchTask",
    # success_reward goes to both the env (compute_reward, for HER) and the R² wrapper (make_env
    # hands an option to each side that names it).
    env_options=("render_mode", "width", "height", "success_reward"),
    requirement="robotics",
    expert=FetchExpert,
    simulator="gymnasium_robotics",
)


def __getattr__(name: str) -> Any:
    # FetchTask was this module's before the suite became a package; the env specs of datasets built
    # then name "r2wrap.tasks.robotics:FetchTask" as their entry point.
    check_moved(__name__, name, ("FetchTask",))
    from r2wrap.tasks.robotics import env

    return moved(__name__, name, env)
