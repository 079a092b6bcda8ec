"""Stub networks with known outputs, for the loss-by-hand tests.

Q1(s, a) = s₀ + a, Q2(s, a) = s₀ + 2a (so min Q is known); π(s) samples ã = 0.5 with log π(ã|s) = −1
and has the deterministic action s₁.
"""

from __future__ import annotations

from typing import Any

import torch as th


class StubCritic:
    def __call__(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return obs[:, :1] + actions, obs[:, :1] + 2 * actions


class StubActor:
    def action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return th.full((len(obs), 1), 0.5), th.full((len(obs),), -1.0)

    def __call__(self, obs: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return obs[:, 1:2]


def stub(model: Any) -> Any:
    """``model`` with the stub critic (as its target too) and actor."""
    model.critic = model.critic_target = StubCritic()
    model.actor = StubActor()
    return model
