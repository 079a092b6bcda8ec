"""Stable-Baselines3 adapters: the R² callback, replay buffers and demonstration loading.

Needs the ``sb3`` extra (``pip install torch==2.13.0`` first, then ``pip install "r2wrap[sb3]"``).
"""

from __future__ import annotations

from r2wrap._deps import require

require("torch")
require("stable_baselines3")

from r2wrap.sb3._gamma import GammaMismatchError, MissingGammaError, check_buffer_gamma  # noqa: E402
from r2wrap.sb3.boundaries import abandon_episodes  # noqa: E402
from r2wrap.sb3.buffer import R2BufferMixin, R2DictReplayBuffer, R2NStepReplayBuffer, R2ReplayBuffer  # noqa: E402
from r2wrap.sb3.callback import EpisodeCutCallback, R2Callback  # noqa: E402
from r2wrap.sb3.demo_mix import DemoMixReplayBuffer, R2DemoMixReplayBuffer  # noqa: E402
from r2wrap.sb3.demos import add_demonstrations  # noqa: E402

__all__ = [
    "DemoMixReplayBuffer",
    "EpisodeCutCallback",
    "GammaMismatchError",
    "MissingGammaError",
    "R2BufferMixin",
    "R2Callback",
    "R2DemoMixReplayBuffer",
    "R2DictReplayBuffer",
    "R2NStepReplayBuffer",
    "R2ReplayBuffer",
    "abandon_episodes",
    "add_demonstrations",
    "check_buffer_gamma",
]
