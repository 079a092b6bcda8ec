"""SB3's SAC computations in cheaper forms that give the same values, bit for bit.

On a CPU the networks of these learners are small enough that most of an update goes to the cost
of each call (torch's module call, building distribution objects, Python loops over tensors), not
to arithmetic. Each function here is an SB3 (2.9.2) or torch computation restated with fewer
calls and the same operations in the same order; ``tests/test_baselines_fast_paths.py`` checks
each against the original and ``tests/test_baselines_sb3_restatement.py`` pins the originals'
source. Anything they do not recognise (another actor or critic class, gSDE, hooks) is called as
it is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import SquashedDiagGaussianDistribution
from stable_baselines3.common.policies import BaseModel, BasePolicy, ContinuousCritic
from stable_baselines3.sac.policies import LOG_STD_MAX, LOG_STD_MIN, Actor, SACPolicy
from torch.distributions import Distribution, Normal

__all__ = [
    "critic_values",
    "dist_params",
    "flat_training_mode",
    "foreach_optimizers",
    "policy_actions",
    "predict",
    "sac_predict",
    "sac_training_mode",
    "sample_actions",
    "sb3_squashed_actor",
    "squashed_samples",
]

_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
_MODULE_TRAIN = th.nn.Module.train


def flat_training_mode(module: th.nn.Module, mode: bool) -> None:
    """``module.train(mode)``: every submodule's ``training`` flag set, in one flat pass.

    Torch's ``train`` recurses module by module; SB3 calls it twice an env step (acting, then
    training), and on a small network the recursion costs more than twice this pass. A module
    with its own ``train`` (or a mode that is not a bool) gets torch's call instead.
    """
    modules = list(module.modules())
    if not isinstance(mode, bool) or any(type(m).train is not _MODULE_TRAIN for m in modules):
        module.train(mode)
        return
    for m in modules:
        object.__setattr__(m, "training", mode)


def sac_training_mode(policy: Any, mode: bool) -> None:
    """SB3's ``SACPolicy.set_training_mode`` (and TD3's): the actor's and the critic's modules flat, the targets left.

    SB3 keeps the target networks in evaluation mode for good (set once in ``_build``) and
    switches the actor and the critic; each is switched here by :func:`flat_training_mode` when it
    has SB3's ``set_training_mode`` (``self.train(mode)``), else by its own.
    """
    for part in (policy.actor, policy.critic):
        if type(part).set_training_mode is BaseModel.set_training_mode:
            flat_training_mode(part, mode)
        else:
            part.set_training_mode(mode)
    policy.training = mode


def _hooked(module: th.nn.Module) -> bool:
    """Whether calling ``module`` runs hooks (its own or global ones) that its ``forward`` alone would skip."""
    g = th.nn.modules.module
    return bool(
        module._forward_hooks
        or module._forward_pre_hooks
        or module._backward_hooks
        or module._backward_pre_hooks
        or g._global_forward_hooks
        or g._global_forward_pre_hooks
        or g._global_backward_hooks
        or g._global_backward_pre_hooks
    )


def _forward(module: th.nn.Module, x: th.Tensor) -> th.Tensor:
    """``module(x)``; without hooks, its ``forward`` (a ``Sequential``'s layer by layer).

    Torch's module call costs a few microseconds, and SB3's small networks make a dozen of them
    per pass: on a CPU that is a tenth of a critic's forward pass. The values are the same.
    """
    if _hooked(module):
        return module(x)  # type: ignore[no-any-return]
    if type(module) is th.nn.Sequential:
        for layer in module:
            x = _forward(layer, x)
        return x
    return module.forward(x)  # type: ignore[no-any-return]


def critic_values(critic: Any, observations: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
    """``critic(observations, actions)``: each critic's (B, 1) values, the same values with less overhead.

    Note:
        SB3's ``ContinuousCritic.forward`` (2.9.2) is restated with each network run by
        :func:`_forward`; any other critic (or one with hooks) is called as it is.
    """
    if type(critic) is not ContinuousCritic or _hooked(critic):
        return critic(observations, actions)  # type: ignore[no-any-return]
    with th.set_grad_enabled(not critic.share_features_extractor):  # as SB3
        features = critic.extract_features(observations, critic.features_extractor)
    qvalue_input = th.cat([features, actions], dim=1)
    return tuple(_forward(q_net, qvalue_input) for q_net in critic.q_networks)


def dist_params(actor: Any, observations: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """SB3's ``Actor.get_action_dist_params`` (2.9.2, no gSDE): the mean and clamped log std, via :func:`_forward`."""
    if type(actor).get_action_dist_params is not Actor.get_action_dist_params or actor.use_sde or _hooked(actor):
        mean_actions, log_std, _ = actor.get_action_dist_params(observations)
        return mean_actions, log_std
    features = actor.extract_features(observations, actor.features_extractor)
    latent_pi = _forward(actor.latent_pi, features)
    mean_actions = _forward(actor.mu, latent_pi)
    log_std = th.clamp(_forward(actor.log_std, latent_pi), LOG_STD_MIN, LOG_STD_MAX)
    return mean_actions, log_std


def sb3_squashed_actor(actor: Any) -> bool:
    """Whether ``actor.action_log_prob`` is SB3's squashed-Gaussian sampling, which :func:`sample_actions` restates."""
    return (
        type(actor).action_log_prob is Actor.action_log_prob
        and not actor.use_sde
        and type(actor.action_dist) is SquashedDiagGaussianDistribution
    )


def _checked_std(mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """SB3's standard deviation ``ones_like(mean) · exp(log_std)``, refused as torch's ``Normal`` refuses it."""
    std = th.ones_like(mean) * log_std.exp()
    if Distribution._validate_args and not bool(((mean == mean) & (std > 0)).all()):
        Normal(mean, std, validate_args=True)  # torch's own error for the invalid parameters
    return std


def squashed_samples(
    mean: th.Tensor, log_std: th.Tensor, epsilon: float, sizes: list[int] | None = None
) -> tuple[th.Tensor, th.Tensor]:
    """SB3's ``SquashedDiagGaussianDistribution.log_prob_from_params`` without the distribution objects.

    The operations of SB3 2.9.2 (``proba_distribution``, ``sample``, ``log_prob``) and of torch's
    ``Normal`` (``rsample``, ``log_prob``), one for one, so the values and gradients are the same
    bit for bit; building the two distribution objects is a third of the cost of a sample on a
    small network. With ``sizes`` the rows are that many groups whose noise is drawn one group
    after another, as separate calls would draw it.
    """
    std = _checked_std(mean, log_std)
    if sizes is None:
        eps = th.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_()
    else:  # one draw per group, in order: what torch's generator gives separate samples
        eps = th.cat([th.empty((n, *mean.shape[1:]), dtype=mean.dtype, device=mean.device).normal_() for n in sizes])
    gaussian = mean + eps * std
    actions = th.tanh(gaussian)
    log_prob = (-((gaussian - mean) ** 2) / (2 * std**2) - std.log() - _LOG_SQRT_2PI).sum(dim=1)
    log_prob -= th.sum(th.log(1 - actions**2 + epsilon), dim=1)
    return actions, log_prob


def sample_actions(actor: Any, observations: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
    """``actor.action_log_prob(observations)``: ``ã ~ π(·|s)`` and ``log π(ã|s)``, the same values, faster.

    Note:
        For SB3's SAC actor (squashed Gaussian, no gSDE) the sampling is restated without the
        distribution objects (:func:`squashed_samples`); any other actor's own method is called.

    Example:
        >>> from stable_baselines3 import SAC
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> actor = SAC("MlpPolicy", TaggedEnv(), policy_kwargs=dict(net_arch=[8]), seed=0).actor
        >>> obs = th.rand(4, 3)
        >>> _ = th.manual_seed(1); a, lp = actor.action_log_prob(obs)
        >>> _ = th.manual_seed(1); b, lq = sample_actions(actor, obs)
        >>> th.equal(a, b) and th.equal(lp, lq)
        True
    """
    if not sb3_squashed_actor(actor):
        return actor.action_log_prob(observations)  # type: ignore[no-any-return]
    mean, log_std = dist_params(actor, observations)
    return squashed_samples(mean, log_std, actor.action_dist.epsilon)


def policy_actions(actor: Any, observations: th.Tensor, deterministic: bool = False) -> th.Tensor:
    """``actor(observations, deterministic)``: SB3's ``Actor.forward``, the same actions (and draw) faster.

    Note:
        ``tanh`` of the mean, or of one Gaussian sample ``mean + ε·std`` (SB3's squashed Gaussian
        and torch's ``rsample``, without the distribution objects); any other actor is called.
    """
    if not sb3_squashed_actor(actor) or type(actor).forward is not Actor.forward or _hooked(actor):
        return actor(observations, deterministic)  # type: ignore[no-any-return]
    mean, log_std = dist_params(actor, observations)
    std = _checked_std(mean, log_std)
    if deterministic:
        return th.tanh(mean)
    return th.tanh(mean + th.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std)


def sac_predict(self: Any, observation: Any, deterministic: bool = False) -> th.Tensor:
    """SB3's ``SACPolicy._predict`` through :func:`policy_actions` (a policy class's ``_predict``)."""
    return policy_actions(self.actor, observation, deterministic)


def predict(
    policy: Any, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = False
) -> tuple[np.ndarray, Any]:
    """``policy.predict(...)``: SB3's ``BasePolicy.predict`` for a SAC policy, the same actions faster.

    Note:
        The training mode flat (:func:`flat_training_mode`) and the actor through
        :func:`policy_actions`; a policy with its own ``predict`` or ``_predict`` (IBRL's) is called.
    """
    if (
        type(policy).predict is not BasePolicy.predict
        or type(policy)._predict not in (SACPolicy._predict, sac_predict)
        or isinstance(observation, tuple)  # SB3's own check and message for a Gym (obs, info) pair
    ):
        return policy.predict(observation, state, episode_start, deterministic)  # type: ignore[no-any-return]
    if type(policy).set_training_mode is SACPolicy.set_training_mode:
        sac_training_mode(policy, False)
    else:
        policy.set_training_mode(False)
    obs_tensor, vectorized_env = policy.obs_to_tensor(observation)
    with th.no_grad():
        chosen = policy_actions(policy.actor, obs_tensor, deterministic)
    actions: np.ndarray = chosen.cpu().numpy().reshape((-1, *policy.action_space.shape))
    if isinstance(policy.action_space, spaces.Box):
        if policy.squash_output:
            actions = policy.unscale_action(actions)
        else:
            actions = np.clip(actions, policy.action_space.low, policy.action_space.high)
    if not vectorized_env:
        actions = actions.squeeze(axis=0)
    return actions, state


def foreach_optimizers(optimizers: list[Any]) -> None:
    """Run the optimizers' per-tensor updates as foreach calls where the user has not chosen.

    Torch's Adam (and its kin) picks the foreach implementation only for CUDA tensors; on a CPU it
    loops over the tensors in Python. The foreach form makes the same operations per tensor (the
    same values, bit for bit), with less Python per step; for a single tensor (SAC's entropy
    coefficient) the loop is the cheaper one and stays.
    """
    for optimizer in optimizers:
        for group in optimizer.param_groups:
            chosen = group.get("foreach", False) is not None or group.get("fused") or group.get("differentiable")
            if not chosen and len(group["params"]) > 1:
                group["foreach"] = True
