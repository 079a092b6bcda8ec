"""How γ reaches an SB3 replay buffer: handed over as ``gamma=``, then checked against the model's.

SB3 passes ``gamma`` to a buffer only for its own ``NStepReplayBuffer`` when ``replay_buffer_class``
is None (``OffPolicyAlgorithm._setup_model``); a ``replay_buffer_class=`` buffer gets exactly the
``replay_buffer_kwargs`` the user wrote. So every r2wrap buffer whose stored contents or samples
depend on γ (the default bonus of eq. (1), an n-step discount, a return-to-go) takes it as
``gamma=`` and is refused without it (:class:`MissingGammaError`); none looks for a model. The places
that see both the model and its buffer — :class:`r2wrap.sb3.R2Callback` and
:class:`r2wrap.sb3.EpisodeCutCallback` at training start, r2wrap's trainer before ``learn`` — call
:func:`check_buffer_gamma`, which refuses a buffer whose γ is not the model's
(:class:`GammaMismatchError`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from r2wrap.bound import check_bonus, validate_gamma
from r2wrap.errors import GammaMismatchError, MissingGammaError

__all__ = ["GammaMismatchError", "MissingGammaError", "buffer_gammas", "check_buffer_gamma", "require_gamma"]

#: The attributes that carry a buffer's γ: the R² bound's, SB3's n-step discount, the stored returns'.
GAMMA_ATTRS = ("bound_gamma", "gamma", "return_gamma")


def _kwargs_text(options: Mapping[str, Any], gamma: str) -> str:
    """``dict(k=v, ..., gamma=...)`` from the options given (long values, e.g. ``demos``, as ``...``)."""
    shown = []
    for key, value in options.items():
        text = repr(value)
        shown.append(f"{key}={text if len(text) <= 40 else '...'}")
    return f"dict({', '.join([*shown, f'gamma={gamma}'])})"


def require_gamma(gamma: Any, owner: str, why: str, options: Mapping[str, Any] | None = None) -> float:
    """``gamma`` validated, or :class:`MissingGammaError` naming ``owner`` and the kwargs to write.

    Example:
        >>> require_gamma(0.95, "R2ReplayBuffer", "the default bonus")
        0.95
        >>> require_gamma(None, "R2ReplayBuffer", "the default bonus of eq. (1)", {"horizon": 5})
        Traceback (most recent call last):
        ...
        r2wrap.errors.MissingGammaError: R2ReplayBuffer needs `gamma`, the learner's discount, for the default
        bonus of eq. (1). Received None. ... write replay_buffer_kwargs=dict(horizon=5, gamma=<the model's gamma>), ...

    Raises:
        MissingGammaError: ``gamma`` is None.
        InvalidParameterError: ``gamma`` outside (0, 1].
    """
    g = validate_gamma(gamma)
    if g is None:
        opts, placeholder = dict(options or {}), "<the model's gamma>"
        raise MissingGammaError(
            f"{owner} needs `gamma`, the learner's discount, for {why}. Received None. SB3 passes gamma to no "
            f"replay_buffer_class of yours: write replay_buffer_kwargs={_kwargs_text(opts, placeholder)}, "
            f"e.g. SAC(..., gamma=0.99, replay_buffer_class={owner}, replay_buffer_kwargs={_kwargs_text(opts, '0.99')})"
        )
    return g


def buffer_gammas(buffer: Any) -> dict[str, float]:
    """The γ a buffer holds, by attribute (``bound_gamma``, ``gamma``, ``return_gamma``; None ones left out).

    Example:
        >>> import gymnasium as gym
        >>> from stable_baselines3.common.buffers import NStepReplayBuffer
        >>> space = gym.spaces.Box(-1, 1, (1,))
        >>> buffer_gammas(NStepReplayBuffer(4, space, space, gamma=0.9))
        {'gamma': 0.9}
    """
    out = {}
    for name in GAMMA_ATTRS:
        value = getattr(buffer, name, None)
        if isinstance(value, int | float | np.floating) and not isinstance(value, bool):
            out[name] = float(value)
    return out


def _buffers(model: Any) -> list[tuple[str, Any]]:
    """The model's replay buffer, its demo store and a learner's own demo buffer, by where they are."""
    main = getattr(model, "replay_buffer", None)
    found = [("model.replay_buffer", main), ("model.replay_buffer.demo_buffer", getattr(main, "demo_buffer", None))]
    found.append(("model.demo_buffer", getattr(model, "demo_buffer", None)))
    return [(where, buf) for where, buf in found if buf is not None]


def check_buffer_gamma(model: Any) -> None:
    """Refuse a model whose replay buffer (or demo store) holds a γ other than ``model.gamma``.

    Note:
        Every γ the buffer holds is compared (:func:`buffer_gammas`). An R² buffer built with an
        explicit ``bonus`` and no ``gamma`` holds none; its bonus is checked against eq. (1) for
        the model's γ instead (:class:`~r2wrap.errors.BonusAboveBoundError`). Called at training
        start by :class:`r2wrap.sb3.R2Callback` and :class:`r2wrap.sb3.EpisodeCutCallback`, and by
        r2wrap's trainer before ``learn``.

    Example:
        >>> from stable_baselines3 import SAC
        >>> from stable_baselines3.common.buffers import NStepReplayBuffer
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> model = SAC("MlpPolicy", TaggedEnv(), gamma=0.95, replay_buffer_class=NStepReplayBuffer)
        >>> check_buffer_gamma(model)  # SB3's n-step default, 0.99
        Traceback (most recent call last):
        ...
        r2wrap.errors.GammaMismatchError: model.replay_buffer (NStepReplayBuffer) holds gamma=0.99 but the
        model's gamma is 0.95: ... Write replay_buffer_kwargs=dict(..., gamma=0.95)

    Raises:
        GammaMismatchError: a buffer's γ differs from the model's.
        BonusAboveBoundError: an R² buffer without γ whose bonus is above eq. (1) for the model's γ.
    """
    model_gamma = getattr(model, "gamma", None)
    if model_gamma is None:
        return
    mg = float(model_gamma)
    for where, buf in _buffers(model):
        gammas = buffer_gammas(buf)
        for name, g in gammas.items():
            if not np.isclose(g, mg, rtol=0.0, atol=1e-12):
                raise GammaMismatchError(
                    f"{where} ({type(buf).__name__}) holds {name}={g:g} but the model's gamma is {mg:g}: the "
                    "bound of eq. (1), n-step sums and returns use the learner's one gamma. Write "
                    f"replay_buffer_kwargs=dict(..., gamma={mg:g})"
                )
        schedule = getattr(buf, "schedule", None)
        if "bound_gamma" not in gammas and hasattr(buf, "horizon") and schedule is not None:
            check_bonus(
                schedule.bonus,
                float(getattr(buf, "success_reward", 100.0)),
                int(buf.horizon),
                mg,
                allow_above_bound=bool(getattr(buf, "allow_above_bound", False)),
            )
