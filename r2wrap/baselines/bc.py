"""SAC-BC: SAC with a separate demonstration buffer and a behaviour-cloning term in the actor loss."""

from __future__ import annotations

from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer

from r2wrap.baselines._buffers import DemoSuccesses, recording_buffer_class
from r2wrap.baselines._fast import critic_values
from r2wrap.baselines._sac import Batch, HookedSAC, as_batch, cat_batches, demo_rows_of
from r2wrap.errors import InvalidParameterError, NoDemonstrationsError
from r2wrap.sb3.buffer import R2BufferMixin
from r2wrap.sb3.demo_mix import demo_rows, validate_demo_fraction
from r2wrap.sb3.success_store import SuccessRecorderMixin, validate_success_store
from r2wrap.transitions import Transitions

__all__ = ["SACBC", "bc_loss"]


def bc_loss(pi_actions: th.Tensor, demo_actions: th.Tensor, keep: th.Tensor | None = None) -> th.Tensor:
    """``Σ_i keep_i · ‖π(s_i) − a_i‖²``, summed (not averaged) over the demo batch and action dims.

    Example:
        >>> pi, a = th.tensor([[0.5, 0.0], [1.0, 1.0]]), th.tensor([[0.0, 0.0], [0.0, 0.0]])
        >>> bc_loss(pi, a), bc_loss(pi, a, keep=th.tensor([False, True]))
        (tensor(2.2500), tensor(2.))
    """
    per_sample = ((pi_actions - demo_actions) ** 2).sum(dim=1)
    if keep is not None:
        per_sample = per_sample * keep.reshape(-1).to(per_sample.dtype)
    return per_sample.sum()


class SACBC(HookedSAC):
    """SAC with demonstrations, after Nair et al. 2018 ("Overcoming exploration ... with demonstrations").

    Note:
        The demonstrations live in their own buffer (never overwritten). Every update draws
        ``batch_size`` online rows and ``demo_batch_size`` demo rows; the critic and SAC's actor
        loss see all of them, and the actor loss adds
        ``lambda_bc · Σ_{demo rows} q_i · ‖π(s_i) − a_i‖²`` — **summed over the demo batch** (not
        averaged: with λ = 2 and 64 demo rows, as the authors, the BC term weighs 128× a mean), with
        ``π(s)`` the actor's deterministic (mean, squashed) action. With ``q_filter`` on,
        ``q_i = [min_j Q_j(s_i, a_i) > min_j Q_j(s_i, π(s_i))]`` (Nair's Q-filter), else 1. The
        Q-filter is **off by default**, as in the authors' STIR² (λ_BC = 2 without it): in 10k-step
        probes of a BC term on SAC-R² only 5–25 % of demo rows passed it and reach and button-press
        learnt far less, while the unfiltered term learnt both. Logs ``train/bc_loss``
        (unweighted), ``train/bc_term`` and, with the Q-filter, ``train/q_filter_pass`` (fraction
        kept). Call :meth:`add_demonstrations`
        before ``learn``; ``model.save`` keeps the demo buffer and ``SACBC.load`` brings it back
        (with an R² buffer, it follows the loaded model's schedule from the next update on).
        ``demo_fraction`` (the recipe option every method shares) changes the split: None (default)
        draws ``batch_size`` online and ``demo_batch_size`` demo rows; a number f draws one batch of
        ``batch_size`` rows, ``round(batch_size·f)`` of them demo rows (as
        :class:`r2wrap.sb3.DemoMixReplayBuffer`), and ``demo_batch_size`` is not used.
        ``success_store=K`` (transitions, default 0: off) writes each successful online episode into
        the demo buffer too, labelled as the demos are (:class:`r2wrap.baselines._buffers.DemoSuccesses`;
        at most K transitions from online successes, the oldest evicted first, never the demos), so
        the BC term also clones the agent's own successes; the online buffer records them
        (SB3's ``ReplayBuffer`` becomes :class:`r2wrap.baselines._buffers.SuccessRecordingReplayBuffer`).

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> from r2wrap.baselines._toy import toy_demos
        >>> model = SACBC("MlpPolicy", TaggedEnv(), learning_starts=10, demo_batch_size=4,
        ...               policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.add_demonstrations(toy_demos(2, 3)), model.demo_buffer.size()
        (6, 6)
        >>> _ = model.learn(20)

    Args:
        policy, env: as SB3's SAC.
        lambda_bc: λ_BC ≥ 0 (authors: 2).
        q_filter: keep only demo rows where the critic prefers the demo action.
        demo_batch_size: demo rows per update (64 as the prototype; ``batch_size`` are online rows).
        demo_fraction: None, or the share of one batch of ``batch_size`` rows drawn from the demos, in [0, 1].
        success_store: transitions of the demo buffer that online successes may take (0: none).
        **kwargs: SB3 SAC's.
    """

    demo_relabel: ClassVar[bool] = False
    demo_buffer: ReplayBuffer | None

    def __init__(
        self,
        policy: Any,
        env: Any,
        lambda_bc: float = 2.0,
        q_filter: bool = False,
        demo_batch_size: int = 64,
        demo_fraction: float | None = None,
        success_store: int = 0,
        **kwargs: Any,
    ) -> None:
        if lambda_bc < 0:
            raise InvalidParameterError(f"`lambda_bc` should be >= 0. Received {lambda_bc!r}")
        if isinstance(demo_batch_size, bool) or not isinstance(demo_batch_size, int) or demo_batch_size < 1:
            raise InvalidParameterError(f"`demo_batch_size` should be an integer >= 1. Received {demo_batch_size!r}")
        self.lambda_bc, self.q_filter, self.demo_batch_size = float(lambda_bc), bool(q_filter), demo_batch_size
        self.demo_fraction = None if demo_fraction is None else validate_demo_fraction(demo_fraction)
        self.success_store = validate_success_store(success_store)
        self.demo_successes = DemoSuccesses(self.success_store) if self.success_store else None
        if self.success_store:
            kwargs["replay_buffer_class"] = recording_buffer_class(kwargs.get("replay_buffer_class"), success_store)
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        # SB3's load() puts the saved attributes in place and then calls _setup_model: keep the demos.
        self.__dict__.setdefault("demo_buffer", None)
        if getattr(self, "success_store", 0) and isinstance(self.replay_buffer, SuccessRecorderMixin):
            self.replay_buffer.record_successes(self.success_store)

    def add_demonstrations(self, demos: Transitions, **kwargs: Any) -> int:
        """Write ``demos`` into a demo buffer of the replay buffer's class, sized to hold them all."""
        from r2wrap.sb3 import R2BufferMixin

        assert self.replay_buffer is not None
        rb_kwargs = dict(self.replay_buffer_kwargs)
        if isinstance(self.replay_buffer, R2BufferMixin):  # one schedule: ζ counts the online episodes
            for key in ("bonus", "schedule_kwargs"):
                rb_kwargs.pop(key, None)
            rb_kwargs["schedule"] = self.replay_buffer.schedule
        rows = -(-len(demos) // self.n_envs)
        self.demo_buffer = type(self.replay_buffer)(
            rows * self.n_envs,
            self.observation_space,
            self.action_space,
            device=self.device,
            n_envs=self.n_envs,
            **rb_kwargs,
        )
        n = self._write_demos(self.demo_buffer, demos, **kwargs)
        successes = getattr(self, "demo_successes", None)
        if successes is not None:  # online successes go after these demos, written as they were
            successes.demos_written(self.demo_buffer, {"relabel": self.demo_relabel, "gamma": self.gamma, **kwargs})
        return n

    def _sample_demos(self, n: int | None = None) -> Batch:
        buf = self.demo_buffer
        if buf is None:
            raise NoDemonstrationsError(
                f"{type(self).__name__} has no demonstrations: call model.add_demonstrations(demos) before learn()"
            )
        successes = getattr(self, "demo_successes", None)
        if successes is not None and self.replay_buffer is not None:  # the online successes since the last sample
            self.demo_buffer = buf = successes.take(self.replay_buffer, buf)
        if isinstance(buf, R2BufferMixin):
            if isinstance(self.replay_buffer, R2BufferMixin):
                buf.schedule = self.replay_buffer.schedule  # one schedule, also after load() or a resume
            buf.sync_bonus()  # the schedule shared with the online buffer may have moved on
        return as_batch(buf.sample(self.demo_batch_size if n is None else n, env=self._vec_normalize_env))

    def _sample(self, batch_size: int) -> Batch:
        if self.demo_fraction is None:
            return cat_batches(super()._sample(batch_size), self._sample_demos())
        n_demo = demo_rows(batch_size, self.demo_fraction)
        if n_demo == 0:
            return super()._sample(batch_size)
        if n_demo == batch_size:
            demo = self._sample_demos(n_demo)
            return demo._replace(is_demo=th.ones(n_demo, 1, dtype=th.bool, device=demo.rewards.device))
        return cat_batches(super()._sample(batch_size - n_demo), self._sample_demos(n_demo))

    def _extra_actor_losses(self, batch: Batch) -> dict[str, th.Tensor]:
        out = super()._extra_actor_losses(batch)
        if self.lambda_bc == 0 or batch.is_demo is None:
            return out
        rows = demo_rows_of(batch.is_demo)
        obs, demo_actions = batch.observations[rows], batch.actions[rows]
        pi = self._mean_action(batch.observations, rows)
        keep = None
        if self.q_filter:
            with th.no_grad():
                q_demo = th.min(th.cat(critic_values(self.critic, obs, demo_actions), dim=1), dim=1)[0]
                q_pi = th.min(th.cat(critic_values(self.critic, obs, pi), dim=1), dim=1)[0]
                keep = q_demo > q_pi
            self._log("q_filter_pass", keep.float().mean().item())
        loss = bc_loss(pi, demo_actions, keep)
        self._log("bc_loss", loss.item())
        return {**out, "bc_term": self.lambda_bc * loss}
