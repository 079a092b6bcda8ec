"""Scripted experts of every task, by suite: Meta-World's ``metaworld.policies``, PyBullet's waypoint plans.

:func:`for_task` dispatches on the task's prefix through :data:`FACTORIES`; a new suite is one line there.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap._deps import require
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks.names import metaworld_name
from r2wrap.tasks.registry import resolve_task

__all__ = ["FACTORIES", "Expert", "for_task"]

#: The expert of each suite, ``"module:callable"`` built as ``callable(task, noise=, seed=)`` and
#: imported on first use. The ``robotics/`` suite's goes after ``pybullet``.
FACTORIES: dict[str, str] = {
    "metaworld": "r2wrap.experts:Expert",
    "pybullet": "r2wrap.tasks.pybullet.experts:WaypointExpert",
    "robotics": "r2wrap.tasks.robotics_experts:FetchExpert",
}


class Expert:
    """``obs -> action``: Meta-World's scripted policy, plus optional Gaussian noise, clipped to [-1, 1].

    Note:
        Meta-World's policies return actions far outside the action space (up to ~25 on
        ``handle-pull-side-v3``); the Sawyer env clips the arm's part itself, but a dataset must hold
        the action that was applied, so the action is clipped here, after the noise.

    Args:
        task: a task name (``"metaworld/reach-v3"``).
        noise: standard deviation of the Gaussian noise added to each action dim (≥ 0).
        seed: seed of the noise (None: fresh entropy).
    """

    def __init__(self, task: str, noise: float = 0.0, seed: int | None = None) -> None:
        name = metaworld_name(task)
        if isinstance(noise, bool) or not isinstance(noise, int | float) or not math.isfinite(noise) or noise < 0:
            raise InvalidParameterError(f"`noise` should be a finite number >= 0. Received {noise!r}")
        policies = require("metaworld.policies")
        self.task, self.noise = f"metaworld/{name}", float(noise)
        self.policy: Any = policies.ENV_POLICY_MAP[name]()
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs: ArrayLike) -> NDArray[np.float32]:
        """The action for one observation (39,), float32 in [-1, 1]."""
        action = np.asarray(self.policy.get_action(np.asarray(obs, dtype=np.float64)), dtype=np.float64)
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, size=action.shape)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    def __repr__(self) -> str:
        return f"Expert({self.task!r}, noise={self.noise})"


def for_task(task: str, noise: float = 0.0, seed: int | None = None) -> Callable[[ArrayLike], NDArray[np.float32]]:
    """The scripted expert of a task, as a function ``obs -> action``.

    Note:
        The expert comes from the task's suite (:data:`FACTORIES`): Meta-World's scripted policy
        (:class:`Expert`) or a PyBullet waypoint plan
        (:class:`~r2wrap.tasks.pybullet.experts.WaypointExpert`). Each has a ``rng`` attribute, the
        generator of its noise.

    Example:
        >>> from r2wrap.tasks import make_env
        >>> env = make_env("metaworld/reach-v3", seed=0)
        >>> expert = for_task("metaworld/reach-v3")
        >>> obs, _ = env.reset()
        >>> for step in range(150):
        ...     obs, reward, terminated, truncated, info = env.step(expert(obs))
        ...     if terminated or truncated:
        ...         break
        >>> terminated, reward
        (True, 100.0)

    Args:
        task: a task name of :data:`r2wrap.tasks.TASKS`.
        noise: standard deviation of Gaussian action noise (0: the scripted policy as is).
        seed: seed of the noise.

    Raises:
        InvalidParameterError: an unknown task or a negative noise.
        DependencyNotInstalled: the suite's simulator is not installed.
    """
    name = resolve_task(task)
    module, _, attr = FACTORIES[name.split("/", 1)[0]].partition(":")
    factory = getattr(importlib.import_module(module), attr)
    return factory(name, noise=noise, seed=seed)  # type: ignore[no-any-return]
