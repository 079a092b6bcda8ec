"""How :func:`r2wrap.baselines.build` assembles each method (imports torch and SB3)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from r2wrap._deps import require
from r2wrap.transitions import Transitions

require("stable_baselines3")

from stable_baselines3 import SAC  # noqa: E402

from r2wrap.baselines.bc import SACBC  # noqa: E402
from r2wrap.baselines.bconly import BCOnly  # noqa: E402
from r2wrap.baselines.demo import SACDemo  # noqa: E402
from r2wrap.baselines.fd import SACfD  # noqa: E402
from r2wrap.baselines.sail import SACSAIL  # noqa: E402
from r2wrap.baselines.stir2 import STIR2  # noqa: E402
from r2wrap.sb3 import R2ReplayBuffer, add_demonstrations  # noqa: E402

Built = tuple[Any, list[Any]]


def _r2_buffer_kwargs(own: dict[str, Any], kw: dict[str, Any]) -> dict[str, Any]:
    """The R² buffer's options from the method's keys; ``hyper['replay_buffer_kwargs']`` wins."""
    r2 = {
        "horizon": own.pop("horizon"),
        "bonus": own.pop("bonus"),
        "success_reward": own.pop("success_reward"),
        "mode": own.pop("mode"),
        "gamma": kw["gamma"],
        "schedule_kwargs": {"adaptive": own.pop("adaptive"), "decay": own.pop("decay")},
    }
    return {**r2, **(kw.pop("replay_buffer_kwargs", None) or {})}


def _make(cls: Any, env: Any, own: dict[str, Any], kw: dict[str, Any], common: dict[str, Any]) -> Any:
    return cls("MlpPolicy", env, **own, **kw, seed=common["seed"], tensorboard_log=common["tensorboard_log"])


def _sac(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    return _make(SAC, env, own, kw, common), []


def _learner(cls: Any) -> Callable[..., Built]:
    def build(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
        model = _make(cls, env, own, kw, common)
        if demos is not None:
            model.add_demonstrations(demos)
        return model, []

    return build


def _r2(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    rb = _r2_buffer_kwargs(own, kw)
    model = _make(SAC, env, own, {**kw, "replay_buffer_class": R2ReplayBuffer, "replay_buffer_kwargs": rb}, common)
    if demos is not None:
        add_demonstrations(model.replay_buffer, demos, horizon=rb["horizon"], mode=rb["mode"], relabel=True)
    return model, []


def _stir2(env: Any, demos: Transitions | None, own: dict[str, Any], kw: dict[str, Any], **common: Any) -> Built:
    rb = _r2_buffer_kwargs(own, kw)
    model = _make(STIR2, env, own, {**kw, "replay_buffer_kwargs": rb}, common)
    assert demos is not None  # registry.NEEDS_DEMOS
    model.add_demonstrations(demos, horizon=rb["horizon"], mode=rb["mode"])
    return model, []


BUILDERS: dict[str, Callable[..., Built]] = {
    "sac": _sac,
    "demo": _learner(SACDemo),
    "fd": _learner(SACfD),
    "bc": _learner(SACBC),
    "sail": _learner(SACSAIL),
    "r2": _r2,
    "stir2": _stir2,
    "bconly": _learner(BCOnly),
}
