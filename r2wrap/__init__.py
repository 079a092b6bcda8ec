"""r2wrap: R² (Reward Relabelling) for any off-policy learner on sparse-reward tasks.

The core (this namespace) needs only numpy and gymnasium. Framework adapters live in
:mod:`r2wrap.sb3` and :mod:`r2wrap.torchrl`; the task suites (Meta-World, PyBullet,
Gymnasium-Robotics), experts, Minari datasets and :mod:`r2wrap.bench` load lazily.
"""

from __future__ import annotations

import importlib
from typing import Any

from r2wrap._version import __version__
from r2wrap.bound import check_bonus, max_bonus, no_delay_bonus
from r2wrap.episodes import Episode, EpisodeEnd, EpisodeRelabeler, episode_end
from r2wrap.errors import (
    BonusAboveBoundError,
    CorruptDatasetError,
    DependencyNotInstalled,
    GammaMismatchError,
    InvalidParameterError,
    MissingGammaError,
    MissingSuccessSignalError,
    R2Error,
    ScheduleConflictError,
    SpaceMismatchError,
    UndiscountedBoundWarning,
)
from r2wrap.relabel import bonus_mask, relabel_rewards, steps_to_end
from r2wrap.schedule import BonusSchedule
from r2wrap.wrapper import SUCCESS_KEYS, RewardRelabelWrapper

__all__ = [
    "SUCCESS_KEYS",
    "BonusAboveBoundError",
    "BonusSchedule",
    "CorruptDatasetError",
    "DependencyNotInstalled",
    "Episode",
    "EpisodeEnd",
    "EpisodeRelabeler",
    "GammaMismatchError",
    "InvalidParameterError",
    "MissingGammaError",
    "MissingSuccessSignalError",
    "R2Error",
    "RewardRelabelWrapper",
    "ScheduleConflictError",
    "SpaceMismatchError",
    "UndiscountedBoundWarning",
    "__version__",
    "bonus_mask",
    "check_bonus",
    "episode_end",
    "make_env",
    "max_bonus",
    "no_delay_bonus",
    "relabel_rewards",
    "steps_to_end",
]


def make_env(task: str, seed: int | None = None, **options: Any) -> Any:
    """Build a registered task already in R² form (see :mod:`r2wrap.tasks`)."""
    from r2wrap.tasks import make_env as _make_env

    return _make_env(task, seed=seed, **options)


_SUBMODULES = ("baselines", "bench", "datasets", "experts", "sb3", "tasks", "testing", "torchrl", "training")


def __getattr__(name: str) -> Any:
    """Load the optional sub-packages on first use: ``r2wrap.datasets.load(...)`` just works."""
    if name in _SUBMODULES:
        return importlib.import_module(f"r2wrap.{name}")
    raise AttributeError(f"module 'r2wrap' has no attribute {name!r}")
