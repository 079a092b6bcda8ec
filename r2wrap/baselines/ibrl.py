"""IBRL (Hu et al. 2023, "Imitation Bootstrapped Reinforcement Learning") on SAC-R² with the demo mix.

A behaviour-cloning policy is trained on the demonstrations once, then frozen. It proposes an
action beside the RL actor's, and the critic picks the better of the two, both when acting and
in the TD target's bootstrap. The BC policy is a submodule of the SAC policy (:class:`IBRLPolicy`),
so ``model.save`` / ``IBRL.load`` and the trainer's checkpoints carry it, together with the flag
that says it has been trained (a resumed run does not train it again).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import get_action_dim, preprocess_obs
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.common.type_aliases import PyTorchObs
from stable_baselines3.sac.policies import SACPolicy
from torch import nn
from torch.nn import functional as F

from r2wrap.baselines._fast import critic_values, sample_actions
from r2wrap.baselines._sac import Batch, HookedSAC
from r2wrap.baselines.bc import bc_loss
from r2wrap.baselines.rlpd import LayerNormSACPolicy
from r2wrap.errors import InvalidParameterError, NoDemonstrationsError
from r2wrap.sb3.demo_mix import DemoMixMixin, demo_rows

__all__ = ["IBRL", "BCActor", "IBRLLayerNormPolicy", "IBRLPolicy", "ibrl_td_target", "select_actions"]


def ibrl_td_target(
    rewards: th.Tensor,
    dones: th.Tensor,
    discounts: th.Tensor | float,
    next_q_rl: th.Tensor,
    next_log_prob: th.Tensor,
    next_q_bc: th.Tensor,
    ent_coef: th.Tensor | float,
) -> th.Tensor:
    """IBRL's target ``r + γ(1 − d)·max(Q̄(s', a'_RL) − α log π(a'_RL|s'), Q̄(s', a'_BC))``.

    Note:
        The RL branch is SAC's soft value; the BC branch has **no entropy term**: ``a'_BC`` comes
        from a deterministic policy, whose entropy SAC does not know, and ``−α log π(a'_BC|s')``
        under the *RL* actor would rate the BC proposal by how likely the RL actor finds it, which
        is not a value of either policy. IBRL itself is built on TD3, with no entropy anywhere; here
        the BC branch is the plain (hard) critic value.

    Example:
        >>> t = th.tensor
        >>> ibrl_td_target(t([[1.0], [1.0], [0.0]]), t([[0.0], [0.0], [1.0]]), 0.5,
        ...                t([[10.0], [10.0], [10.0]]), t([[-1.0], [-1.0], [-1.0]]), t([[11.0], [13.0], [99.0]]), 2.0)
        tensor([[7.0000],
                [7.5000],
                [0.0000]])
    """
    value = th.maximum(next_q_rl - ent_coef * next_log_prob, next_q_bc)
    return rewards + (1 - dones) * discounts * value


def select_actions(
    q_rl: th.Tensor, q_bc: th.Tensor, a_rl: th.Tensor, a_bc: th.Tensor, margin: float = 0.0
) -> tuple[th.Tensor, th.Tensor]:
    """Per row, the RL proposal where ``Q(a_RL) ≥ Q(a_BC) + margin``, else the BC one; and the (B,) mask of BC picks.

    Note:
        ``margin`` 0 is the plain rule: the higher value, the RL proposal on an exact tie. A
        ``margin`` > 0 hands the BC proposal the rows where the RL one is better by less than it.

    Example:
        >>> q_rl, q_bc, a_rl, a_bc = th.tensor([[1.0], [2.0]]), th.tensor([[3.0], [1.5]]), th.zeros(2, 1), th.ones(2, 1)
        >>> a, m = select_actions(q_rl, q_bc, a_rl, a_bc)
        >>> a.flatten().tolist(), m.tolist()
        ([1.0, 0.0], [True, False])
        >>> select_actions(q_rl, q_bc, a_rl, a_bc, margin=1.0)[1].tolist()  # row 1: RL better by .5 < 1
        [True, True]
    """
    use_bc = (q_bc + margin > q_rl).reshape(-1)
    return th.where(use_bc.reshape(-1, 1), a_bc, a_rl), use_bc


class BCActor(nn.Module):
    """A deterministic MLP ``s ↦ tanh(mlp(s))`` in SB3's squashed action space [-1, 1] (IBRL's BC policy).

    Note:
        Same hidden layers and activation as the SAC actor, its own features extractor. The buffer
        ``trained`` (saved with the policy's state) is set once :meth:`IBRL.pretrain_bc` has run.
    """

    trained: th.Tensor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
    ) -> None:
        super().__init__()
        self.observation_space, self.normalize_images = observation_space, normalize_images
        self.features_extractor = features_extractor
        dim = get_action_dim(action_space)
        self.mu = nn.Sequential(*create_mlp(features_extractor.features_dim, dim, net_arch, activation_fn, True))
        self.register_buffer("trained", th.zeros((), dtype=th.bool))

    def forward(self, obs: th.Tensor) -> th.Tensor:
        x = preprocess_obs(obs, self.observation_space, normalize_images=self.normalize_images)
        return self.mu(self.features_extractor(x))  # type: ignore[arg-type]


class _IBRLPolicyMixin:
    """The BC actor as a submodule of a SAC policy, and IBRL's action selection in ``_predict``."""

    actor: Any
    critic: Any
    actor_kwargs: dict[str, Any]
    observation_space: spaces.Space
    action_space: spaces.Space
    normalize_images: bool
    device: th.device
    make_features_extractor: Any
    select_margin: float = 0.0  # IBRL sets its own (see IBRL's ``select_margin``)

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)  # type: ignore[misc]
        self.bc_actor = BCActor(
            self.observation_space,
            self.action_space,
            list(self.actor_kwargs["net_arch"]),
            self.make_features_extractor(),
            self.actor_kwargs["activation_fn"],
            self.normalize_images,
        ).to(self.device)
        self.bc_actor.requires_grad_(False)  # frozen but while IBRL.pretrain_bc runs
        self.reset_bc_counts()

    def reset_bc_counts(self) -> tuple[int, int]:
        """The (BC picks, proposals) counted by stochastic ``_predict`` calls since the last reset; restart at 0."""
        counts = getattr(self, "_bc_counts", (0, 0))
        self._bc_counts = (0, 0)
        return counts

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        a_rl = self.actor(observation, deterministic)
        if not bool(self.bc_actor.trained):
            return a_rl
        a_bc = self.bc_actor(observation)
        q_rl = th.min(th.cat(self.critic(observation, a_rl), dim=1), dim=1, keepdim=True)[0]
        q_bc = th.min(th.cat(self.critic(observation, a_bc), dim=1), dim=1, keepdim=True)[0]
        actions, use_bc = select_actions(q_rl, q_bc, a_rl, a_bc, self.select_margin)
        if not deterministic:  # data collection (evaluation is deterministic)
            n_bc, n = self._bc_counts
            self._bc_counts = (n_bc + int(use_bc.sum()), n + len(use_bc))
        return actions


class IBRLPolicy(_IBRLPolicyMixin, SACPolicy):
    """SB3's SAC policy with IBRL's frozen BC actor (``bc_actor``) and action selection by the critics' min."""


class IBRLLayerNormPolicy(_IBRLPolicyMixin, LayerNormSACPolicy):
    """:class:`IBRLPolicy` with RLPD's LayerNorm critic (the recipe's ``critic_layer_norm``)."""


_POLICIES: dict[Any, type[SACPolicy]] = {
    "MlpPolicy": IBRLPolicy,
    SACPolicy: IBRLPolicy,
    LayerNormSACPolicy: IBRLLayerNormPolicy,
}


def _ibrl_policy(policy: Any) -> type[SACPolicy]:
    if isinstance(policy, type) and issubclass(policy, _IBRLPolicyMixin) and issubclass(policy, SACPolicy):
        return policy
    if policy in _POLICIES:
        return _POLICIES[policy]
    raise InvalidParameterError(
        f"`policy` should be 'MlpPolicy', SACPolicy, LayerNormSACPolicy or an IBRL policy class. Received {policy!r}"
    )


def _check_int(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise InvalidParameterError(f"`{name}` should be an integer >= 1. Received {value!r}")
    return int(value)


def _check_weight(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number) or not np.isfinite(value) or value < 0:
        raise InvalidParameterError(f"`{name}` should be a finite number >= 0. Received {value!r}")
    return float(value)


class IBRL(HookedSAC):
    """IBRL on SAC-R²: a frozen BC policy proposes actions beside the SAC actor; the critics pick.

    Note:
        - **BC policy**: :class:`BCActor` (the actor's ``net_arch``, tanh into [-1, 1]), trained by
          :meth:`pretrain_bc` at the start of the first ``learn`` — ``bc_updates`` Adam steps (the
          actor's optimizer class, learning rate and weight decay) on the mean squared error to
          ``demo_batch_size`` demo actions — and frozen from then on (no optimizer holds it). The
          demos come from the demo-mix store (``replay_buffer.demo_buffer``) or, with
          ``demo_fraction=0``, from the main buffer, which before the first env step holds only them.
          A loaded or resumed model has ``bc_actor.trained`` set and is not trained again.
        - **Acting** (``predict`` and data collection, which SB3 routes through ``policy._predict``):
          ``a_RL`` (sampled while collecting, the mean when deterministic) and ``a_BC``; the one with
          the higher **min over the critics** (the same pessimistic Q̄ as the target) is taken, the RL
          one on a tie; with ``select_margin`` m > 0 the RL one only where ``Q̄(a_RL) ≥ Q̄(a_BC) + m``
          (acting only: the TD target keeps the plain max). SB3's ``learning_starts`` random
          warm-up is kept, as for the other methods. Logs ``train/bc_chosen``: the share of BC
          proposals taken while collecting since the previous update.
        - **TD target**: :func:`ibrl_td_target` with Q̄ the min over the target critics; no entropy
          term on the BC branch (see there). Logs ``train/bc_chosen_target``, the share of rows
          whose bootstrap took the BC branch.
        - **Actor loss**: SAC's, plus, with ``lambda_bc`` λ > 0, SAC-BC's term
          ``λ · Σ_{demo rows} ‖π(s_i) − a_i‖²`` (:func:`r2wrap.baselines.bc.bc_loss`: summed over the
          demo rows of the batch, π the actor's deterministic mean action), which keeps the RL actor
          near the demos where the critic alone lets it drift away from them. The demo rows are the
          batch's demo-mix share (the last ``round(batch_size·demo_fraction)`` rows), so λ > 0 needs
          ``demo_fraction`` > 0. Logs ``train/bc_loss`` (unweighted) and ``train/bc_term``.
        - **Buffer**: SAC-R²'s (``R2DemoMixReplayBuffer``, demos R²-labelled and half of every batch
          with ``demo_fraction=0.5``), as ``build("ibrl", ...)`` makes it.

        Departures from IBRL's paper: SAC instead of TD3 (so the RL branch is a soft value), greedy
        selection (no Boltzmann "soft IBRL"), no actor dropout or ensemble of 5 critics (the shared
        recipe's ``n_critics``/``critic_layer_norm`` apply instead).

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> from r2wrap.baselines._toy import toy_demos
        >>> model = IBRL("MlpPolicy", TaggedEnv(success_at=3), bc_updates=20, demo_batch_size=4, learning_starts=10,
        ...              policy_kwargs=dict(net_arch=[8]), seed=0)
        >>> model.add_demonstrations(toy_demos(2, 3))
        6
        >>> _ = model.learn(20)
        >>> bool(model.policy.bc_actor.trained), any(p.requires_grad for p in model.policy.bc_actor.parameters())
        (True, False)

    Args:
        policy, env: as SB3's SAC (``"MlpPolicy"`` or ``LayerNormSACPolicy``: their IBRL forms are used).
        bc_updates: BC pretraining updates (≥ 1).
        demo_batch_size: demo rows per BC pretraining update (≥ 1).
        lambda_bc: weight λ ≥ 0 of the BC term in the RL actor's loss (0: none, IBRL's).
        select_margin: m ≥ 0 by which the RL proposal must beat the BC one when acting (0: IBRL's rule).
        **kwargs: SB3 SAC's.

    Raises:
        InvalidParameterError: a bad ``bc_updates``, ``demo_batch_size``, ``lambda_bc``, ``select_margin``
            or ``policy``; (from ``learn``) ``lambda_bc`` > 0 with a buffer that has no demo share.
        NoDemonstrationsError: (from ``learn``) no demonstrations to pretrain the BC policy on.
    """

    demo_relabel: ClassVar[bool] = True
    policy: IBRLPolicy

    def __init__(
        self,
        policy: Any,
        env: Any,
        bc_updates: int = 2000,
        demo_batch_size: int = 64,
        lambda_bc: float = 0.0,
        select_margin: float = 0.0,
        **kwargs: Any,
    ) -> None:
        self.bc_updates = _check_int("bc_updates", bc_updates)
        self.demo_batch_size = _check_int("demo_batch_size", demo_batch_size)
        self.lambda_bc = _check_weight("lambda_bc", lambda_bc)
        self.select_margin = _check_weight("select_margin", select_margin)
        super().__init__(_ibrl_policy(policy), env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        # Also after load(): SB3 puts the saved attributes in place before it calls _setup_model.
        self.policy.select_margin = self.select_margin

    # -- the BC policy -----------------------------------------------------------------------------
    @property
    def bc_actor(self) -> BCActor:
        """The policy's frozen BC actor."""
        return self.policy.bc_actor

    def _bc_source(self) -> Any:
        store = getattr(self.replay_buffer, "demo_buffer", None)
        if store is not None and store.size() > 0:
            return store
        if self.replay_buffer is not None and self.replay_buffer.size() > 0:
            return self.replay_buffer
        raise NoDemonstrationsError(
            f"{type(self).__name__} pretrains its BC policy on the demonstrations, but the buffer holds none: "
            "build it with r2wrap.baselines.build('ibrl', env, demos=...) or call model.add_demonstrations(demos) "
            "before learn()"
        )

    def pretrain_bc(self) -> float:
        """Train the BC actor for ``bc_updates`` updates on the demos and freeze it; return the last 100's mean loss."""
        source, bc = self._bc_source(), self.bc_actor
        bc.requires_grad_(True)
        kwargs = {"lr": self.lr_schedule(1), **self.policy.optimizer_kwargs}  # the actor's optimizer settings
        optimizer = self.policy.optimizer_class(bc.parameters(), **kwargs)
        losses: list[float] = []
        bc.train(True)
        for _ in range(self.bc_updates):
            batch = source.sample(self.demo_batch_size, env=self._vec_normalize_env)
            loss = F.mse_loss(bc(batch.observations), batch.actions)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
        bc.train(False)
        bc.requires_grad_(False)
        bc.trained.fill_(True)
        return float(np.mean(losses[-100:]))

    def _setup_learn(self, total_timesteps: int, *args: Any, **kwargs: Any) -> Any:
        out = super()._setup_learn(total_timesteps, *args, **kwargs)
        if not bool(self.bc_actor.trained):
            self.logger.record("train/bc_pretrain_loss", self.pretrain_bc())
        return out

    # -- the TD target -----------------------------------------------------------------------------
    def _critic_target(self, batch: Batch, ent_coef: th.Tensor) -> th.Tensor:
        discounts = batch.discounts if batch.discounts is not None else self.gamma
        next_obs = batch.next_observations
        a_rl, log_prob = sample_actions(self.actor, next_obs)
        q_rl = th.min(th.cat(critic_values(self.critic_target, next_obs, a_rl), dim=1), dim=1, keepdim=True)[0]
        log_prob = log_prob.reshape(-1, 1)
        if not bool(self.bc_actor.trained):  # train() before learn(): SAC's target
            q_bc = th.full_like(q_rl, -th.inf)
        else:
            a_bc = self.bc_actor(next_obs)
            q_bc = th.min(th.cat(critic_values(self.critic_target, next_obs, a_bc), dim=1), dim=1, keepdim=True)[0]
        self._log("bc_chosen_target", (q_bc > q_rl - ent_coef * log_prob).float().mean().item())
        return ibrl_td_target(batch.rewards, batch.dones, discounts, q_rl, log_prob, q_bc, ent_coef)

    # -- the BC term on the RL actor ----------------------------------------------------------------
    def _sample(self, batch_size: int) -> Batch:
        batch = super()._sample(batch_size)
        if self.lambda_bc == 0:
            return batch
        fraction = getattr(self.replay_buffer, "demo_fraction", 0.0)
        n_demo = demo_rows(batch_size, fraction) if isinstance(self.replay_buffer, DemoMixMixin) else 0
        if n_demo == 0:
            raise InvalidParameterError(
                f"`lambda_bc`={self.lambda_bc!r} puts a BC term on the demo rows of each batch, but "
                f"{type(self.replay_buffer).__name__} (demo_fraction={fraction!r}) draws none: "
                "set demo_fraction > 0 (the demo mix) or lambda_bc=0"
            )
        # DemoMixMixin.sample puts the online rows first, then the n_demo demo rows.
        is_demo = th.arange(batch_size, device=batch.rewards.device).reshape(-1, 1) >= batch_size - n_demo
        return batch._replace(is_demo=is_demo)

    def _extra_actor_losses(self, batch: Batch) -> dict[str, th.Tensor]:
        out = super()._extra_actor_losses(batch)
        if self.lambda_bc == 0 or batch.is_demo is None:
            return out
        rows = batch.is_demo.reshape(-1)
        loss = bc_loss(self._mean_action(batch.observations, rows), batch.actions[rows])
        self._log("bc_loss", loss.item())
        return {**out, "bc_term": self.lambda_bc * loss}

    def _start_update(self, gradient_steps: int) -> None:
        """Log ``train/bc_chosen`` for the actions collected since the last update."""
        super()._start_update(gradient_steps)
        n_bc, n = self.policy.reset_bc_counts()
        if n:  # a running mean until the logger's next dump (one action per call with train_freq=1)
            self.logger.record_mean("train/bc_chosen", n_bc / n)
