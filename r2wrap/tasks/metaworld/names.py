"""Meta-World's v3 task names and their time limits (no Meta-World import)."""

from __future__ import annotations

from r2wrap.errors import InvalidParameterError
from r2wrap.tasks._suite import unknown_task

__all__ = ["EPISODE_LIMITS", "METAWORLD_V3", "metaworld_name"]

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


def metaworld_name(task: str) -> str:
    """The Meta-World name (``"reach-v3"``) of a Meta-World task name.

    Example:
        >>> metaworld_name("metaworld/reach-v3"), metaworld_name("reach-v3")
        ('reach-v3', 'reach-v3')

    Raises:
        InvalidParameterError: an unknown task (close matches are listed first), or one of another suite.
    """
    text = str(task)
    name = text.removeprefix("metaworld/")
    if isinstance(task, str) and name in EPISODE_LIMITS:
        return name
    tasks = [f"metaworld/{name}" for name in METAWORLD_V3]
    prefix = text.rpartition("/")[0]
    if prefix and prefix != "metaworld":
        raise InvalidParameterError(f"{task!r} is not a Meta-World task; valid: {', '.join(tasks)}")
    raise unknown_task(task, tasks)
