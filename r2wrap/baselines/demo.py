"""SAC-Demo: SAC with the demonstrations in its replay buffer, nothing else."""

from __future__ import annotations

from typing import ClassVar

from r2wrap.baselines._sac import HookedSAC

__all__ = ["SACDemo"]


class SACDemo(HookedSAC):
    """SAC whose replay buffer starts with the demonstrations, their rewards as the env gave them.

    Note:
        The baseline "SAC-Demo" of the R² paper: the demonstrations enter only as replay data (R²
        labels off), the update is SB3's SAC's. Write them with :meth:`add_demonstrations` before
        ``learn`` (``r2wrap.baselines.build("demo", ...)`` does). With ``demo_fraction > 0``
        ``build`` keeps them apart in a :class:`r2wrap.sb3.DemoMixReplayBuffer` instead, a fixed
        share of every batch (SAC-Demo with RLPD's symmetric sampling).

    Example:
        >>> import numpy as np
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> from r2wrap.baselines._toy import toy_demos
        >>> model = SACDemo("MlpPolicy", TaggedEnv(), buffer_size=100, policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.add_demonstrations(toy_demos(episodes=2, length=3))
        6
        >>> model.replay_buffer.rewards[:6, 0]  # no R² bonus
        array([  0.,   0., 100.,   0.,   0., 100.], dtype=float32)
    """

    demo_relabel: ClassVar[bool] = False
