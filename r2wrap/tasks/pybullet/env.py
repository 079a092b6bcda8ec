"""One PyBullet task as a plain Gymnasium env: a Franka Panda and one scene, headless by default.

Each env owns its own PyBullet client (``DIRECT``: no window, no GPU), so several run side by side.
The floor and the robot are built once; every reset restores the physics state saved right after
building them (``saveState``/``restoreState``: positions, speeds, contact caches), rebuilds the
task objects from their shapes (see :class:`~r2wrap.tasks.pybullet.scenes.Scene` for why) and
places them, so an episode depends on its seed alone, never on the episodes before it (a test
checks this).

A copy (``copy.deepcopy``, ``pickle``, the ``cloudpickle`` that ``SubprocVecEnv`` sends an env to its
process with) is a new env with a client of its own, in the same state: the client is only a handle
on a physics server of this process, so copied as is the copy would step the original's simulation
(and name no server in another process). The copy is rebuilt from the constructor's arguments, and
the current episode is replayed from the generator state its placement was drawn from and the
actions applied since, which gives the same simulation to the bit (the history-independence above).
Changes made to the simulation through ``env.client`` directly are not part of that state.
"""

from __future__ import annotations

from typing import Any, SupportsFloat, TypedDict

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError
from r2wrap.tasks._suite import suite_name
from r2wrap.tasks.pybullet.robot import OBS_DIM, Panda, bullet, quiet_stdout
from r2wrap.tasks.pybullet.scenes import SCENES

__all__ = ["SOLVER_ITERATIONS", "SUBSTEPS", "TIME_STEP", "PyBulletTask"]

Obs = NDArray[np.float32]


class _Episode(TypedDict):
    """What rebuilds the current episode in a copy: the placement's generator state and the actions since."""

    placement: dict[str, Any]
    actions: list[NDArray[np.float64]]


#: Physics time step (PyBullet's default, 240 Hz).
TIME_STEP = 1.0 / 240.0
#: Physics steps per env step: the policy acts at 24 Hz.
SUBSTEPS = 10
#: Constraint-solver iterations per physics step (PyBullet's default is 50): 20 cuts a step's cost by
#: a third (benchmarks/pybullet_speed.py) and the experts still succeed (datasets/pybullet_experts.py).
SOLVER_ITERATIONS = 20


class PyBulletTask(gym.Env[Obs, NDArray[np.float32]]):
    """A PyBullet task: the Panda and one scene, sparse reward 1 on success, no time limit.

    Note:
        Build it through ``gym.make("r2wrap/PyBullet-reach-target-v0")`` (adds the time limit) or
        :func:`r2wrap.tasks.make_env` (adds the time limit and the R² form). Actions are
        (dx, dy, dz, gripper) in [-1, 1]: the gripper target moves up to 2 cm per step from where
        the gripper is, pointing down (inverse kinematics), and -1/+1 closes/opens the fingers.
        The observation (float32) is the robot's 25 numbers (9 joint angles, 9 joint speeds, the
        gripper position and quaternion) followed by the 3-D positions of the task objects.
        ``info["is_success"]`` says whether the task is solved; the reward is 1.0 then, else 0.0.

    Example:
        >>> env = PyBulletTask("pybullet/reach-target-v0")
        >>> obs, info = env.reset(seed=0)
        >>> obs.dtype, obs.shape, info["is_success"]
        (dtype('float32'), (28,), False)
        >>> bool((PyBulletTask("reach-target-v0").reset(seed=0)[0] == obs).all())
        True

    Args:
        task: ``"pybullet/<name>"`` or ``"<name>"``, a name of :data:`~r2wrap.tasks.PYBULLET`.
        render_mode: None or ``"rgb_array"`` (PyBullet's software renderer, no display needed).
        width, height: the rendered image's size in pixels.

    Raises:
        InvalidParameterError: an unknown task, render mode or image size.
        DependencyNotInstalled: PyBullet is not installed.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 24}  # noqa: RUF012 (as gym.Env)

    def __init__(self, task: str, render_mode: str | None = None, width: int = 480, height: int = 480) -> None:
        name = suite_name(task, "pybullet", SCENES, "PyBullet")
        if render_mode not in (None, "rgb_array"):
            raise InvalidParameterError(f"`render_mode` should be None or 'rgb_array'. Received {render_mode!r}")
        check_int("width", width)
        check_int("height", height)
        pb = bullet()
        from pybullet_utils.bullet_client import BulletClient

        self.task, self.render_mode, self.width, self.height = f"pybullet/{name}", render_mode, width, height
        with quiet_stdout():
            self.client: Any = BulletClient(connection_mode=pb.DIRECT)
        c = self.client
        c.setTimeStep(TIME_STEP)
        c.setGravity(0.0, 0.0, -9.81)
        c.setPhysicsEngineParameter(deterministicOverlappingPairs=1, numSolverIterations=SOLVER_ITERATIONS)
        floor_col = c.createCollisionShape(c.GEOM_BOX, halfExtents=[1.0, 1.0, 0.01])
        floor_vis = c.createVisualShape(c.GEOM_BOX, halfExtents=[1.0, 1.0, 0.01], rgbaColor=[0.85, 0.8, 0.7, 1.0])
        c.createMultiBody(0, floor_col, floor_vis, basePosition=[0.3, 0.0, -0.01])
        self.robot = Panda(c)
        self._saved = c.saveState()
        self.scene = SCENES[name]()
        self.scene.build(c)
        dim = OBS_DIM + self.scene.obs_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self._episode: _Episode | None = None

    def seed_next_reset(self, seed: int | None = None) -> None:
        """Seed the placements without resetting: the next ``reset()`` acts as ``reset(seed=seed)``.

        (Gymnasium's API seeds through ``reset(seed=)``; :func:`r2wrap.tasks.make_env` seeds a task
        without resetting it, so that its first ``reset()`` is the seeded one.)
        """
        self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)

    def _obs(self) -> Obs:
        return np.concatenate([self.robot.observe(), self.scene.observe(self.client)]).astype(np.float32)

    def _success(self) -> bool:
        return self.scene.success(self.client, self.robot.ee_position())

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Obs, dict[str, Any]]:
        """Restore the built scene, put the arm home and place the objects (drawn from ``np_random``)."""
        super().reset(seed=seed)
        # what a copy replays this episode from (see the module's docstring)
        self._episode = _Episode(placement=dict(self.np_random.bit_generator.state), actions=[])
        self._start_episode(self.np_random)
        return self._obs(), {"is_success": self._success()}

    def _start_episode(self, rng: np.random.Generator) -> None:
        c = self.client
        for body in self.scene.bodies:  # see Scene: rebuilt, not restored
            c.removeBody(body)
        self.scene.bodies.clear()
        c.restoreState(self._saved)
        self.scene.build(c)
        self.robot.home()
        self.scene.place(c, rng)

    def _act(self, act: NDArray[np.float64]) -> None:
        self.robot.act(act)
        for _ in range(SUBSTEPS):
            self.client.stepSimulation()

    def step(self, action: NDArray[np.float32]) -> tuple[Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        """Act for :data:`SUBSTEPS` physics steps; it never terminates or truncates itself."""
        act = np.clip(np.asarray(action, dtype=np.float64).reshape(4), -1.0, 1.0)
        self._act(act)
        if self._episode is not None:
            self._episode["actions"].append(act)
        success = self._success()
        return self._obs(), float(success), False, False, {"is_success": success}

    def __getstate__(self) -> dict[str, Any]:
        """What a copy is rebuilt from (see the module's docstring): never the client itself."""
        episode = self._episode
        return {
            "init": {"task": self.task, "render_mode": self.render_mode, "width": self.width, "height": self.height},
            "episode": None
            if episode is None
            else _Episode(placement=episode["placement"], actions=[*episode["actions"]]),
            "np_random": None if self._np_random is None else self._np_random.bit_generator.state,
            "np_random_seed": self._np_random_seed,
            "spec": self.spec,
            "closed": self.client is None,
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Build a new env (a client of its own) and replay the current episode into it."""
        self.__init__(**state["init"])  # type: ignore[misc]
        episode = state["episode"]
        if episode is not None:
            self._start_episode(_generator(episode["placement"]))
            for act in episode["actions"]:
                self._act(np.array(act, dtype=np.float64))
            self._episode = _Episode(placement=dict(episode["placement"]), actions=[*episode["actions"]])
        if state["np_random"] is not None:
            self._np_random = _generator(state["np_random"])
        self._np_random_seed = state["np_random_seed"]
        self.spec = state["spec"]
        if state["closed"]:
            self.close()

    def render(self) -> NDArray[np.uint8] | None:
        """An RGB image (height, width, 3) of the scene from the scene's camera; None without ``render_mode``."""
        if self.render_mode is None:
            return None
        c = self.client
        target, distance, yaw, pitch = self.scene.camera
        view = c.computeViewMatrixFromYawPitchRoll(target, distance, yaw, pitch, 0.0, 2)
        proj = c.computeProjectionMatrixFOV(50.0, self.width / self.height, 0.05, 5.0)
        _, _, rgba, _, _ = c.getCameraImage(self.width, self.height, view, proj, renderer=c.ER_TINY_RENDERER)
        return np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)[:, :, :3].copy()

    def close(self) -> None:
        """Disconnect the PyBullet client."""
        if getattr(self, "client", None) is not None:
            self.client.disconnect()
            self.client = None


def _generator(state: dict[str, Any]) -> np.random.Generator:
    """A numpy generator in ``state`` (a ``bit_generator.state``), a copy of the one it was read from."""
    gen = np.random.Generator(getattr(np.random, state["bit_generator"])())
    gen.bit_generator.state = state
    return gen
