"""Scripted experts of the Fetch tasks: waypoint rules on the Dict observation, no state kept.

Each rule reads Gymnasium-Robotics' observation layout (``observation``: gripper position 0:3,
object position 3:6, object minus gripper 6:9, finger joints 9:11, object rotation 11:14, object
velocity relative to the gripper 14:17, object angular velocity 17:20, gripper velocity 20:23,
finger velocities 23:25; Reach has gripper position 0:3, fingers 3:5, velocities 5:10) and returns
(dx, dy, dz, gripper) in [-1, 1], where Fetch moves the gripper by ``0.05 * d`` metres a step.
Being stateless, a rule recovers by itself when the object slips: the next step re-plans from what
it sees. The success rates over 100 seeded episodes are measured by
``datasets/robotics_experts.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from r2wrap.tasks._suite import ScriptedExpert

__all__ = ["PLANS", "FetchExpert", "pick_and_place", "push", "reach", "slide"]

Vec = NDArray[np.float64]
#: Fetch's action moves the gripper by 5 cm a step at most.
STEP = 0.05
OPEN, CLOSE = 1.0, -1.0
#: How high above the block or puck (its centre) the gripper crosses over it, metres.
CLEARANCE = 0.08


def _toward(target: Vec, grip: Vec, gain: float = 1.0) -> Vec:
    """The (dx, dy, dz) that moves the gripper from ``grip`` toward ``target``, at most one step's worth.

    The move is scaled down as a whole, not clipped per axis, so its direction stays on the target.
    """
    move = gain * (target - grip) / STEP
    peak = float(np.abs(move).max())
    return move / peak if peak > 1.0 else move


def _action(move: Vec, gripper: float) -> Vec:
    return np.concatenate([move, [gripper]])


def reach(obs: Mapping[str, Any]) -> Vec:
    """FetchReach: move the gripper straight to the goal."""
    grip = np.asarray(obs["observation"], dtype=np.float64)[:3]
    return _action(_toward(np.asarray(obs["desired_goal"], dtype=np.float64), grip), 0.0)


def _behind(obj: Vec, goal: Vec, offset: float) -> tuple[Vec, Vec]:
    """The unit direction (xy) from the object to the goal, and the point ``offset`` behind the object on it."""
    d = goal[:2] - obj[:2]
    norm = float(np.linalg.norm(d))
    u = d / norm if norm > 1e-6 else np.array([1.0, 0.0])
    return u, obj[:2] - offset * u


def _line_up(grip: Vec, obj: Vec, start: Vec) -> Vec:
    """Rise, cross above the object to ``start`` (xy), then come down to the object's height.

    Rising first, before any sideways move, keeps the gripper from knocking the object when it
    lies between the gripper and ``start``.
    """
    above = obj[2] + CLEARANCE
    if np.linalg.norm(grip[:2] - start) > 0.01:
        if grip[2] < above - 0.01:
            return np.array([0.0, 0.0, 1.0])
        return _toward(np.append(start, above), grip)
    return _toward(np.append(start, obj[2]), grip)


def _push_to(o: Vec, goal: Vec, offset: float, speed: float) -> Vec:
    """Line the gripper up behind the object (seen from the goal), then push it along the line."""
    grip, obj = o[:3], o[3:6]
    u, start = _behind(obj, goal, offset)
    rel = grip[:2] - obj[:2]
    along = float(rel @ u)
    lateral = float(np.linalg.norm(rel - along * u))
    low = obj[2]
    if along < -0.6 * offset and lateral < 0.012 and abs(grip[2] - low) < 0.01:
        # In line and low: push, aiming the gripper where it stands when the object is on the goal.
        target = np.append(goal[:2] - offset * u, low)
        return _toward(target, grip, gain=speed)
    return _line_up(grip, obj, start)


def push(obs: Mapping[str, Any]) -> Vec:
    """FetchPush: get behind the block as seen from the goal, then push it onto the goal."""
    o = np.asarray(obs["observation"], dtype=np.float64)
    goal = np.asarray(obs["desired_goal"], dtype=np.float64)
    return _action(_push_to(o, goal, offset=0.045, speed=1.0), 0.0)


def pick_and_place(obs: Mapping[str, Any]) -> Vec:
    """FetchPickAndPlace: above the block with the fingers open, down, close, carry it to the goal."""
    o = np.asarray(obs["observation"], dtype=np.float64)
    goal = np.asarray(obs["desired_goal"], dtype=np.float64)
    grip, obj, rel, fingers = o[:3], o[3:6], o[6:9], float(o[9] + o[10])
    held = np.linalg.norm(rel) < 0.02 and fingers < 0.07
    if held:
        return _action(_toward(goal, grip), CLOSE)
    if np.linalg.norm(rel[:2]) > 0.01:
        above = np.append(obj[:2], obj[2] + 0.06)
        if grip[2] < obj[2] + 0.03 and np.linalg.norm(rel[:2]) < 0.04:  # rise before moving over the block
            return _action(np.array([0.0, 0.0, 1.0]), OPEN)
        return _action(_toward(above, grip), OPEN)
    if rel[2] < -0.005:  # above it: go down, fingers open
        return _action(_toward(obj, grip), OPEN)
    return _action(np.zeros(3), CLOSE)


#: The puck's deceleration on FetchSlide's table, metres per step per step (measured: about
#: 1.5 mm/step of speed lost each step at the speeds of a push).
SLIDE_DECELERATION = 0.0015
#: Beyond this distance (metres, gripper to puck centre) the gripper no longer touches the puck.
CONTACT = 0.06


def slide(obs: Mapping[str, Any]) -> Vec:
    """FetchSlide: line up behind the puck, push it toward the goal and let go once it will coast there.

    A sliding puck slows down at a nearly constant rate a, so from speed v it coasts about v²/(2a):
    the gripper pushes it until its speed toward the goal reaches sqrt(2·a·D) for the distance D
    left, then holds still and lets it slide. A sliding puck out of the gripper's touch is left
    alone; one that stops short is pushed again. This is the weakest of the four experts (about two
    episodes in three, ``datasets/robotics_experts.py``): the puck does not slow down evenly (its
    speed across the main axis of travel lasts longer than along it, and it slows less at low
    speed), so it curves and its stopping point scatters; aiming corrections tried for that (halving
    or enlarging the cross-axis aim, other decelerations) did not do better.
    """
    o = np.asarray(obs["observation"], dtype=np.float64)
    goal = np.asarray(obs["desired_goal"], dtype=np.float64)
    grip, puck = o[:3], o[3:6]
    velocity = (o[14:17] + o[20:23])[:2]  # the puck's own displacement a step (Fetch gives it relative)
    offset = goal[:2] - puck[:2]
    u = offset / max(float(np.linalg.norm(offset)), 1e-6)
    needed = math.sqrt(2.0 * SLIDE_DECELERATION * float(np.linalg.norm(offset)))
    sliding = float(np.linalg.norm(velocity)) > 0.004
    if float(velocity @ u) >= needed or (sliding and float(np.linalg.norm(grip[:2] - puck[:2])) > CONTACT):
        return _action(np.zeros(3), 0.0)
    rel = grip[:2] - puck[:2]
    along = float(rel @ u)
    lateral = float(np.linalg.norm(rel - along * u))
    if along < -0.03 and lateral < 0.01 and abs(grip[2] - puck[2]) < 0.012:
        # In line and low: push toward the goal.
        return _action(np.append(u, (puck[2] - grip[2]) / STEP), 0.0)
    return _action(_line_up(grip, puck, puck[:2] - 0.05 * u), 0.0)


#: The plan of each Fetch task (Gymnasium-Robotics name).
PLANS: dict[str, Callable[[Mapping[str, Any]], Vec]] = {
    "FetchReach-v4": reach,
    "FetchPush-v4": push,
    "FetchSlide-v4": slide,
    "FetchPickAndPlace-v4": pick_and_place,
}


class FetchExpert(ScriptedExpert):
    """``obs -> action``: the scripted plan of a Fetch task, plus optional Gaussian noise, clipped to [-1, 1].

    Note:
        The plans are :func:`reach`, :func:`push`, :func:`slide` and :func:`pick_and_place`. The noise
        is drawn from ``rng`` (a ``numpy.random.Generator``; a dataset build sets it per episode).

    Example:
        >>> from r2wrap.tasks import make_env
        >>> env = make_env("robotics/FetchReach-v4", seed=0, gamma=0.95)
        >>> expert = FetchExpert("robotics/FetchReach-v4")
        >>> obs, _ = env.reset()
        >>> for step in range(50):
        ...     obs, reward, terminated, truncated, info = env.step(expert(obs))
        ...     if terminated or truncated:
        ...         break
        >>> terminated, reward, step < 10
        (True, 100.0, True)

    Args:
        task: a Fetch task name (``"robotics/FetchPush-v4"``).
        noise: standard deviation of the Gaussian noise added to each action dim (≥ 0).
        seed: seed of the noise (None: fresh entropy).

    Raises:
        InvalidParameterError: an unknown task or a negative noise.
    """

    prefix, label, plans = "robotics", "Fetch", PLANS
