"""SAC-fD: SAC with the demonstrations in the buffer and an n-step TD loss beside the 1-step one."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th

from r2wrap.baselines._buffers import NStepPairReplayBuffer
from r2wrap.baselines._sac import Batch, HookedSAC, td_loss
from r2wrap.errors import InvalidParameterError

__all__ = ["SACfD"]


class SACfD(HookedSAC):
    """SAC from demonstrations, after DDPGfD (Večerík et al. 2017, arXiv 1707.08817), with SAC's update.

    Note:
        Critic loss = 1-step TD loss + ``lambda_n`` · n-step TD loss, each ``0.5·Σ_j MSE(Q_j(s,a), y)``
        as SB3's SAC, with ``y_1 = r + γ(1−d)·V̄(s')`` and
        ``y_n = Σ_{k<m} γᵏ r_k + γᵐ(1−d_m)·V̄(s_m)``, the n-step sum cut at the episode's end
        (m ≤ n steps; SB3's ``NStepReplayBuffer``), ``V̄(s) = min_j Q̄_j(s, ã) − α log π(ã|s)``,
        ``ã ~ π``: only the bootstrap carries an entropy term, as in SB3's own n-step SAC.
        **Both targets come from the same transitions**: :class:`NStepPairReplayBuffer` returns
        SB3's n-step sample and SB3's 1-step sample of the same rows and env columns, so the two
        losses see the same (s, a) and differ only in their targets, as in DDPGfD. Demonstrations
        are written into the replay buffer with their raw rewards (:meth:`add_demonstrations`).
        DDPGfD's prioritized replay, L2 term and demo-priority bonus are left out (SB3 has none).
        Logs ``train/nstep_loss`` (the unweighted n-step loss) and ``train/nstep_term``.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> model = SACfD("MlpPolicy", TaggedEnv(), n_steps=3, gamma=0.9, policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> type(model.replay_buffer).__name__, model.replay_buffer.n_steps, model.replay_buffer.gamma
        ('NStepPairReplayBuffer', 3, 0.9)

    Args:
        policy, env: as SB3's SAC.
        lambda_n: λ_n ≥ 0, the n-step loss weight (authors: 1).
        n_steps: n ≥ 1 (authors: 1, 5 or 21; default 5).
        **kwargs: SB3 SAC's. A ``replay_buffer_class`` of your own must return the ``nstep`` view.
    """

    demo_relabel: ClassVar[bool] = False

    def __init__(self, policy: Any, env: Any, lambda_n: float = 1.0, n_steps: int = 5, **kwargs: Any) -> None:
        if lambda_n < 0:
            raise InvalidParameterError(f"`lambda_n` should be >= 0. Received {lambda_n!r}")
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
            raise InvalidParameterError(f"`n_steps` should be an integer >= 1. Received {n_steps!r}")
        self.lambda_n = float(lambda_n)
        if kwargs.get("replay_buffer_class") is None:
            kwargs["replay_buffer_class"] = NStepPairReplayBuffer
        rb_kwargs = dict(kwargs.get("replay_buffer_kwargs") or {})
        rb_kwargs.setdefault("n_steps", n_steps)
        rb_kwargs.setdefault("gamma", kwargs.get("gamma", 0.99))
        kwargs["replay_buffer_kwargs"] = rb_kwargs
        super().__init__(policy, env, **kwargs)

    def _nstep_target(self, batch: Batch, ent_coef: th.Tensor) -> th.Tensor:
        ns = batch.nstep
        if ns is None:
            raise InvalidParameterError(
                "SACfD needs a replay buffer that returns the n-step view; "
                f"{type(self.replay_buffer).__name__} does not"
            )
        discounts = ns.discounts if ns.discounts is not None else self.gamma
        return ns.rewards + (1 - ns.dones) * discounts * self._soft_value(ns.next_observations, ent_coef)

    def _loss_states(self, batch: Batch) -> list[th.Tensor]:
        states = super()._loss_states(batch)
        if self.lambda_n == 0 or batch.nstep is None:
            return states
        return [*states, batch.nstep.next_observations]  # V̄(s_m), the n-step bootstrap

    def _extra_critic_losses(
        self, batch: Batch, current_q: tuple[th.Tensor, ...], ent_coef: th.Tensor
    ) -> dict[str, th.Tensor]:
        out = super()._extra_critic_losses(batch, current_q, ent_coef)
        if self.lambda_n == 0:
            return out
        with th.no_grad():
            target = self._nstep_target(batch, ent_coef)
        loss = td_loss(current_q, target)
        self._log("nstep_loss", loss.item())
        return {**out, "nstep_term": self.lambda_n * loss}
