"""STIR²: R² with SAC-fD's n-step loss, SAC-BC's BC term and SAC-SAIL's advantage term together."""

from __future__ import annotations

from typing import Any, ClassVar

from r2wrap.baselines._buffers import R2NStepPairReturnReplayBuffer
from r2wrap.baselines.bc import SACBC
from r2wrap.baselines.fd import SACfD
from r2wrap.baselines.sail import SACSAIL

__all__ = ["STIR2"]


class STIR2(SACBC, SACSAIL, SACfD):
    """STIR² (arXiv 2201.03834): SAC-R² plus the n-step, BC and SAIL terms, each weight configurable.

    Note:
        The class is the three learners composed (each hook calls the next): the critic loss is
        ``TD1(y_1 + sail_alpha·clip(...)) + lambda_n · TDn(y_n)`` (the SAIL term is added to the
        1-step target only), the actor loss is SAC's plus ``lambda_bc · Σ_demo ‖π(s) − a‖²``
        (summed; Q-filter off by default), and the buffer is :class:`R2NStepPairReturnReplayBuffer`:
        the R² bonus from the current schedule is in the rewards, so it enters the 1-step and
        n-step targets and the returns ``G_t``. Demonstrations are R²-labelled and kept in the demo
        buffer, which shares the replay buffer's schedule (ζ counts online episodes); every batch
        mixes ``batch_size`` online and ``demo_batch_size`` demo rows. Setting a weight to 0 turns
        its term off: ``lambda_n = lambda_bc = sail_alpha = 0`` is SAC-R² with a 50/50 demo mix.
        The authors' settings: λ_BC 2 without Q-filter, λ_n 1, sail_alpha 0.9. The R² options
        (``horizon``, ``bonus``, ``mode``, ``schedule_kwargs``) go in ``replay_buffer_kwargs``.

    Example:
        >>> import r2wrap
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> from r2wrap.baselines._toy import toy_demos
        >>> env = r2wrap.RewardRelabelWrapper(TaggedEnv(success_at=3))
        >>> model = STIR2("MlpPolicy", env, gamma=0.95, learning_starts=10, demo_batch_size=4,
        ...               replay_buffer_kwargs=dict(horizon=1), policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.add_demonstrations(toy_demos(2, 3))
        6
        >>> model.demo_buffer.rewards[:6, 0].round(1)  # R² labels: b = 100·0.95 on the step before R
        array([  0.,  95., 100.,   0.,  95., 100.], dtype=float32)
        >>> _ = model.learn(20)

    Args:
        policy, env: as SB3's SAC.
        **kwargs: ``lambda_bc``, ``q_filter``, ``demo_batch_size`` (:class:`SACBC`), ``sail_alpha``,
            ``sail_clip`` (:class:`SACSAIL`), ``lambda_n``, ``n_steps`` (:class:`SACfD`), SB3 SAC's.
    """

    demo_relabel: ClassVar[bool] = True

    def __init__(self, policy: Any, env: Any, **kwargs: Any) -> None:
        if kwargs.get("replay_buffer_class") is None:
            kwargs["replay_buffer_class"] = R2NStepPairReturnReplayBuffer
        super().__init__(policy, env, **kwargs)
