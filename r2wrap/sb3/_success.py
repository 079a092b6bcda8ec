"""Reading success out of an SB3 step's infos."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from r2wrap.episodes import EpisodeEnd, episode_end
from r2wrap.errors import MissingSuccessSignalError
from r2wrap.success import SUCCESS_KEYS, read_success, success_key_in


def info_success(info: Mapping[str, Any], env_index: int) -> bool:
    """Success flag of a finished episode from its last info (:mod:`r2wrap.success`); a named error if none."""
    success = read_success(info)
    if success is not None:
        return success
    raise MissingSuccessSignalError(
        f"sub-env {env_index} ended an episode without a success signal: its info has keys {sorted(info)}, "
        f"none of {list(SUCCESS_KEYS)}. Wrap the env in r2wrap.RewardRelabelWrapper "
        "(with `success_key=` or `success_fn=` if needed)"
    )


def step_end(info: Mapping[str, Any], env_index: int, *, success_signal: bool = True) -> EpisodeEnd:
    """How a ``done`` step of an SB3 ``VecEnv`` ended its episode (:func:`r2wrap.episodes.episode_end`).

    Note:
        SB3's vector envs write ``info["TimeLimit.truncated"] = truncated and not terminated``, the
        flag its buffers store as ``timeouts``: such a step is ``TRUNCATED`` whatever its info says,
        so no success signal is read there and none is needed (a time-limit cut is never a success).
        A terminated step needs one: ``is_success`` or ``success`` in its info.

    Example:
        >>> step_end({"TimeLimit.truncated": True}, 0), step_end({"is_success": True}, 0)
        (<EpisodeEnd.TRUNCATED: 'truncated'>, <EpisodeEnd.SUCCESS: 'success'>)
        >>> step_end({}, 0, success_signal=False)
        <EpisodeEnd.FAILURE: 'failure'>

    Args:
        info: the info of the step, from the ``VecEnv``.
        env_index: the sub-env it came from (for the error message).
        success_signal: False for an env that reports no success at all: a terminated step without
            a success key is then a failure instead of an error (a key that is there is still read).

    Raises:
        MissingSuccessSignalError: a terminated step without a success key, and ``success_signal`` is True.
    """
    if info.get("TimeLimit.truncated", False):
        return EpisodeEnd.TRUNCATED
    if success_signal or success_key_in(info) is not None:
        success = info_success(info, env_index)
    else:
        success = False
    end = episode_end(True, False, success)
    assert end is not None  # a terminated step always ends its episode
    return end
