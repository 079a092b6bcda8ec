"""Scripted experts of the PyBullet tasks: waypoint plans read off the observation.

Like RLBench's demos, each expert follows a few waypoints (above the object, onto it, through it).
It is a pure function of the observation (the phase is read from where the gripper and the
objects are), so it needs no reset between episodes and a dataset's episode can be replayed from
its seed and actions alone.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap.tasks._suite import ScriptedExpert
from r2wrap.tasks.pybullet.robot import MAX_STEP, OBS_DIM

__all__ = ["PLANS", "WaypointExpert"]

Vec = NDArray[np.float64]
_EE = slice(18, 21)  # the gripper position in an observation
_CLOSED = -1.0  # every plan pushes with closed fingers


def _toward(ee: Vec, goal: Vec, speed: float = 1.0) -> Vec:
    """The (dx, dy, dz) action that moves the gripper to ``goal``: proportional, at most ``speed``."""
    delta = (goal - ee) / MAX_STEP
    norm = float(np.linalg.norm(delta))
    return delta if norm <= speed else delta * (speed / norm)


def _via(ee: Vec, goal: Vec, clearance: float, tolerance: float = 0.01) -> Vec:
    """Go to ``goal`` from above: rise to ``clearance``, move over it, then descend.

    Low down, a small sideways error (up to 3 ``tolerance``) is corrected at the current height
    instead of by rising again, which would loop: descending drifts sideways a little.
    """
    err = float(np.linalg.norm(ee[:2] - goal[:2]))
    if err <= tolerance:
        return _toward(ee, goal)
    if ee[2] < clearance - 0.01:
        if err <= 3 * tolerance:
            return _toward(ee, np.array([goal[0], goal[1], ee[2]]))
        return _toward(ee, np.array([ee[0], ee[1], clearance]))
    return _toward(ee, np.array([goal[0], goal[1], clearance]))


def reach_target(obs: Vec) -> Vec:
    """Straight to the sphere."""
    return _toward(obs[_EE], obs[OBS_DIM : OBS_DIM + 3])


def push_button(obs: Vec) -> Vec:
    """Over the cap, then straight down through it."""
    ee, cap = obs[_EE], obs[OBS_DIM : OBS_DIM + 3]
    if np.linalg.norm(ee[:2] - cap[:2]) > 0.008:
        return _via(ee, cap + np.array([0.0, 0.0, 0.06]), clearance=cap[2] + 0.06, tolerance=0.008)
    return np.array([0.0, 0.0, -1.0]) + _toward(ee, np.array([cap[0], cap[1], ee[2]]))


def flip_switch(obs: Vec) -> Vec:
    """Beside the lever on its tilted side, below the tip, then across to the other side."""
    ee, hinge, tip = obs[_EE], obs[OBS_DIM : OBS_DIM + 3], obs[OBS_DIM + 3 : OBS_DIM + 6]
    height = hinge[2] + 0.05
    in_lane = abs(ee[1] - hinge[1]) < 0.015 and abs(ee[2] - height) < 0.015
    if in_lane and ee[0] < tip[0] + 0.06:
        return _toward(ee, np.array([hinge[0] - 0.05, hinge[1], height]))
    return _via(ee, np.array([tip[0] + 0.05, hinge[1], height]), clearance=tip[2] + 0.05)


def slide_block(obs: Vec) -> Vec:
    """Behind the block on the line from the target, down, then push along the line."""
    ee, block, target = obs[_EE], obs[OBS_DIM : OBS_DIM + 3], obs[OBS_DIM + 3 : OBS_DIM + 6]
    line = target[:2] - block[:2]
    dist = float(np.linalg.norm(line))
    u = line / max(dist, 1e-9)
    rel = ee[:2] - block[:2]
    along, across = float(rel @ u), float(rel[0] * -u[1] + rel[1] * u[0])
    height = block[2]
    behind = np.append(block[:2] - 0.05 * u, height)
    if -0.075 < along < -0.03 and abs(across) < 0.012 and ee[2] < height + 0.02:
        # push: along the line, steering back onto it, slowing down near the target
        goal = np.append(block[:2] - 0.04 * u + min(dist, 0.05) * u, height)
        return _toward(ee, goal, speed=0.5)
    return _via(ee, behind, clearance=height + 0.06, tolerance=0.006)


#: Task name (without the prefix) -> its plan, ``obs -> (dx, dy, dz)``.
PLANS: dict[str, Callable[[Vec], Vec]] = {
    "reach-target-v0": reach_target,
    "push-button-v0": push_button,
    "flip-switch-v0": flip_switch,
    "slide-block-v0": slide_block,
}


class WaypointExpert(ScriptedExpert):
    """``obs -> action``: a PyBullet task's waypoint plan, plus optional Gaussian noise, clipped to [-1, 1].

    Example:
        >>> from r2wrap.tasks import make_env
        >>> env, expert = make_env("pybullet/push-button-v0", seed=0), WaypointExpert("pybullet/push-button-v0")
        >>> (obs, _), terminated, truncated = env.reset(), False, False
        >>> while not (terminated or truncated):  # the time limit ends a failure
        ...     obs, reward, terminated, truncated, info = env.step(expert(obs))
        >>> terminated, reward
        (True, 100.0)

    Args:
        task: ``"pybullet/<name>"`` (a name of :data:`~r2wrap.tasks.PYBULLET`).
        noise: standard deviation of the Gaussian noise added to each action dim (≥ 0).
        seed: seed of the noise (None: fresh entropy).

    Raises:
        InvalidParameterError: an unknown task or a bad noise.
    """

    prefix, label, plans = "pybullet", "PyBullet", PLANS

    def plan_action(self, obs: ArrayLike) -> Vec:
        """The plan's (dx, dy, dz) for one observation, with the fingers closed."""
        return np.append(self.plan(np.asarray(obs, dtype=np.float64)), _CLOSED)
