"""BC-only: behaviour cloning of the actor on the demonstrations alone, no env steps (the floor)."""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np
from stable_baselines3.common.type_aliases import MaybeCallback

from r2wrap.baselines.bc import SACBC, bc_loss

__all__ = ["BCOnly"]

SelfBCOnly = TypeVar("SelfBCOnly", bound="BCOnly")


class BCOnly(SACBC):
    """SAC's actor trained by behaviour cloning on the demonstrations only; the critic is never used.

    Note:
        Each update draws ``demo_batch_size`` demo rows and takes one Adam step of the actor on
        ``Σ_i ‖π(s_i) − a_i‖²`` (the BC loss of :class:`SACBC`, deterministic action, summed).
        ``learn(total_timesteps)`` makes ``bc_updates`` updates (default ``total_timesteps``) and
        takes **no env step**: ``num_timesteps`` counts updates, so callbacks that act every N calls
        (evaluation, checkpoints) work unchanged. Every method that learns from the env has to beat
        this floor (2000 updates give .85–1.0 on reach-v3 and button-press-v3 from the 100 shipped demos).
        Logs ``train/bc_loss`` every 1000 updates. The policy saves and loads as SAC's, the demo
        buffer with it (``BCOnly.load`` can go on learning without the demos written again). The
        recipe settings that shape the critic or the online batch (``demo_fraction``,
        ``critic_layer_norm``, ``n_critics``, ``gradient_steps``, ``cql_weight``) have no effect here.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> from r2wrap.baselines._toy import toy_demos
        >>> model = BCOnly("MlpPolicy", TaggedEnv(), demo_batch_size=4, policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.add_demonstrations(toy_demos(2, 3))
        6
        >>> model.learn(50).num_timesteps, model.replay_buffer.size()  # 50 updates, no env step
        (50, 0)

    Args:
        policy, env: as SB3's SAC (the env gives the spaces and evaluation; it is never stepped here).
        bc_updates: updates per ``learn`` call (None: ``total_timesteps``).
        demo_batch_size: demo rows per update.
        **kwargs: SB3 SAC's (``learning_rate`` is the actor's Adam step size).
    """

    demo_relabel: ClassVar[bool] = False

    def __init__(self, policy: Any, env: Any, bc_updates: int | None = None, **kwargs: Any) -> None:
        self.bc_updates = bc_updates
        kwargs.setdefault("buffer_size", 1)
        super().__init__(policy, env, **kwargs)

    def _bc_update(self) -> float:
        batch = self._sample_demos()
        loss = bc_loss(self.actor(batch.observations, deterministic=True), batch.actions)
        self.actor.optimizer.zero_grad()
        loss.backward()
        self.actor.optimizer.step()
        return loss.item()

    def learn(  # type: ignore[override]
        self: SelfBCOnly,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "BCOnly",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfBCOnly:
        """Make ``bc_updates`` (or ``total_timesteps``) BC updates; call the callback after each."""
        updates = self.bc_updates or total_timesteps
        total, cb = self._setup_learn(updates, callback, reset_num_timesteps, tb_log_name, progress_bar)
        cb.on_training_start(locals(), globals())
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer])
        losses: list[float] = []
        while self.num_timesteps < total:
            losses.append(self._bc_update())
            self.num_timesteps += 1
            self._n_updates += 1
            self._update_current_progress_remaining(self.num_timesteps, total)
            if not cb.on_step():
                break
            if self.num_timesteps % 1000 == 0 or self.num_timesteps == total:
                self.logger.record("train/bc_loss", float(np.mean(losses)))
                self.logger.record("train/n_updates", self._n_updates)
                self.logger.dump(self.num_timesteps)
                losses = []
        self.policy.set_training_mode(False)
        cb.on_training_end()
        return self
