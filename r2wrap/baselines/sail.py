"""SAC-SAIL: SAC whose TD target adds the self-imitation advantage term of SAIL."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th

from r2wrap.baselines._buffers import ReturnReplayBuffer
from r2wrap.baselines._sac import Batch, HookedSAC
from r2wrap.errors import InvalidParameterError

__all__ = ["SACSAIL", "sail_bonus"]


def sail_bonus(q: th.Tensor, v: th.Tensor, returns: th.Tensor | None, clip: float) -> th.Tensor:
    """``clip(max(Q̄(s,a), G) − V̄(s), −c, c)``; where ``G`` is NaN (episode still running) it is ``Q̄``.

    Example:
        >>> q, v = th.tensor([[1.0], [1.0], [1.0]]), th.tensor([[0.5], [0.5], [3.0]])
        >>> sail_bonus(q, v, th.tensor([[0.0], [float("nan")], [10.0]]), clip=1.0).flatten()
        tensor([0.5000, 0.5000, 1.0000])
    """
    best = q if returns is None else th.where(th.isnan(returns), q, th.maximum(q, returns))
    return th.clamp(best - v, -clip, clip)


class SACSAIL(HookedSAC):
    """SAC with self-imitation advantage learning (SAIL, Ferret et al. 2020, arXiv 2012.11989).

    Note:
        The 1-step target becomes
        ``y = r + γ(1−d)·V̄(s') + sail_alpha · clip(max(Q̄(s,a), G_t) − V̄(s), −sail_clip, sail_clip)``
        with ``Q̄(s,a) = min_j Q̄_j(s, a)`` from the target critics at the stored action, ``G_t`` the
        discounted return-to-go of the stored episode (``ReturnReplayBuffer`` writes it when the
        episode ends, demonstrations included; truncated episodes count the rewards they have; while
        the episode runs, ``Q̄(s,a)`` stands in for it), and **the soft value**
        ``V̄(s) = min_j Q̄_j(s, ã) − α log π(ã|s)`` with one sample ``ã ~ π(·|s)`` and the target
        critics — the same estimator SAC uses for ``V̄(s')``, so no value network is added.
        Demonstrations go into the replay buffer with raw rewards. Logs ``train/sail_bonus``
        (``sail_alpha`` × the clipped term, batch mean) and ``train/sail_return_used`` (the fraction
        of rows where ``G_t > Q̄(s,a)``).

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> model = SACSAIL("MlpPolicy", TaggedEnv(), policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.sail_alpha, model.sail_clip, type(model.replay_buffer).__name__
        (0.9, 1.0, 'ReturnReplayBuffer')

    Args:
        policy, env: as SB3's SAC.
        sail_alpha: α ≥ 0, the weight of the advantage term (authors: 0.9).
        sail_clip: c ≥ 0, its clip (authors: 1).
        **kwargs: SB3 SAC's. A ``replay_buffer_class`` of your own must return ``returns``.
    """

    demo_relabel: ClassVar[bool] = False

    def __init__(self, policy: Any, env: Any, sail_alpha: float = 0.9, sail_clip: float = 1.0, **kwargs: Any) -> None:
        for name, value in (("sail_alpha", sail_alpha), ("sail_clip", sail_clip)):
            if value < 0:
                raise InvalidParameterError(f"`{name}` should be >= 0. Received {value!r}")
        self.sail_alpha, self.sail_clip = float(sail_alpha), float(sail_clip)
        if kwargs.get("replay_buffer_class") is None:
            kwargs["replay_buffer_class"] = ReturnReplayBuffer
        rb_kwargs = dict(kwargs.get("replay_buffer_kwargs") or {})
        rb_kwargs.setdefault("gamma", kwargs.get("gamma", 0.99))
        kwargs["replay_buffer_kwargs"] = rb_kwargs
        super().__init__(policy, env, **kwargs)

    def _sail_term(self, batch: Batch, ent_coef: th.Tensor) -> th.Tensor:
        if batch.returns is None:
            raise InvalidParameterError(
                f"SACSAIL needs a replay buffer that stores returns; {type(self.replay_buffer).__name__} does not"
            )
        q = self._target_q(batch.observations, batch.actions)
        v = self._soft_value(batch.observations, ent_coef)
        term = self.sail_alpha * sail_bonus(q, v, batch.returns, self.sail_clip)
        self._log("sail_bonus", term.mean().item())
        self._log("sail_return_used", (batch.returns > q).float().mean().item())
        return term

    def _target_states(self, batch: Batch) -> list[th.Tensor]:
        states = super()._target_states(batch)
        return states if self.sail_alpha == 0 else [*states, batch.observations]  # V̄(s), after the 1-step V̄(s')

    def _target_pairs(self, batch: Batch) -> list[tuple[th.Tensor, th.Tensor]]:
        pairs = super()._target_pairs(batch)
        return pairs if self.sail_alpha == 0 else [*pairs, (batch.observations, batch.actions)]  # Q̄(s, a)

    def _critic_target(self, batch: Batch, ent_coef: th.Tensor) -> th.Tensor:
        target = super()._critic_target(batch, ent_coef)
        if self.sail_alpha == 0:
            return target
        return target + self._sail_term(batch, ent_coef)
