"""The task suites (names, Gymnasium ids, episode limits, entry points) and Meta-World's names.

A suite is one family of tasks under one prefix (``metaworld/``, ``pybullet/``, ``robotics/``): a
:class:`Suite` declares its task names with their time limits, the Gymnasium id prefix and the
string entry point of its env class. :data:`r2wrap.tasks.registry.SUITES` lists the suites; nothing
here imports a simulator.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from r2wrap.errors import InvalidParameterError

__all__ = ["EPISODE_LIMITS", "METAWORLD", "METAWORLD_V3", "Suite", "metaworld_name"]


@dataclass(frozen=True)
class Suite:
    """One family of tasks: its prefix, task names, time limits and Gymnasium registration.

    Note:
        The env class named by ``entry_point`` is built as ``cls(task=<name>, **env_options)`` (the
        name without the prefix) and must have ``seed_next_reset(seed)``, which seeds the task
        without resetting (:func:`r2wrap.tasks.make_env` calls it), and no old-gym ``seed()``.
        ``max_episode_steps`` is always an option (the Gymnasium ``TimeLimit``); the others are
        ``env_options``.

    Example:
        >>> METAWORLD.tasks[:2], METAWORLD.gym_id("reach-v3"), METAWORLD.limits["reach-v3"]
        (('metaworld/assembly-v3', 'metaworld/basketball-v3'), 'r2wrap/MetaWorld-reach-v3', 150)

    Args:
        prefix: the names' prefix without the slash (``"metaworld"``).
        limits: task name (without the prefix) -> time limit in steps, in listing order.
        gym_prefix: the Gymnasium id of a task is ``gym_prefix + name``.
        entry_point: ``"module:Class"`` of the env (a string, so ``env.spec`` serializes).
        env_options: the keyword options of :func:`~r2wrap.tasks.make_env` that go to the env class.
        bare_names: whether a name without the prefix resolves to this suite (Meta-World's do).
        requirement: the extra that installs the simulator (``pip install "r2wrap[<extra>]"``).
    """

    prefix: str
    limits: Mapping[str, int]
    gym_prefix: str
    entry_point: str
    env_options: tuple[str, ...]
    bare_names: bool = False
    requirement: str = ""

    @property
    def names(self) -> tuple[str, ...]:
        """The task names without the prefix, in listing order."""
        return tuple(self.limits)

    @property
    def tasks(self) -> tuple[str, ...]:
        """The full task names, ``"<prefix>/<name>"``."""
        return tuple(f"{self.prefix}/{name}" for name in self.limits)

    def gym_id(self, name: str) -> str:
        """The Gymnasium id of the task ``name`` (without the prefix)."""
        return f"{self.gym_prefix}{name}"


#: Meta-World 3.1.1's v3 task names (``metaworld.env_dict.ALL_V3_ENVIRONMENTS``; a test checks the two agree).
METAWORLD_V3: tuple[str, ...] = (
    "assembly-v3",
    "basketball-v3",
    "bin-picking-v3",
    "box-close-v3",
    "button-press-topdown-v3",
    "button-press-topdown-wall-v3",
    "button-press-v3",
    "button-press-wall-v3",
    "coffee-button-v3",
    "coffee-pull-v3",
    "coffee-push-v3",
    "dial-turn-v3",
    "disassemble-v3",
    "door-close-v3",
    "door-lock-v3",
    "door-open-v3",
    "door-unlock-v3",
    "hand-insert-v3",
    "drawer-close-v3",
    "drawer-open-v3",
    "faucet-open-v3",
    "faucet-close-v3",
    "hammer-v3",
    "handle-press-side-v3",
    "handle-press-v3",
    "handle-pull-side-v3",
    "handle-pull-v3",
    "lever-pull-v3",
    "pick-place-wall-v3",
    "pick-out-of-hole-v3",
    "pick-place-v3",
    "plate-slide-v3",
    "plate-slide-side-v3",
    "plate-slide-back-v3",
    "plate-slide-back-side-v3",
    "peg-insert-side-v3",
    "peg-unplug-side-v3",
    "soccer-v3",
    "stick-push-v3",
    "stick-pull-v3",
    "push-v3",
    "push-wall-v3",
    "push-back-v3",
    "reach-v3",
    "reach-wall-v3",
    "shelf-place-v3",
    "sweep-into-v3",
    "sweep-v3",
    "window-open-v3",
    "window-close-v3",
)

#: Steps before the time limit truncates an episode. Most tasks get 150; a task whose scripted expert
#: needed more than 120 steps in the measurement (datasets/measure_episode_limits.py, 50 episodes a
#: task, seed 0) gets 1.25x its longest successful episode rounded up to 50, at most Meta-World's 500.
EPISODE_LIMITS: dict[str, int] = {
    **dict.fromkeys(METAWORLD_V3, 150),
    # longest expert success in 50 episodes (datasets/episode_limits.json) -> limit
    "basketball-v3": 500,  # 428
    "bin-picking-v3": 350,  # 264
    "box-close-v3": 250,  # 165
    "button-press-wall-v3": 200,  # 123
    "disassemble-v3": 400,  # 309
    "door-lock-v3": 200,  # 131
    "handle-pull-v3": 200,  # 127
    "pick-out-of-hole-v3": 200,  # 126
    "peg-insert-side-v3": 450,  # 352
    "peg-unplug-side-v3": 250,  # 166
    "soccer-v3": 200,  # 132
    "stick-pull-v3": 250,  # 197
    "push-back-v3": 500,  # 402
}


#: The Meta-World v3 suite: ``metaworld/<task>`` (the bare Meta-World name works too).
METAWORLD = Suite(
    prefix="metaworld",
    limits=EPISODE_LIMITS,
    gym_prefix="r2wrap/MetaWorld-",
    entry_point="r2wrap.tasks.metaworld_env:MetaWorldTask",
    env_options=(
        "num_goals",
        "goal_seed",
        "relative_features",
        "render_mode",
        "camera_name",
        "camera_id",
        "width",
        "height",
    ),
    bare_names=True,
    requirement="metaworld",
)


def metaworld_name(task: str) -> str:
    """The Meta-World name (``"reach-v3"``) of a Meta-World task name.

    Example:
        >>> metaworld_name("metaworld/reach-v3"), metaworld_name("reach-v3")
        ('reach-v3', 'reach-v3')

    Raises:
        InvalidParameterError: an unknown task, or one of another suite.
    """
    from r2wrap.tasks.registry import resolve_task  # the registry imports this module

    name = resolve_task(task)
    if not name.startswith("metaworld/"):
        raise InvalidParameterError(f"{task!r} is not a Meta-World task; valid: {', '.join(METAWORLD.tasks)}")
    return name.removeprefix("metaworld/")
