"""How :func:`r2wrap.baselines.build` assembles each method (imports torch and SB3)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from r2wrap._deps import require
from r2wrap.errors import R2Error
from r2wrap.transitions import Transitions

require("stable_baselines3")

from stable_baselines3 import SAC  # noqa: E402

Builder = Callable[..., tuple[Any, list[Any]]]


def _sac(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any):
    return SAC("MlpPolicy", env, seed=common["seed"], tensorboard_log=common["tensorboard_log"], **kw), []


def _unfinished(name: str) -> Builder:
    def build(*args: Any, **kwargs: Any) -> tuple[Any, list[Any]]:
        raise R2Error(f"method {name!r} is not finished yet (r2wrap.baselines, issue 5)")

    return build


BUILDERS: dict[str, Builder] = {
    "sac": _sac,
    **{m: _unfinished(m) for m in ("demo", "fd", "bc", "sail", "r2", "stir2", "bconly")},
}
