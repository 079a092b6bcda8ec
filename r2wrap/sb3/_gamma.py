"""The learner's γ for a replay buffer that SB3 builds (SB3 does not pass it)."""

from __future__ import annotations

import sys
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

from r2wrap.bound import validate_gamma
from r2wrap.errors import InvalidParameterError

__all__ = ["building_model", "learner_gamma"]

_MAX_FRAMES = 16  # buffer __init__ chains (mixins) are a few frames deep; SB3's _setup_model is right above


def building_model() -> BaseAlgorithm | None:
    """The SB3 algorithm whose method is constructing the caller's buffer, if any.

    Note:
        ``OffPolicyAlgorithm._setup_model`` builds ``replay_buffer_class(buffer_size, obs_space,
        act_space, device=, n_envs=, optimize_memory_usage=, **replay_buffer_kwargs)`` and passes no
        ``gamma`` (it adds one only for its own ``NStepReplayBuffer``). The nearest calling frame
        whose ``self`` is a :class:`~stable_baselines3.common.base_class.BaseAlgorithm` is the model
        being set up (or a learner's method that builds a second buffer, e.g. a demo buffer).
    """
    frame = sys._getframe(1)
    for _ in range(_MAX_FRAMES):
        frame = frame.f_back  # type: ignore[assignment]
        if frame is None:
            return None
        owner = frame.f_locals.get("self")
        if isinstance(owner, BaseAlgorithm):
            return owner
    return None


def learner_gamma(gamma: Any, what: str) -> float | None:
    """``gamma`` checked against the model that builds the buffer; the model's when none is given.

    Raises:
        InvalidParameterError: ``gamma`` outside (0, 1], or different from the model's.
    """
    g = validate_gamma(gamma)
    model = building_model()
    if model is None or getattr(model, "gamma", None) is None:
        return g
    mg = float(model.gamma)  # type: ignore[attr-defined]
    if g is not None and g != mg:
        raise InvalidParameterError(
            f"{what}: `gamma` {g} in replay_buffer_kwargs differs from the model's gamma {mg}; the bound of "
            "eq. (1) and the n-step discount are the learner's one gamma: pass the same or none"
        )
    return mg
