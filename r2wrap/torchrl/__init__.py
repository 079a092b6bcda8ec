"""TorchRL adapters: an R² replay buffer, demonstrations from Minari, envs that carry the success flag.

Needs the ``torchrl`` extra (``pip install torch==2.13.0`` first, then ``pip install "r2wrap[torchrl]"``).
"""

from __future__ import annotations

from r2wrap._deps import require

require("torch")
require("tensordict")
require("torchrl")

from r2wrap.torchrl.buffer import DEMO_KEY, RAW_REWARD_KEY, STEPS_KEY, R2Bonus, R2ReplayBuffer  # noqa: E402
from r2wrap.torchrl.demos import add_demonstrations, demo_tensordict  # noqa: E402
from r2wrap.torchrl.envs import SuccessReader, make_batched_env, make_env, wrap_env  # noqa: E402

__all__ = [
    "DEMO_KEY",
    "RAW_REWARD_KEY",
    "STEPS_KEY",
    "R2Bonus",
    "R2ReplayBuffer",
    "SuccessReader",
    "add_demonstrations",
    "demo_tensordict",
    "make_batched_env",
    "make_env",
    "wrap_env",
]
