"""Slow, obviously-correct reference implementations the vectorized code is checked against."""

from __future__ import annotations


def relabel_loop(rewards: list[float], success: bool, horizon: int, bonus: float, mode: str = "add") -> list[float]:
    """R² on one episode, one transition at a time."""
    out = list(map(float, rewards))
    if not success:
        return out
    last = len(out) - 1
    for i in range(last - 1, -1, -1):  # walk back from the step before the success
        if last - i > horizon:
            break
        out[i] = bonus if mode == "replace" else out[i] + bonus
    return out


def expected_reward(
    tag: tuple[int, int, int],
    success_step: int | None,
    finished: bool,
    horizon: int,
    bonus: float,
    success_reward: float = 100.0,
) -> float:
    """The R² reward of the transition whose observation is tagged (env, episode, step).

    ``success_step`` is the 1-based step on which that episode succeeds (None: never);
    ``finished`` says whether the episode had ended when the buffer was inspected.
    """
    step = tag[2] + 1  # the transition leaving state t is step t + 1
    if success_step is not None and step == success_step:
        return success_reward
    if finished and success_step is not None and 1 <= success_step - step <= horizon:
        return bonus
    return 0.0
