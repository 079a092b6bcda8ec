"""Task names, their Gymnasium ids and episode limits (no Meta-World import needed)."""

from __future__ import annotations

import difflib

from r2wrap.errors import InvalidParameterError

__all__ = [
    "EPISODE_LIMITS",
    "METAWORLD_V3",
    "TASKS",
    "episode_limit",
    "gym_id",
    "metaworld_name",
    "resolve_task",
]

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

#: The names r2wrap accepts, ``"metaworld/<task>"`` (the bare Meta-World name works too).
TASKS: tuple[str, ...] = tuple(f"metaworld/{name}" for name in METAWORLD_V3)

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


def metaworld_name(task: str) -> str:
    """The Meta-World name (``"reach-v3"``) of an accepted task name; see :func:`resolve_task`."""
    return resolve_task(task).removeprefix("metaworld/")


def resolve_task(task: object) -> str:
    """Return the canonical name (``"metaworld/reach-v3"``) of ``task``.

    Example:
        >>> resolve_task("reach-v3")
        'metaworld/reach-v3'
        >>> resolve_task("metaworld/rech-v3")
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: unknown task 'metaworld/rech-v3'; closest: metaworld/reach-v3, ...

    Raises:
        InvalidParameterError: an unknown name; the message lists close matches first, then every task.
    """
    if isinstance(task, str):
        name = task if task.startswith("metaworld/") else f"metaworld/{task}"
        if name in TASKS:
            return name
    bare = str(task).rsplit("/", 1)[-1]
    close = [f"metaworld/{t}" for t in difflib.get_close_matches(bare, METAWORLD_V3, n=3, cutoff=0.6)]
    rest = [t for t in TASKS if t not in close]
    head = f"closest: {', '.join(close)}; " if close else ""
    raise InvalidParameterError(f"unknown task {task!r}; {head}valid tasks: {', '.join(rest)}")


def gym_id(task: str) -> str:
    """The Gymnasium id a task is registered under.

    Example:
        >>> gym_id("metaworld/reach-v3")
        'r2wrap/MetaWorld-reach-v3'
    """
    return f"r2wrap/MetaWorld-{metaworld_name(task)}"


def episode_limit(task: str) -> int:
    """The time limit of ``task`` in steps.

    Example:
        >>> episode_limit("metaworld/reach-v3")
        150
    """
    return EPISODE_LIMITS[metaworld_name(task)]
