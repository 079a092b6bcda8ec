"""Where r2wrap reads a step's success: the keys of its ``info``, in one order for every layer.

``is_success`` comes first: it is what :class:`~r2wrap.RewardRelabelWrapper` writes (and SB3's
``rollout/success_rate``, Gymnasium-Robotics and panda-gym use), and downstream of the wrapper it is
the verdict to read: on a time-limit step the wrapper writes ``is_success=False`` even where the
env's own flag is on, because a truncation is never a success (:class:`r2wrap.episodes.EpisodeEnd`).
``success`` (Meta-World's) comes second. An env that holds both is read by ``is_success`` in every
layer, the wrapper's own reading of the raw env included.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["SUCCESS_KEYS", "read_success", "success_key_in"]

#: Info keys read for success, in order: ``is_success`` (r2wrap's wrapper, Gymnasium-Robotics,
#: panda-gym), then ``success`` (Meta-World).
SUCCESS_KEYS: tuple[str, ...] = ("is_success", "success")


def success_key_in(info: Mapping[str, Any], keys: Sequence[str] = SUCCESS_KEYS) -> str | None:
    """The first of ``keys`` that ``info`` holds, or None.

    Example:
        >>> success_key_in({"success": 1.0, "near_object": 0.0}), success_key_in({"TimeLimit.truncated": True})
        ('success', None)
    """
    return next((key for key in keys if key in info), None)


def read_success(info: Mapping[str, Any], keys: Sequence[str] = SUCCESS_KEYS) -> bool | None:
    """``info``'s success flag as a bool (the first of ``keys`` it holds), or None where it holds none.

    Example:
        >>> read_success({"is_success": False, "success": 1.0}), read_success({"success": 1.0}), read_success({})
        (False, True, None)
    """
    key = success_key_in(info, keys)
    return None if key is None else bool(info[key])
