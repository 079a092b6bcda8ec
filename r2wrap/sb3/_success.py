"""Reading success out of an SB3 step's infos."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from r2wrap.episodes import EpisodeEnd, episode_end
from r2wrap.errors import MissingSuccessSignalError

#: Keys read for success in SB3 infos: the wrapper's ``is_success`` first, then Meta-World's ``success``.
INFO_SUCCESS_KEYS = ("is_success", "success")


def info_success(info: Mapping[str, Any], env_index: int) -> bool:
    """Success flag of a finished episode from its last info; a clear error when there is none."""
    for key in INFO_SUCCESS_KEYS:
        if key in info:
            return bool(info[key])
    raise MissingSuccessSignalError(
        f"sub-env {env_index} ended an episode without a success signal: its info has keys {sorted(info)}, "
        f"none of {list(INFO_SUCCESS_KEYS)}. Wrap the env in r2wrap.RewardRelabelWrapper "
        "(with `success_key=` or `success_fn=` if needed)"
    )


def step_end(info: Mapping[str, Any], env_index: int) -> EpisodeEnd:
    """How a ``done`` step of an SB3 ``VecEnv`` ended its episode (:func:`r2wrap.episodes.episode_end`).

    SB3's vector envs write ``info["TimeLimit.truncated"] = truncated and not terminated``, the
    flag its buffers store as ``timeouts``: such a step is ``TRUNCATED``, never a success.
    """
    success = info_success(info, env_index)
    truncated = bool(info.get("TimeLimit.truncated", False))
    end = episode_end(not truncated, truncated, success)
    assert end is not None  # one of the two flags is set
    return end
