"""SB3's SAC update, stated once with hooks that the comparison learners override.

SB3's ``SAC.train`` is one monolithic loop, so the learners cannot change its critic target or its
actor loss by overriding a method. :class:`HookedSAC` restates that loop (SB3 2.9.2, same order of
operations: entropy coefficient, critic, actor, Polyak update) with hooks; with none overridden it
is SB3's SAC update, which ``tests/test_baselines_core.py`` checks step by step and
``tests/test_baselines_sb3_restatement.py`` pins to SB3's source. Every learner here (RLPD and IBRL
included) is a set of hook implementations on this one ``train``.
"""

from __future__ import annotations

import functools
from collections import defaultdict
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.sac.policies import SACPolicy
from torch.nn import functional as F

from r2wrap.baselines._fast import (
    critic_values,
    dist_params,
    foreach_optimizers,
    sac_training_mode,
    sample_actions,
    sb3_squashed_actor,
    squashed_samples,
)
from r2wrap.baselines._fast import predict as fast_predict
from r2wrap.transitions import Transitions

__all__ = ["Batch", "HookedSAC", "soft_td_target", "td_loss"]


class Batch(NamedTuple):
    """One update's minibatch; the first six fields are SB3's ``ReplayBufferSamples``.

    Attributes:
        observations, actions, next_observations, dones, rewards: as SB3's (the 1-step data).
        discounts: (B, 1) bootstrap discount, or None for ``gamma``.
        nstep: the n-step view of the same transitions (SB3's n-step samples), or None.
        returns: (B, 1) discounted return-to-go of the stored episode, NaN while unknown, or None.
        is_demo: (B, 1) bool, the rows drawn from a separate demonstration buffer, or None.
    """

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None = None
    nstep: ReplayBufferSamples | None = None
    returns: th.Tensor | None = None
    is_demo: th.Tensor | None = None


def as_batch(samples: Any) -> Batch:
    """A :class:`Batch` from SB3 samples (or a Batch), keeping the fields both have."""
    if isinstance(samples, Batch):
        return samples
    obs, actions, next_obs, dones, rewards = samples[:5]
    return Batch(obs, actions, next_obs, dones, rewards, getattr(samples, "discounts", None))


def _cat(a: Any, b: Any) -> Any:
    if a is None or b is None:
        if a is not None or b is not None:
            raise TypeError("cannot concatenate a batch field that only one of the batches has")
        return None
    if isinstance(a, tuple):  # a nested ReplayBufferSamples
        return type(a)(*(_cat(x, y) for x, y in zip(a, b, strict=True)))
    return th.cat([a, b], dim=0)


def cat_batches(online: Batch, demo: Batch) -> Batch:
    """Online rows first, then demo rows; ``is_demo`` marks the latter."""
    fields = [_cat(x, y) for x, y in zip(online[:-1], demo[:-1], strict=True)]
    return Batch._make([*fields, _is_demo_column(len(online.rewards), len(demo.rewards), online.rewards.device)])


_DEMO_SUFFIX: dict[int, int] = {}  # id of a column _is_demo_column made -> the row where its demo rows start


@functools.lru_cache(maxsize=16)
def _is_demo_column(n_online: int, n_demo: int, device: th.device) -> th.Tensor:
    """The (n_online + n_demo, 1) bool column, True on the last n_demo rows (one per layout: never written to)."""
    column = th.cat([th.zeros(n_online, 1, dtype=th.bool), th.ones(n_demo, 1, dtype=th.bool)]).to(device)
    _DEMO_SUFFIX[id(column)] = n_online  # the cache keeps the column alive, so its id stays its own
    return column


def demo_rows_of(is_demo: th.Tensor) -> slice | th.Tensor:
    """The demo rows of a batch: a slice when :func:`cat_batches` made its ``is_demo`` (the last rows), else the mask.

    A slice gives views of the rows instead of copies, the same values.
    """
    start = _DEMO_SUFFIX.get(id(is_demo))
    return slice(start, None) if start is not None else is_demo.reshape(-1)


def td_loss(current_q: tuple[th.Tensor, ...], target: th.Tensor) -> th.Tensor:
    """SB3's critic loss ``0.5 · Σ_j MSE(Q_j(s, a), y)`` over the critics' (B, 1) values.

    Note:
        With more than two critics the squared errors of all of them are one stacked computation
        instead of one ``mse_loss`` call (and backward node) per critic, most of a 10-critic loss's
        cost. The gradients are SB3's bit for bit (each is ``Q_j − y`` times the same power of two
        in both forms); the loss value may differ in its last bit (the sum over the critics is
        taken in another order).

    Example:
        >>> y = th.tensor([[1.0], [2.0]])
        >>> qs = tuple(th.tensor([[1.0 + j], [2.0]]) for j in range(3))
        >>> float(td_loss(qs, y)), float(td_loss(qs[:2], y))  # 0.5 · (0 + 1/2 + 4/2), 0.5 · (0 + 1/2)
        (1.25, 0.25)
    """
    if len(current_q) <= 2:  # SB3's sum, without its leading 0 + (an operation that adds nothing)
        total = F.mse_loss(current_q[0], target)
        for q in current_q[1:]:
            total = total + F.mse_loss(q, target)
        return 0.5 * total
    return 0.5 * ((th.stack(current_q) - target) ** 2).mean(dim=(1, 2)).sum()


def soft_td_target(
    rewards: th.Tensor,
    dones: th.Tensor,
    discounts: th.Tensor | float,
    next_q: th.Tensor,
    next_log_prob: th.Tensor,
    ent_coef: th.Tensor | float,
) -> th.Tensor:
    """SAC's target ``r + (1 − d)·γᵏ·(min Q̄(s', a') − α log π(a'|s'))`` (k = 1, or n for n-step).

    Example:
        >>> t = th.tensor
        >>> soft_td_target(t([[1.0], [0.0]]), t([[0.0], [1.0]]), 0.5, t([[10.0], [10.0]]), t([[-1.0], [-1.0]]), 2.0)
        tensor([[7.],
                [0.]])
    """
    return rewards + (1 - dones) * discounts * (next_q - ent_coef * next_log_prob)


class _TargetValues(NamedTuple):
    """Soft values V̄(s) and values Q̄(s, a) computed together for one critic update, by tensor identity."""

    states: list[tuple[th.Tensor, th.Tensor]]
    pairs: list[tuple[th.Tensor, th.Tensor, th.Tensor]]

    def value(self, observations: th.Tensor) -> th.Tensor | None:
        return next((v for s, v in self.states if s is observations), None)

    def q(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor | None:
        return next((q for s, a, q in self.pairs if s is observations and a is actions), None)


class HookedSAC(SAC):
    """SB3's SAC with its update split into hooks, and demonstrations written to its buffer.

    Note:
        The hooks, each a no-op or SB3's own computation here:

        - ``_sample(batch_size) -> Batch``: the minibatch (SAC-BC mixes in demo rows).
        - ``_critic_target(batch, ent_coef) -> (B, 1)``: the 1-step soft TD target (SAC-SAIL adds its
          advantage term).
        - ``_extra_critic_losses(batch, current_q, ent_coef) -> dict``: added to the critic loss
          (SAC-fD's n-step TD loss).
        - ``_extra_actor_losses(batch) -> dict``: added to the actor loss (SAC-BC's BC loss).
        - ``_actor_q(q_pi) -> (B, 1)``: the critics' values the actor maximises (min; RLPD: mean).
        - ``_critic_updates_per_actor_update(gradient_steps) -> int``: 1 (SAC); RLPD: all of them,
          then one actor update.
        - ``_start_update(gradient_steps)``: at the start of each ``train`` call (IBRL's logging).
        - ``_target_states(batch)``, ``_loss_states(batch)``, ``_target_pairs(batch)``: the states
          whose soft value and the (state, action) pairs whose target value the targets read
          (through ``_soft_value`` and ``_target_q``); they are computed together, in one pass.

        The extra terms are logged under ``train/<name>``, as are values passed to ``_log``.
        ``demo_relabel`` says whether :meth:`add_demonstrations` writes R² labels.

        On a CPU, small networks spend most of an update in per-call overhead, so the update runs
        SB3's computations in cheaper forms that give the same values bit for bit
        (``tests/test_baselines_fast_paths.py`` checks each against SB3): foreach optimizer and
        Polyak steps, the actor's sampling without distribution objects, networks run layer by
        layer without torch's module call, one pass for every target value of an update (SAIL's
        and SAC-fD's terms), no critic weight gradients from the actor loss, the entropy
        coefficient's gradient without the autograd engine, one stacked loss for many critics, and
        training mode set in a flat pass. One changes the floating-point summation order only: a BC
        term on the actor reuses the policy sample's forward pass (:meth:`_mean_action`).

        ``cql_weight`` (the recipe's, default 0: SB3's update) adds a conservative term to the critic
        loss, CQL's with the policy as the action distribution (Kumar et al. 2020, CQL(ρ)):
        ``cql_weight · mean_j [Q_j(s, ã) − Q_j(s, a)]`` over the batch, ``ã ~ π(·|s)`` drawn without
        gradient, ``a`` the batch's action. It pushes the critics' values of the policy's actions
        down and the stored actions' up, where the two differ; logged as ``train/cql_loss`` and
        ``train/cql_gap`` (the bracket, before the weight).
    """

    demo_relabel: ClassVar[bool] = False
    cql_weight: float = 0.0
    _target_values: _TargetValues | None = None
    _policy_params: tuple[th.Tensor, th.Tensor, th.Tensor] | None = None
    _policy_mean: tuple[th.Tensor, th.Tensor] | None = None

    def _setup_model(self) -> None:
        super()._setup_model()
        self._logs: dict[str, list[float]] = defaultdict(list)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: the same actions, through :func:`r2wrap.baselines._fast.predict`."""
        return fast_predict(self.policy, observation, state, episode_start, deterministic)

    # -- demonstrations ----------------------------------------------------------------------------
    def add_demonstrations(self, demos: Transitions, **kwargs: Any) -> int:
        """Write ``demos`` into the replay buffer (R² labels as ``demo_relabel`` says); return how many."""
        return self._write_demos(self.replay_buffer, demos, **kwargs)  # type: ignore[arg-type]

    def _write_demos(self, buffer: ReplayBuffer, demos: Transitions, **kwargs: Any) -> int:
        from r2wrap.sb3 import add_demonstrations

        kwargs.setdefault("relabel", self.demo_relabel)
        kwargs.setdefault("gamma", self.gamma)
        n = add_demonstrations(buffer, demos, **kwargs)
        after = getattr(buffer, "after_demonstrations", None)
        if after is not None:
            after(demos)
        return n

    # -- hooks -------------------------------------------------------------------------------------
    def _sample(self, batch_size: int) -> Batch:
        return as_batch(self.replay_buffer.sample(batch_size, env=self._vec_normalize_env))  # type: ignore[union-attr]

    def _soft_value(self, observations: th.Tensor, ent_coef: th.Tensor) -> th.Tensor:
        """``min_j Q̄_j(s, ã) − α log π(ã|s)`` with one ``ã ~ π(·|s)``: SAC's soft value of ``s``."""
        ready = self._target_values.value(observations) if self._target_values is not None else None
        if ready is not None:
            return ready
        actions, log_prob = sample_actions(self.actor, observations)
        q = th.cat(critic_values(self.critic_target, observations, actions), dim=1)
        return th.min(q, dim=1, keepdim=True)[0] - ent_coef * log_prob.reshape(-1, 1)

    def _target_q(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """``min_j Q̄_j(s, a)``: the target critics' (B, 1) value of the given actions."""
        ready = self._target_values.q(observations, actions) if self._target_values is not None else None
        if ready is not None:
            return ready
        return th.min(th.cat(critic_values(self.critic_target, observations, actions), dim=1), dim=1, keepdim=True)[0]

    def _target_states(self, batch: Batch) -> list[th.Tensor]:
        """The states whose :meth:`_soft_value` the 1-step target reads, in the order it reads them."""
        return [batch.next_observations]

    def _loss_states(self, batch: Batch) -> list[th.Tensor]:
        """The states whose :meth:`_soft_value` the extra critic losses read, in their order (none here)."""
        return []

    def _target_pairs(self, batch: Batch) -> list[tuple[th.Tensor, th.Tensor]]:
        """The (state, action) pairs whose :meth:`_target_q` the target reads (none here; SAIL's stored action)."""
        return []

    def _critic_target(self, batch: Batch, ent_coef: th.Tensor) -> th.Tensor:
        discounts = batch.discounts if batch.discounts is not None else self.gamma
        return batch.rewards + (1 - batch.dones) * discounts * self._soft_value(batch.next_observations, ent_coef)

    def _extra_critic_losses(
        self, batch: Batch, current_q: tuple[th.Tensor, ...], ent_coef: th.Tensor
    ) -> dict[str, th.Tensor]:
        return {}

    def _extra_actor_losses(self, batch: Batch) -> dict[str, th.Tensor]:
        return {}

    def _actor_q(self, q_pi: th.Tensor) -> th.Tensor:
        """The critics' (B, n) values of the policy's actions, reduced to the (B, 1) the actor maximises."""
        return th.min(q_pi, dim=1, keepdim=True)[0]

    def _mean_action(self, observations: th.Tensor, rows: th.Tensor | slice) -> th.Tensor:
        """``actor(observations[rows], deterministic=True)``, π's squashed mean, with its gradient.

        Note:
            When this update's :meth:`_policy_sample` ran on ``observations``, its forward pass is
            reused: ``tanh`` of the mean it computed, the same values; the actor's gradient then
            sums the two losses' terms before the network's backward pass instead of after it (a
            floating-point summation order), and the second forward pass is saved.
        """
        known = self._policy_mean
        if known is not None and known[0] is observations:
            return th.tanh(known[1][rows])
        return self.actor(observations[rows], deterministic=True)  # type: ignore[no-any-return]

    def _log(self, key: str, value: float) -> None:
        """Log ``value`` under ``train/<key>`` (the mean over this ``train`` call)."""
        self._logs[key].append(float(value))

    def _critic_updates_per_actor_update(self, gradient_steps: int) -> int:
        """How many critic updates come before each actor update in a ``train(gradient_steps)`` call.

        1 (SAC: each minibatch updates the critic, then the actor); RLPD: ``gradient_steps`` (all the
        critic updates, then one actor update on the last minibatch).
        """
        return 1

    def _start_update(self, gradient_steps: int) -> None:
        """Called at the start of each ``train`` call, before any minibatch (IBRL logs its acting share)."""

    # -- SB3's update, with the hooks ------------------------------------------------------------
    def _current_ent_coef(self) -> th.Tensor:
        """α now, detached (SB3 detaches it so that the other losses leave it alone)."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return self.ent_coef_tensor
        return th.exp(self.log_ent_coef.detach())

    def _ent_coef_step(self, log_prob: th.Tensor) -> th.Tensor:
        """One update of α on ``log_prob`` (when it is learnt); returns α as it was before the update."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return self.ent_coef_tensor
        # Detached so the other losses leave it alone (rail-berkeley/softlearning#60), as SB3.
        ent_coef = th.exp(self.log_ent_coef.detach())
        c = (log_prob + self.target_entropy).detach()  # type: ignore[operator]
        self.ent_coef_optimizer.zero_grad()
        if c.dim() == 2 and self.log_ent_coef.shape == (1,):
            with th.no_grad():
                loss = -(self.log_ent_coef * c).mean()
            # The gradient of −mean(θ·c) as autograd computes it (−1/B, times c, summed over the
            # batch: the same operations, so the same bits) without its engine, which costs more
            # than the rest of this update of one number.
            self.log_ent_coef.grad = ((th.full_like(c, -1.0) / c.numel()) * c).sum(0)
        else:
            loss = -(self.log_ent_coef * c).mean()
            loss.backward()
        self._log("ent_coef_loss", loss.item())
        self.ent_coef_optimizer.step()
        return ent_coef

    def _policy_sample(self, batch: Batch) -> tuple[th.Tensor, th.Tensor]:
        """``ã ~ π(·|s)`` on the batch's states and its (B, 1) log-probability, for the actor and α losses."""
        if self.use_sde:  # `log_std` may have changed since the last update: new noise, as SB3
            self.actor.reset_noise()
        if not sb3_squashed_actor(self.actor):
            actions_pi, log_prob = self.actor.action_log_prob(batch.observations)
            return actions_pi, log_prob.reshape(-1, 1)
        mean, log_std = dist_params(self.actor, batch.observations)
        # kept for the critic's targets of this update (SAIL's V̄(s) reads π at the same states)
        # and for the actor's extra losses (a BC term reads π's deterministic action there)
        self._policy_params = (batch.observations, mean.detach(), log_std.detach())
        self._policy_mean = (batch.observations, mean)
        actions_pi, log_prob = squashed_samples(mean, log_std, self.actor.action_dist.epsilon)
        return actions_pi, log_prob.reshape(-1, 1)

    def _prepare_targets(self, batch: Batch, ent_coef: th.Tensor) -> _TargetValues | None:
        """Every V̄ and Q̄ the critic's targets read this update, computed together (or None).

        Note:
            The states of :meth:`_target_states` and :meth:`_loss_states` (in that order: the order
            in which the hooks would sample them, so each gets the noise it would have drawn) and the
            pairs of :meth:`_target_pairs` go through the actor and the target critics as one batch:
            the same values row for row, with one forward pass instead of one per term (STIR² has
            four). π's parameters at the batch's own states come from :meth:`_policy_sample` when
            it has just computed them. Only with SB3's actor and this class's :meth:`_soft_value`,
            tensor observations and at least two terms.
        """
        states = [*self._target_states(batch), *self._loss_states(batch)]
        pairs = self._target_pairs(batch)
        if (
            len(states) + len(pairs) < 2
            or len({id(s) for s in states}) < len(states)  # one tensor twice: two samples, not one value
            or type(self)._soft_value is not HookedSAC._soft_value
            or not sb3_squashed_actor(self.actor)
            or not all(isinstance(t, th.Tensor) for t in [*states, *(x for pair in pairs for x in pair)])
        ):
            return None
        known = self._policy_params
        todo = [s for s in states if known is None or s is not known[0]]
        parts: Any = iter(())
        if todo:
            sizes_todo = [len(s) for s in todo]
            mean_new, log_std_new = dist_params(self.actor, th.cat(todo))
            parts = iter(zip(mean_new.split(sizes_todo), log_std_new.split(sizes_todo), strict=True))
        params = [(known[1], known[2]) if known is not None and s is known[0] else next(parts) for s in states]
        sizes = [len(s) for s in states]
        actions, log_prob = squashed_samples(
            th.cat([m for m, _ in params]), th.cat([ls for _, ls in params]), self.actor.action_dist.epsilon, sizes
        )
        obs = th.cat([*states, *(o for o, _ in pairs)])
        acts = th.cat([actions, *(a for _, a in pairs)])
        q = th.min(th.cat(critic_values(self.critic_target, obs, acts), dim=1), dim=1, keepdim=True)[0]
        n = sum(sizes)
        values = q[:n] - ent_coef * log_prob.reshape(-1, 1)
        return _TargetValues(
            list(zip(states, values.split(sizes), strict=True)),
            [(o, a, v) for (o, a), v in zip(pairs, q[n:].split([len(o) for o, _ in pairs]), strict=True)],
        )

    def _critic_step(self, batch: Batch, ent_coef: th.Tensor) -> None:
        try:
            with th.no_grad():
                self._target_values = self._prepare_targets(batch, ent_coef)
                target = self._critic_target(batch, ent_coef)
            current_q = critic_values(self.critic, batch.observations, batch.actions)
            loss = td_loss(current_q, target)
            self._log("critic_td1_loss", loss.item())
            extras = self._extra_critic_losses(batch, current_q, ent_coef)
        finally:
            self._target_values = self._policy_params = None
        if self.cql_weight > 0:
            extras = {**extras, "cql_loss": self.cql_weight * self._cql_gap(batch, current_q)}
        for name, extra in extras.items():
            self._log(name, extra.item())
            loss = loss + extra
        self._log("critic_loss", loss.item())  # type: ignore[union-attr]
        self.critic.optimizer.zero_grad()
        loss.backward()  # type: ignore[union-attr]
        self.critic.optimizer.step()

    def _cql_gap(self, batch: Batch, current_q: tuple[th.Tensor, ...]) -> th.Tensor:
        """``mean_j [Q_j(s, ã) − Q_j(s, a)]``, ``ã ~ π(·|s)`` (no gradient to the actor)."""
        with th.no_grad():
            actions, _ = sample_actions(self.actor, batch.observations)
        q_pi = critic_values(self.critic, batch.observations, actions)
        gap = sum((qp - q).mean() for qp, q in zip(q_pi, current_q, strict=True)) / len(current_q)
        self._log("cql_gap", gap.item())  # type: ignore[union-attr]
        return gap  # type: ignore[return-value]

    def _actor_step(self, batch: Batch, actions_pi: th.Tensor, log_prob: th.Tensor, ent_coef: th.Tensor) -> None:
        # The actor loss reaches the critic's weights only to give them gradients that the critic's
        # next zero_grad() drops (SB3 computes them all the same): the critic's own parameters are
        # left out of this backward pass, which changes no value and saves its weight gradients.
        frozen = _critic_own_parameters(self.critic)
        for p in frozen:
            p.requires_grad_(False)
        try:
            q_pi = th.cat(critic_values(self.critic, batch.observations, actions_pi), dim=1)
            loss = (ent_coef * log_prob - self._actor_q(q_pi)).mean()
            self._log("actor_sac_loss", loss.item())
            for name, extra in self._extra_actor_losses(batch).items():
                self._log(name, extra.item())
                loss = loss + extra
            self._log("actor_loss", loss.item())
            self.actor.optimizer.zero_grad()
            loss.backward()
        finally:
            for p in frozen:
                p.requires_grad_(True)
            self._policy_mean = None
        self.actor.optimizer.step()

    def _target_update(self) -> None:
        """SB3's Polyak update of the target critics (``polyak_update``), one foreach call per operation."""
        params: list[th.Tensor] = list(self.critic.parameters())
        targets: list[th.Tensor] = list(self.critic_target.parameters())
        if len(params) != len(targets):
            raise ValueError(f"the critic has {len(params)} parameters, its target {len(targets)}")
        with th.no_grad():  # the same two operations per tensor as polyak_update: t·(1 − τ), then + τ·p
            th._foreach_mul_(targets, 1 - self.tau)
            th._foreach_add_(targets, params, alpha=self.tau)
        if self.batch_norm_stats:
            polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)  # SB3 GH#996

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """SB3 2.9.2's ``SAC.train``, with the hooks (and RLPD's several critic updates per actor update).

        Note:
            With one critic update per actor update this is SB3's loop, step for step: sample, draw
            ``ã ~ π`` on the batch, update α, the critic, the actor, then the target critics. With
            ``k`` = :meth:`_critic_updates_per_actor_update` > 1, each group of ``k`` minibatches
            updates the critic (and its target) ``k`` times, and then ``ã``, α and the actor on the
            group's last minibatch (RLPD's order). α in every loss is its value before its update.
        """
        if type(self.policy).set_training_mode is SACPolicy.set_training_mode:
            sac_training_mode(self.policy, True)
        else:
            self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)
        foreach_optimizers(optimizers)
        self._logs = defaultdict(list)
        self._start_update(gradient_steps)
        k = max(1, self._critic_updates_per_actor_update(gradient_steps))
        for gradient_step in range(gradient_steps):
            batch = self._sample(batch_size)
            actor_turn = (gradient_step + 1) % k == 0
            if actor_turn and k == 1:  # SB3's order: ã and α's update come before the critic's
                actions_pi, log_prob = self._policy_sample(batch)
                ent_coef = self._ent_coef_step(log_prob)
                self._log("ent_coef", ent_coef.item())
            else:
                ent_coef = self._current_ent_coef()
            self._critic_step(batch, ent_coef)
            if gradient_step % self.target_update_interval == 0:
                self._target_update()
            if actor_turn:
                if k > 1:
                    actions_pi, log_prob = self._policy_sample(batch)
                    ent_coef = self._ent_coef_step(log_prob)
                    self._log("ent_coef", ent_coef.item())
                self._actor_step(batch, actions_pi, log_prob, ent_coef)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in self._logs.items():
            self.logger.record(f"train/{key}", np.mean(values))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_logs", "_target_values", "_policy_params", "_policy_mean"]


def _critic_own_parameters(critic: Any) -> list[th.Tensor]:
    """The parameters the critic's optimizer updates (SB3 leaves out a features extractor shared with the actor)."""
    optimizer = getattr(critic, "optimizer", None)
    if optimizer is None:  # a stand-in critic without an optimizer (the tests' stubs)
        return []
    return [p for group in optimizer.param_groups for p in group["params"] if p.requires_grad]
