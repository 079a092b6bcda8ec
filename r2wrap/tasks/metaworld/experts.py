"""Meta-World's scripted experts: ``metaworld.policies`` as ``obs -> action``, and r2wrap's own versions.

:class:`Expert` is the suite's expert (:data:`r2wrap.tasks.METAWORLD`'s ``expert``); version 0 is
Meta-World's scripted policy, a later version one of :data:`POLICY_VERSIONS`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from r2wrap._deps import require
from r2wrap.tasks._suite import ScriptedExpert, check_expert_version
from r2wrap.tasks.metaworld.env import GOAL, HAND
from r2wrap.tasks.metaworld.names import metaworld_name

__all__ = ["FINGERS_BELOW_HAND", "POLICY_VERSIONS", "Expert", "FingersReachPolicy"]

#: Where Meta-World's reach success is measured (``tcp_center``, the fingers' centre) against the
#: hand position the observation holds: 4.5 cm below it (the gripper's orientation is fixed).
FINGERS_BELOW_HAND = np.array([0.0, 0.0, -0.045])


class FingersReachPolicy:
    """Meta-World's reach-v3 policy with the fingers' centre, not the hand, driven to the goal.

    Note:
        Meta-World's ``SawyerReachV3Policy`` moves the observed hand to the goal
        (``5 · (goal − hand)``, clipped). Success is measured from the fingers' centre, 4.5 cm
        below the hand, within 5 cm of the goal, so that policy's resting point lies 5 mm inside the
        edge of the success sphere: an imitating policy that comes from below and falls short by
        5 mm in height stops just outside, as every near miss of ``studies/failure-distance/``
        does. This one aims the hand 4.5 cm above the goal, the sphere's centre, with the same gain.

    Example:
        >>> obs = np.zeros(39); obs[0:3] = [0.0, 0.6, 0.2]; obs[36:39] = [0.0, 0.6, 0.1]
        >>> FingersReachPolicy().get_action(obs).round(3).tolist()  # down 5.5 cm, times the gain 5
        [0.0, 0.0, -0.275, 0.0]
    """

    def get_action(self, obs: NDArray[np.float64]) -> NDArray[np.float64]:
        """The action for one raw observation (39,): hand delta (3) and a zero grab effort."""
        hand, goal = np.asarray(obs[HAND], np.float64), np.asarray(obs[GOAL], np.float64)
        delta = np.clip(5.0 * (goal - FINGERS_BELOW_HAND - hand), -1.0, 1.0)
        return np.concatenate([delta, [0.0]])


# The shipped dataset r2wrap/metaworld-reach-v3/expert-v1 names its policy (``algorithm_name``) by the
# class's module and name, as r2wrap.datasets.build reads them; a rebuild must give the same metadata.
FingersReachPolicy.__module__ = "r2wrap.experts"
# doctest collects a class only from the module its __module__ names: run this one's example here.
__test__ = {"FingersReachPolicy": FingersReachPolicy}

#: The expert versions beyond 0 (Meta-World's scripted policy), by task name (without the prefix):
#: version -> the policy class that replaces Meta-World's. A dataset's id carries its version
#: (``.../expert-v1``).
POLICY_VERSIONS: dict[str, dict[int, type]] = {"reach-v3": {1: FingersReachPolicy}}


class Expert(ScriptedExpert):
    """``obs -> action``: Meta-World's scripted policy, plus optional Gaussian noise, clipped to [-1, 1].

    Note:
        Meta-World's policies return actions far outside the action space (up to ~25 on
        ``handle-pull-side-v3``); the Sawyer env clips the arm's part itself, but a dataset must hold
        the action that was applied, so the action is clipped here, after the noise.

    Args:
        task: a task name (``"metaworld/reach-v3"``).
        noise: standard deviation of the Gaussian noise added to each action dim (≥ 0).
        seed: seed of the noise (None: fresh entropy).
        version: 0, Meta-World's scripted policy; a version of ``POLICY_VERSIONS`` (reach-v3's 1:
            :class:`FingersReachPolicy`).

    Raises:
        InvalidParameterError: a negative noise, or a version the task does not have.
    """

    def __init__(self, task: str, noise: float = 0.0, seed: int | None = None, version: int = 0) -> None:
        name = metaworld_name(task)  # Meta-World's policies are looked up by name, not in `plans`
        self._start(f"metaworld/{name}", noise, seed)
        check_expert_version(self.task, version, POLICY_VERSIONS.get(name, {}))
        policies = require("metaworld.policies")
        self.version = int(version)
        own = POLICY_VERSIONS.get(name, {}).get(version)
        self.policy: Any = own() if own is not None else policies.ENV_POLICY_MAP[name]()

    def plan_action(self, obs: ArrayLike) -> NDArray[np.float64]:
        """The policy's action for one observation (39,)."""
        return np.asarray(self.policy.get_action(np.asarray(obs, dtype=np.float64)), dtype=np.float64)

    def __repr__(self) -> str:
        version = f", version={self.version}" if self.version else ""
        return f"Expert({self.task!r}, noise={self.noise}{version})"
