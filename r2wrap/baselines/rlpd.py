"""RLPD's recipe: a LayerNorm critic (for every learner) and the RLPD learner (Ball et al. 2023).

RLPD ("Efficient Online Reinforcement Learning with Offline Data", arXiv 2302.02948) is SAC with
four choices, each one setting here: symmetric sampling (half of every batch from the
demonstrations: :class:`r2wrap.sb3.DemoMixReplayBuffer`, ``demo_fraction``), LayerNorm in the
critic (:class:`LayerNormSACPolicy`, ``critic_layer_norm``), a critic ensemble whose target takes
the minimum over a random subset (``n_critics``, ``target_critics``), and several critic updates
per env step (``gradient_steps``).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn
from torch.nn import functional as F

from r2wrap.baselines._fast import foreach_optimizers, sac_predict, sac_training_mode, sample_actions
from r2wrap.baselines._sac import HookedSAC
from r2wrap.errors import InvalidParameterError

__all__ = [
    "RLPD",
    "EnsembleLayerNorm",
    "EnsembleLinear",
    "LayerNormContinuousCritic",
    "LayerNormSACPolicy",
    "LayerNormTD3Policy",
]


class EnsembleLinear(nn.Module):
    """``n`` independent linear layers applied in one batched matmul: (n, B, in) → (n, B, out).

    Note:
        Initialised as ``torch.nn.Linear`` (weights and biases uniform in ±1/√in), each member on
        its own. One ``baddbmm`` for all members is what makes a 10-critic ensemble cost about 1.4×
        two separate critics on a CPU (measured: 6.7 ms against 4.9 ms per update at [64, 64]).
    """

    def __init__(self, n: int, in_features: int, out_features: int) -> None:
        super().__init__()
        bound = 1.0 / math.sqrt(in_features)
        self.weight = nn.Parameter(th.empty(n, in_features, out_features).uniform_(-bound, bound))
        self.bias = nn.Parameter(th.empty(n, 1, out_features).uniform_(-bound, bound))

    def forward(self, x: th.Tensor, members: th.Tensor | None = None) -> th.Tensor:
        """``x`` (n, B, in) through each member; with ``members`` (k indices), (k, B, in) through those."""
        if members is None:
            return th.baddbmm(self.bias, x, self.weight)
        return th.baddbmm(self.bias[members], x, self.weight[members])


class EnsembleLayerNorm(nn.Module):
    """``torch.nn.LayerNorm`` over the last dimension, with each member's own scale and shift."""

    def __init__(self, n: int, features: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.features, self.eps = features, eps
        self.weight = nn.Parameter(th.ones(n, 1, features))
        self.bias = nn.Parameter(th.zeros(n, 1, features))

    def forward(self, x: th.Tensor, members: th.Tensor | None = None) -> th.Tensor:
        """As :class:`EnsembleLinear`: all members, or the ``members`` given."""
        weight, bias = (self.weight, self.bias) if members is None else (self.weight[members], self.bias[members])
        return F.layer_norm(x, (self.features,), eps=self.eps) * weight + bias


_MEMBERWISE = (EnsembleLinear, EnsembleLayerNorm)


class LayerNormContinuousCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` with a LayerNorm after every hidden linear layer, its critics batched.

    Note:
        RLPD's critic: per hidden layer Linear → LayerNorm → activation, none after the output
        layer. The normalisation bounds the critic's values on actions far from the data, which
        keeps a critic trained on a few demonstrations from extrapolating wildly. The
        ``n_critics`` members are independent networks (own weights, own initialisation), computed
        together with :class:`EnsembleLinear` / :class:`EnsembleLayerNorm`: the same function as
        ``n_critics`` separate ``nn.Sequential`` critics (``tests/test_demo_mix_learners.py``
        checks it against them), at a fraction of the cost. The rest — features extractor, the
        tuple of ``n_critics`` (B, 1) values ``forward`` returns, ``q1_forward`` — is SB3's critic.

    Example:
        >>> import gymnasium as gym
        >>> from stable_baselines3.common.torch_layers import FlattenExtractor
        >>> obs = gym.spaces.Box(-1, 1, (3,)); act = gym.spaces.Box(-1, 1, (1,))
        >>> critic = LayerNormContinuousCritic(obs, act, [8, 8], FlattenExtractor(obs), 3, n_critics=3)
        >>> [type(m).__name__ for m in critic.ensemble]
        ['EnsembleLinear', 'EnsembleLayerNorm', 'ReLU', 'EnsembleLinear', 'EnsembleLayerNorm', 'ReLU', 'EnsembleLinear']
        >>> [q.shape for q in critic(th.zeros(5, 3), th.zeros(5, 1))]
        [torch.Size([5, 1]), torch.Size([5, 1]), torch.Size([5, 1])]
    """

    def __init__(
        self,
        observation_space: Any,
        action_space: Any,
        net_arch: list[int],
        features_extractor: BaseFeaturesExtractor,
        features_dim: int,
        activation_fn: type[nn.Module] = nn.ReLU,
        normalize_images: bool = True,
        n_critics: int = 2,
        share_features_extractor: bool = True,
    ) -> None:
        # SB3's plumbing (features extractor, flags) with no networks of its own; ours are batched
        super().__init__(
            observation_space,
            action_space,
            net_arch,
            features_extractor,
            features_dim,
            activation_fn,
            normalize_images,
            0,
            share_features_extractor,
        )
        self.n_critics = n_critics
        dims = [features_dim + get_action_dim(self.action_space), *net_arch]
        layers: list[nn.Module] = []
        for fan_in, fan_out in itertools.pairwise(dims):
            layers += [
                EnsembleLinear(n_critics, fan_in, fan_out),
                EnsembleLayerNorm(n_critics, fan_out),
                activation_fn(),
            ]
        layers.append(EnsembleLinear(n_critics, dims[-1], 1))
        self.ensemble = nn.Sequential(*layers)

    def _run(self, x: th.Tensor, members: th.Tensor | None = None) -> th.Tensor:
        """The (n or k, B, in) input through the layers (all members, or ``members``).

        Each layer's ``forward`` is called directly unless it has hooks: the module-call overhead is
        a sixth of a small critic's time on a CPU.
        """
        for layer in self.ensemble:
            call = layer if layer._forward_hooks or layer._forward_pre_hooks else layer.forward
            x = call(x, members) if isinstance(layer, _MEMBERWISE) else call(x)
        return x

    def _q_values(self, features: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        x = th.cat([features, actions], dim=1)
        if self.ensemble._forward_hooks or self.ensemble._forward_pre_hooks:
            return tuple(self.ensemble(x.unsqueeze(0).expand(self.n_critics, *x.shape)).unbind(0))
        return tuple(self._run(x.unsqueeze(0).expand(self.n_critics, *x.shape)).unbind(0))

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        # as SB3: the features extractor learns from the actor's loss only when it is shared
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        return self._q_values(features, actions)

    def member_values(self, obs: th.Tensor, actions: th.Tensor, members: th.Tensor) -> th.Tensor:
        """The (B, k) values of the critics ``members`` (k indices), in that order; the others are not computed.

        Each member's values are the ones :meth:`forward` gives it (the same operations on the same
        weights): RLPD's TD target uses 2 of 10 critics, and computing only those two is what
        makes a 10-critic target cost little more than SAC's.

        Example:
            >>> import gymnasium as gym
            >>> from stable_baselines3.common.torch_layers import FlattenExtractor
            >>> obs = gym.spaces.Box(-1, 1, (3,)); act = gym.spaces.Box(-1, 1, (1,))
            >>> critic = LayerNormContinuousCritic(obs, act, [8], FlattenExtractor(obs), 3, n_critics=4)
            >>> s, a = th.randn(5, 3), th.randn(5, 1)
            >>> th.equal(critic.member_values(s, a, th.tensor([3, 1])), th.cat(critic(s, a), dim=1)[:, [3, 1]])
            True
        """
        with th.set_grad_enabled(not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)
        x = th.cat([features, actions], dim=1)
        return self._run(x.unsqueeze(0).expand(len(members), *x.shape), members).squeeze(-1).T

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The first critic's value (TD3's actor loss), as SB3's."""
        with th.no_grad():
            features = self.extract_features(obs, self.features_extractor)
        return self._q_values(features, actions)[0]


class LayerNormSACPolicy(SACPolicy):
    """SB3's SAC policy whose critics are :class:`LayerNormContinuousCritic` (the actor is unchanged).

    Note:
        Pass it instead of ``"MlpPolicy"``: ``SAC(LayerNormSACPolicy, env, policy_kwargs=dict(n_critics=10))``;
        it saves and loads as any SB3 policy class. Its optimizers take torch's foreach form unless
        ``optimizer_kwargs`` choose (the same updates bit for bit, less Python per step on a CPU),
        ``set_training_mode`` sets SB3's modules' flags in flat passes, and ``_predict`` samples the
        actor's action without building distribution objects (the same actions).
    """

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        foreach_optimizers([self.actor.optimizer, self.critic.optimizer])

    def set_training_mode(self, mode: bool) -> None:
        """SB3's (the actor and the critic, not the target critic), each in one flat pass over its modules."""
        sac_training_mode(self, mode)

    _predict = sac_predict  # SB3's actor(observation, deterministic), without the distribution objects

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        """SB3's ``make_critic`` with the LayerNorm critic."""
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormContinuousCritic(**critic_kwargs).to(self.device)


class LayerNormTD3Policy(TD3Policy):
    """SB3's TD3/DDPG policy whose critics are :class:`LayerNormContinuousCritic` (foreach optimizers, as above)."""

    def _build(self, lr_schedule: Any) -> None:
        super()._build(lr_schedule)
        foreach_optimizers([self.actor.optimizer, self.critic.optimizer])

    def set_training_mode(self, mode: bool) -> None:
        """SB3's (the actor and the critic, not the targets), each in one flat pass over its modules."""
        sac_training_mode(self, mode)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        """SB3's ``make_critic`` with the LayerNorm critic."""
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return LayerNormContinuousCritic(**critic_kwargs).to(self.device)


class RLPD(HookedSAC):
    """SAC the RLPD way: ``gradient_steps`` critic updates per env step, then one actor and α update.

    Note:
        With the demo mix (``replay_buffer_class=DemoMixReplayBuffer``, ``demo_fraction=0.5``), the
        LayerNorm critic (:class:`LayerNormSACPolicy`) and ``policy_kwargs=dict(n_critics=N)``, this
        is RLPD's learner (``ikostrikov/rlpd``, ``rlpd/agents/sac/sac_learner.py``) with SB3's SAC
        losses:

        - the TD target takes ``min`` over ``target_critics`` target critics drawn at random
          (without replacement, one draw per update, torch's generator) out of ``n_critics``
          (RLPD: 2 of 10; None: all, as SB3), minus ``α log π`` (the entropy backup is kept);
        - each call of ``train(gradient_steps)`` makes ``gradient_steps`` critic updates (each its
          own minibatch, Polyak update after each) and then **one** actor update and one entropy
          coefficient update on the last minibatch (RLPD's ``update``: the update-to-data ratio
          applies to the critic; HookedSAC's ``train`` with
          ``_critic_updates_per_actor_update`` = ``gradient_steps``);
        - the actor maximises the **mean** of the critics (RLPD's ``qs.mean(axis=0)``), not their min.

        The rewards are the env's (no R² labels): this is the method a user would pick instead of R².
        RLPD's own settings (GPU): UTD 20, 10 critics, min over 2, [256, 256] nets, batch 256 (128
        + 128), lr 3e-4, γ 0.99. ``defaults("rlpd")`` keeps 10 critics and the min over 2 (the
        batched critic makes 10 cost about 1.4× two), takes UTD 2 instead of 20, and the project's
        shared settings otherwise ([64, 64], batch 64 = 32 online + 32 demo rows, lr 1e-3, γ 0.95,
        weight decay 1e-4) so that only the recipe differs from the other methods. Measured on a
        2-core x86 CPU, one torch thread (reach-v3, 1500 steps of which 1000 train, ``r2wrap train``): 23 env steps/s
        against 33–50 for ``r2`` in the same sequence; per update, 13 ms for a 10-critic critic step
        against 13 ms for SAC's whole update, so each env step costs about 2.3× SAC's. Lower
        ``gradient_steps`` or ``n_critics`` to trade fidelity for speed. Train with one torch
        thread (``torch.set_num_threads(1)``, as ``r2wrap train`` does): on a busy 2-core machine
        the batched critic ran 10× slower with torch's default of two threads (99 s against 9 s
        for 300 steps on button-press-v3).

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> model = RLPD(LayerNormSACPolicy, TaggedEnv(), target_critics=2, gradient_steps=3, learning_starts=10,
        ...              policy_kwargs=dict(net_arch=[8], n_critics=4), seed=0)
        >>> _ = model.learn(20)
        >>> model.critic.n_critics, model._n_updates  # 10 env steps trained on, 3 critic updates each
        (4, 30)

    Args:
        policy, env: as SB3's SAC (``LayerNormSACPolicy`` for RLPD's critic).
        target_critics: how many target critics the TD target's min takes (≥ 1, ≤ ``n_critics``; None: all).
        **kwargs: SB3 SAC's.

    Raises:
        InvalidParameterError: ``target_critics`` not None nor an integer in [1, n_critics].
    """

    def __init__(self, policy: Any, env: Any, target_critics: int | None = 2, **kwargs: Any) -> None:
        if target_critics is not None and (
            isinstance(target_critics, bool) or not isinstance(target_critics, int) or target_critics < 1
        ):
            raise InvalidParameterError(
                f"`target_critics` should be None or an integer >= 1. Received {target_critics!r}"
            )
        self.target_critics = target_critics
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        n, k = self.critic.n_critics, self.target_critics
        if k is not None and k > n:
            raise InvalidParameterError(f"`target_critics` should be at most n_critics ({n}). Received {k!r}")

    def _soft_value(self, observations: th.Tensor, ent_coef: th.Tensor) -> th.Tensor:
        actions, log_prob = sample_actions(self.actor, observations)
        critic, k = self.critic_target, self.target_critics
        n = critic.n_critics
        if k is None or k >= n:
            q = th.cat(critic(observations, actions), dim=1)
        elif isinstance(critic, LayerNormContinuousCritic):  # only the drawn members are computed
            q = critic.member_values(observations, actions, th.randperm(n)[:k])
        else:
            q = th.cat(critic(observations, actions), dim=1)
            q = q[:, th.randperm(q.shape[1])[:k].to(q.device)]
        return th.min(q, dim=1, keepdim=True)[0] - ent_coef * log_prob.reshape(-1, 1)

    def _actor_q(self, q_pi: th.Tensor) -> th.Tensor:
        return q_pi.mean(dim=1, keepdim=True)

    def _critic_updates_per_actor_update(self, gradient_steps: int) -> int:
        return gradient_steps
