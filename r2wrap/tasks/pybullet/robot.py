"""The Franka Panda of ``pybullet_data``, driven by end-effector deltas through inverse kinematics."""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ARM_JOINTS",
    "DOWN",
    "EE_LINK",
    "FINGER_JOINTS",
    "FINGER_OPEN",
    "HOME",
    "MAX_STEP",
    "OBS_DIM",
    "POSITION_GAIN",
    "WORKSPACE_HIGH",
    "WORKSPACE_LOW",
    "Panda",
    "bullet",
    "quiet_stdout",
]

#: The seven arm joints and the two finger joints of ``franka_panda/panda.urdf``.
ARM_JOINTS: tuple[int, ...] = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS: tuple[int, ...] = (9, 10)
#: ``panda_grasptarget``: the point between the fingertips, the "gripper position" of observations.
EE_LINK = 11
#: Arm angles with the gripper pointing down at (0.45, 0, 0.30) (solved once by IK from a bent pose).
HOME: tuple[float, ...] = (0.0, -0.2622, 0.0, -2.4279, 0.0, 2.1655, 0.7854)
#: The gripper points straight down (a half turn about x).
DOWN: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
#: Where the gripper target is kept (metres, the robot's base at the origin, the floor at z = 0).
WORKSPACE_LOW: NDArray[np.float64] = np.array([0.25, -0.40, 0.005])
WORKSPACE_HIGH: NDArray[np.float64] = np.array([0.75, 0.40, 0.50])
#: Metres the gripper target moves per step at action ±1.
MAX_STEP = 0.02
#: Finger opening (each finger, metres) at gripper action +1; -1 closes them.
FINGER_OPEN = 0.04
#: Gain of the arm's position motors: PyBullet's default 0.1 covers half the commanded step in one
#: env step, 0.2 about 80 % without overshoot (0.5 overshoots).
POSITION_GAIN = 0.2
#: Robot part of an observation: 9 joint angles, 9 joint speeds, gripper position (3) and quaternion (4).
OBS_DIM = 25

_MOVABLE = ARM_JOINTS + FINGER_JOINTS
_ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout and stderr (PyBullet prints its build time on import, ``argv[0]=`` on connect)."""
    fds = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, OSError, ValueError):  # a capture without a file descriptor
            stream.flush()
            fds.append(stream.fileno())
    saved = [os.dup(fd) for fd in fds]
    try:
        with open(os.devnull, "w") as null:
            for fd in fds:
                os.dup2(null.fileno(), fd)
            yield
    finally:
        for fd, copy in zip(fds, saved, strict=True):
            os.dup2(copy, fd)
            os.close(copy)


def bullet() -> Any:
    """Import ``pybullet`` or raise :class:`~r2wrap.errors.DependencyNotInstalled` with the install hint."""
    from r2wrap.errors import DependencyNotInstalled

    try:
        with quiet_stdout():
            import pybullet
    except ImportError as exc:
        raise DependencyNotInstalled('pybullet is not installed; run `pip install "r2wrap[pybullet]"`') from exc
    return pybullet


class Panda:
    """The arm in one PyBullet client: home pose, IK control, observation.

    Args:
        client: a ``pybullet_utils.bullet_client.BulletClient``.
    """

    def __init__(self, client: Any) -> None:
        import pybullet_data

        self.client = client
        self.id = client.loadURDF(
            f"{pybullet_data.getDataPath()}/franka_panda/panda.urdf", useFixedBase=True, basePosition=[0, 0, 0]
        )
        info = [client.getJointInfo(self.id, j) for j in _MOVABLE]
        self.lower = [float(i[8]) for i in info]
        self.upper = [float(i[9]) for i in info]
        self.ranges = [u - lo for u, lo in zip(self.upper, self.lower, strict=True)]
        self.rest = [*HOME, 0.0, 0.0]
        for finger in FINGER_JOINTS:
            client.changeDynamics(self.id, finger, lateralFriction=1.0)
        self.home()

    def home(self) -> None:
        """Put the arm at :data:`HOME` with closed fingers, at rest, motors holding it there."""
        for joint, angle in zip(_MOVABLE, self.rest, strict=True):
            self.client.resetJointState(self.id, joint, angle, 0.0)
        self._drive(np.asarray(HOME), 0.0)

    def _drive(self, arm: NDArray[np.float64], finger: float) -> None:
        c = self.client
        c.setJointMotorControlArray(
            self.id,
            ARM_JOINTS,
            c.POSITION_CONTROL,
            targetPositions=list(arm),
            forces=list(_ARM_FORCES),
            positionGains=[POSITION_GAIN] * len(ARM_JOINTS),
        )
        c.setJointMotorControlArray(
            self.id, FINGER_JOINTS, c.POSITION_CONTROL, targetPositions=[finger, finger], forces=[20.0, 20.0]
        )

    def ee_position(self) -> NDArray[np.float64]:
        """The gripper position (between the fingertips)."""
        return np.asarray(self.client.getLinkState(self.id, EE_LINK)[4], dtype=np.float64)

    def act(self, action: NDArray[np.float64]) -> None:
        """Set the motor targets for ``action`` = (dx, dy, dz, gripper) in [-1, 1].

        The gripper target is the measured gripper position plus ``MAX_STEP * action[:3]``, kept
        inside the workspace (so a blocked arm does not wind up); IK solves the arm angles for it
        with the gripper pointing down, the null space pulled towards :data:`HOME`.
        """
        target = np.clip(self.ee_position() + MAX_STEP * action[:3], WORKSPACE_LOW, WORKSPACE_HIGH)
        angles = self.client.calculateInverseKinematics(
            self.id,
            EE_LINK,
            list(target),
            DOWN,
            lowerLimits=self.lower,
            upperLimits=self.upper,
            jointRanges=self.ranges,
            restPoses=self.rest,
            maxNumIterations=20,
        )
        self._drive(np.asarray(angles[:7]), FINGER_OPEN * (float(action[3]) + 1.0) / 2.0)

    def observe(self) -> NDArray[np.float64]:
        """Joint angles (9), joint speeds (9), gripper position (3) and orientation quaternion (4)."""
        states = self.client.getJointStates(self.id, _MOVABLE)
        link = self.client.getLinkState(self.id, EE_LINK)
        return np.concatenate([[s[0] for s in states], [s[1] for s in states], link[4], link[5]], dtype=np.float64)
