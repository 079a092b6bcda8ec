"""Training runs: the config, evaluation, the run folder and crash-safe checkpoints.

:func:`train` needs the ``sb3`` extra; :class:`TrainConfig` needs only PyYAML to load files.
"""

from __future__ import annotations

import importlib
from typing import Any

from r2wrap.training.config import TrainConfig

__all__ = ["TrainConfig", "TrainResult", "resume_config", "train"]


def __getattr__(name: str) -> Any:
    if name in ("train", "resume_config", "TrainResult"):
        return getattr(importlib.import_module("r2wrap.training.trainer"), name)
    raise AttributeError(f"module 'r2wrap.training' has no attribute {name!r}")
