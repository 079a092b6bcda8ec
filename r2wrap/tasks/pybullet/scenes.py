"""The four scenes (objects, placement, observation, success), built from primitive shapes.

Every object is made with ``createMultiBody`` from boxes and spheres, so no URDF beyond the
robot's is needed. Lengths are metres, angles radians; the floor is z = 0 and the robot's base
stands at the origin, facing +x.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["SCENES", "FlipSwitch", "PushButton", "ReachTarget", "Scene", "SlideBlock"]

Vec = NDArray[np.float64]

_ROT = (0.0, 0.0, 0.0, 1.0)
#: Where the gripper starts (the robot's HOME pose): a scene never places its goal so close to it
#: that the task starts solved.
_START = np.array([0.45, 0.0, 0.30])


class Scene:
    """One task's objects. Subclasses build, place, observe and judge them.

    Note:
        The env rebuilds the scene's bodies at every reset (:meth:`build`, after removing the old
        ones): PyBullet's ``restoreState`` does not restore the warm-start impulses of joint motors
        and limits, so a body kept across episodes would make an episode depend on the ones before
        it. The shapes are made once per client and reused.

    Attributes:
        obs_dim: the size of :meth:`observe`'s vector (3 per object position).
        camera: (target, distance, yaw, pitch) of the rendering camera.
        bodies: the ids of the bodies :meth:`build` made.
    """

    obs_dim: ClassVar[int] = 3
    camera: ClassVar[tuple[tuple[float, float, float], float, float, float]] = ((0.42, 0.0, 0.2), 1.05, 35.0, -30.0)

    def __init__(self) -> None:
        self.bodies: list[int] = []
        self._shapes: dict[tuple[Any, ...], int] = {}

    def _shape(self, c: Any, visual: bool, geom: str, **kwargs: Any) -> int:
        """A collision (or visual) shape, made once per env and reused by every rebuild."""
        key = (visual, geom, *sorted((k, tuple(v) if isinstance(v, list | tuple) else v) for k, v in kwargs.items()))
        if key not in self._shapes:
            make = c.createVisualShape if visual else c.createCollisionShape
            self._shapes[key] = make(getattr(c, geom), **kwargs)
        return self._shapes[key]

    def _box(
        self, c: Any, half: tuple[float, ...], rgba: tuple[float, ...], collide: bool = True, **frame: Any
    ) -> tuple[int, int]:
        col = self._shape(c, False, "GEOM_BOX", halfExtents=half, **frame) if collide else -1
        vis_frame = {"visualFramePosition": frame["collisionFramePosition"]} if frame else {}
        vis = self._shape(c, True, "GEOM_BOX", halfExtents=half, rgbaColor=rgba, **vis_frame)
        return col, vis

    def _body(self, c: Any, **kwargs: Any) -> int:
        body = int(c.createMultiBody(**kwargs))
        self.bodies.append(body)
        return body

    def _hinged(
        self,
        c: Any,
        base: tuple[int, int],
        link: tuple[int, int],
        *,
        height: float,
        mass: float,
        offset: list[float],
        frame: list[float],
        joint: int,
        axis: list[float],
    ) -> int:
        """A fixed base (collision, visual shapes) at ``height`` with one moving link on one ``joint``."""
        return self._body(
            c,
            baseMass=0,
            baseCollisionShapeIndex=base[0],
            baseVisualShapeIndex=base[1],
            basePosition=[0.5, 0.0, height],
            linkMasses=[mass],
            linkCollisionShapeIndices=[link[0]],
            linkVisualShapeIndices=[link[1]],
            linkPositions=[offset],
            linkOrientations=[_ROT],
            linkInertialFramePositions=[frame],
            linkInertialFrameOrientations=[_ROT],
            linkParentIndices=[0],
            linkJointTypes=[joint],
            linkJointAxis=[axis],
        )

    def build(self, c: Any) -> None:
        """Create the bodies in client ``c`` (every reset; record them in :attr:`bodies`)."""
        raise NotImplementedError

    def place(self, c: Any, rng: np.random.Generator) -> None:
        """Put the objects at a random placement drawn from ``rng`` (every reset)."""
        raise NotImplementedError

    def observe(self, c: Any) -> Vec:
        """The 3-D positions of the task objects, flattened."""
        raise NotImplementedError

    def success(self, c: Any, gripper: Vec) -> bool:
        """Whether the task is solved now (``gripper``: the gripper position)."""
        raise NotImplementedError


class ReachTarget(Scene):
    """A red sphere (visual only) at a random reachable position; success within 4 cm of it."""

    RADIUS = 0.04
    LOW = np.array([0.35, -0.25, 0.05])
    HIGH = np.array([0.65, 0.25, 0.35])

    def build(self, c: Any) -> None:
        vis = self._shape(c, True, "GEOM_SPHERE", radius=0.025, rgbaColor=(0.9, 0.1, 0.1, 1.0))
        self.target = self._body(c, baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=vis)

    def place(self, c: Any, rng: np.random.Generator) -> None:
        while True:  # rejection keeps the start unsolved; the loop draws from rng only, so it is seeded
            pos = rng.uniform(self.LOW, self.HIGH)
            if np.linalg.norm(pos - _START) > 0.1:
                break
        c.resetBasePositionAndOrientation(self.target, pos.tolist(), _ROT)
        self.pos = pos

    def observe(self, c: Any) -> Vec:
        return np.asarray(self.pos, dtype=np.float64)

    def success(self, c: Any, gripper: Vec) -> bool:
        return bool(np.linalg.norm(gripper - self.pos) < self.RADIUS)


class PushButton(Scene):
    """A button cap on a prismatic spring joint above a housing; success once pressed 12 mm (of 20 mm)."""

    TRAVEL = 0.02
    PRESSED = 0.012
    SPRING_FORCE = 6.0  # newtons the spring (a position motor at 0) resists with
    LOW = np.array([0.40, -0.20])
    HIGH = np.array([0.62, 0.20])

    def build(self, c: Any) -> None:
        housing = self._box(c, (0.04, 0.04, 0.015), (0.3, 0.3, 0.3, 1.0))
        cap = self._box(c, (0.022, 0.022, 0.01), (0.9, 0.1, 0.1, 1.0))
        self.body = self._hinged(
            c,
            housing,
            cap,
            height=0.015,
            mass=0.05,
            offset=[0.0, 0.0, 0.025],
            frame=[0.0, 0.0, 0.0],
            joint=c.JOINT_PRISMATIC,
            axis=[0.0, 0.0, 1.0],
        )
        c.changeDynamics(self.body, 0, jointLowerLimit=-self.TRAVEL, jointUpperLimit=0.0)

    def place(self, c: Any, rng: np.random.Generator) -> None:
        xy = rng.uniform(self.LOW, self.HIGH)
        c.resetBasePositionAndOrientation(self.body, [xy[0], xy[1], 0.015], _ROT)
        c.resetJointState(self.body, 0, 0.0, 0.0)
        c.setJointMotorControl2(self.body, 0, c.POSITION_CONTROL, targetPosition=0.0, force=self.SPRING_FORCE)

    def travel(self, c: Any) -> float:
        """How far (metres, ≥ 0) the cap is pressed in."""
        return -float(c.getJointState(self.body, 0)[0])

    def observe(self, c: Any) -> Vec:
        return np.asarray(c.getLinkState(self.body, 0)[4], dtype=np.float64)

    def success(self, c: Any, gripper: Vec) -> bool:
        return self.travel(c) >= self.PRESSED


class FlipSwitch(Scene):
    """A lever on a hinge (axis y), tilted +0.5 rad towards +x; success once rotated past -0.2 rad."""

    START = 0.5
    FLIPPED = -0.2
    HINGE_HEIGHT = 0.04
    LEVER = 0.08
    FRICTION = 0.05  # newton-metres of hinge friction: the lever stays where it is pushed
    LOW = np.array([0.42, -0.20])
    HIGH = np.array([0.58, 0.20])
    obs_dim = 6

    def build(self, c: Any) -> None:
        housing = self._box(c, (0.03, 0.04, 0.02), (0.3, 0.3, 0.3, 1.0))
        frame = [0.0, 0.0, self.LEVER / 2]
        lever = self._box(c, (0.008, 0.012, self.LEVER / 2), (0.9, 0.6, 0.1, 1.0), collisionFramePosition=frame)
        self.body = self._hinged(
            c,
            housing,
            lever,
            height=0.02,
            mass=0.02,
            offset=[0.0, 0.0, self.HINGE_HEIGHT - 0.02],
            frame=frame,
            joint=c.JOINT_REVOLUTE,
            axis=[0.0, 1.0, 0.0],
        )
        c.changeDynamics(self.body, 0, jointLowerLimit=-self.START, jointUpperLimit=self.START)

    def place(self, c: Any, rng: np.random.Generator) -> None:
        xy = rng.uniform(self.LOW, self.HIGH)
        c.resetBasePositionAndOrientation(self.body, [xy[0], xy[1], 0.02], _ROT)
        c.resetJointState(self.body, 0, self.START, 0.0)
        c.setJointMotorControl2(self.body, 0, c.VELOCITY_CONTROL, targetVelocity=0.0, force=self.FRICTION)
        self.hinge = np.array([xy[0], xy[1], self.HINGE_HEIGHT])

    def angle(self, c: Any) -> float:
        """The lever's angle (radians; +0.5 at the start, flipped below -0.2)."""
        return float(c.getJointState(self.body, 0)[0])

    def observe(self, c: Any) -> Vec:
        a = self.angle(c)
        tip = self.hinge + self.LEVER * np.array([np.sin(a), 0.0, np.cos(a)])
        return np.concatenate([self.hinge, tip])

    def success(self, c: Any, gripper: Vec) -> bool:
        return self.angle(c) <= self.FLIPPED


class SlideBlock(Scene):
    """A 5 cm block and a green target square (visual only); success with the block's centre within 3 cm of it."""

    HALF = 0.025
    RADIUS = 0.03
    LOW = np.array([0.42, -0.18])
    HIGH = np.array([0.60, 0.18])
    TARGET_LOW = np.array([0.36, -0.28])
    TARGET_HIGH = np.array([0.68, 0.28])
    obs_dim = 6

    def build(self, c: Any) -> None:
        h = self.HALF
        col, vis = self._box(c, (h, h, h), (0.1, 0.3, 0.9, 1.0))
        self.block = self._body(c, baseMass=0.2, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis)
        c.changeDynamics(self.block, -1, lateralFriction=0.4, spinningFriction=0.001)
        _, pad = self._box(c, (0.04, 0.04, 0.0005), (0.1, 0.8, 0.2, 1.0), collide=False)
        self.pad = self._body(c, baseMass=0, baseCollisionShapeIndex=-1, baseVisualShapeIndex=pad)

    def place(self, c: Any, rng: np.random.Generator) -> None:
        block = rng.uniform(self.LOW, self.HIGH)
        while True:  # a target 12-20 cm away in a random direction, inside the reachable area
            angle, dist = rng.uniform(-np.pi, np.pi), rng.uniform(0.12, 0.20)
            target = block + dist * np.array([np.cos(angle), np.sin(angle)])
            if (target >= self.TARGET_LOW).all() and (target <= self.TARGET_HIGH).all():
                break
        c.resetBasePositionAndOrientation(self.block, [block[0], block[1], self.HALF], _ROT)
        c.resetBaseVelocity(self.block, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        c.resetBasePositionAndOrientation(self.pad, [target[0], target[1], 0.0005], _ROT)
        self.target = np.array([target[0], target[1], 0.0])

    def block_position(self, c: Any) -> Vec:
        """The block's centre."""
        return np.asarray(c.getBasePositionAndOrientation(self.block)[0], dtype=np.float64)

    def observe(self, c: Any) -> Vec:
        return np.concatenate([self.block_position(c), self.target])

    def success(self, c: Any, gripper: Vec) -> bool:
        return bool(np.linalg.norm(self.block_position(c)[:2] - self.target[:2]) < self.RADIUS)


#: Task name (without the prefix) -> its scene class.
SCENES: dict[str, type[Scene]] = {
    "reach-target-v0": ReachTarget,
    "push-button-v0": PushButton,
    "flip-switch-v0": FlipSwitch,
    "slide-block-v0": SlideBlock,
}
