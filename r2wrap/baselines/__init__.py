"""The paper's comparison learners as small subclasses of SB3's SAC, by name.

========  ===========  ==========================================================================
method    class        what differs from SB3's SAC
========  ===========  ==========================================================================
sac       ``SAC``      nothing; no demonstrations
demo      ``SACDemo``  demonstrations in the replay buffer, raw rewards
fd        ``SACfD``    + ``lambda_n`` · n-step TD loss (same rows as the 1-step loss); demos in buffer
bc        ``SACBC``    separate demo buffer mixed into every batch; + ``lambda_bc`` · Σ BC loss
sail      ``SACSAIL``  + ``sail_alpha`` · clip(max(Q̄, G) − V̄) in the TD target; demos in buffer
r2        ``SAC``      R² labels on demos and online successes; demos half of every batch
                       (``R2DemoMixReplayBuffer``, ``demo_fraction=0.5``; 0: ``R2ReplayBuffer``)
stir2     ``STIR2``    R² + n-step + BC + SAIL, each weight configurable
bconly    ``BCOnly``   behaviour cloning on the demos alone, no env step (the floor)
rlpd      ``RLPD``     RLPD (Ball et al. 2023): 50/50 demo mix, LayerNorm critic, critic ensemble
                       with a min over 2 random target critics, several critic updates per step
ibrl      ``IBRL``     IBRL (Hu et al. 2023) on SAC-R² with r2's demo mix: a frozen BC policy
                       proposes an action beside the actor's; the critics pick, acting and in
                       the TD target
========  ===========  ==========================================================================

Every method also takes the shared recipe settings, each its own key of :func:`defaults`:
``demo_fraction``, ``critic_layer_norm``, ``n_critics``, ``gradient_steps``, ``learning_rate``,
``her``, ``cql_weight`` (a conservative term on the policy's actions in the critic loss; ``sac`` and
``r2`` then train with ``HookedSAC``, SB3's update restated). Dict observations (the Fetch tasks)
are taken by ``sac``, ``demo`` and ``r2`` (``DICT_METHODS``), with ``demo_fraction=0`` and,
optionally, ``her=True`` (SB3's HerReplayBuffer).

``METHODS``, :func:`defaults` and :func:`build` need no torch until a model is built; the learner
classes load on first access (``from r2wrap.baselines import SACBC``). All of them share one
restatement of SB3's update with hooks (``r2wrap.baselines._sac.HookedSAC``).
"""

from __future__ import annotations

import importlib
from typing import Any

from r2wrap.baselines.registry import DICT_METHODS, METHODS, build, defaults, method_keys

__all__ = [
    "DICT_METHODS",
    "IBRL",
    "METHODS",
    "RLPD",
    "SACBC",
    "SACSAIL",
    "STIR2",
    "BCOnly",
    "SACDemo",
    "SACfD",
    "build",
    "defaults",
    "method_keys",
]

_LAZY = {
    "SACDemo": "r2wrap.baselines.demo",
    "SACfD": "r2wrap.baselines.fd",
    "SACBC": "r2wrap.baselines.bc",
    "SACSAIL": "r2wrap.baselines.sail",
    "STIR2": "r2wrap.baselines.stir2",
    "BCOnly": "r2wrap.baselines.bconly",
    "RLPD": "r2wrap.baselines.rlpd",
    "IBRL": "r2wrap.baselines.ibrl",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'r2wrap.baselines' has no attribute {name!r}")
