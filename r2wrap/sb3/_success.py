"""Reading success out of an SB3 step's infos."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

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
