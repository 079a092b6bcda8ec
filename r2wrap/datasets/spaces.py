"""``check_spaces``: refuse a dataset whose spaces do not match an env's, naming both shapes."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from r2wrap.errors import SpaceMismatchError

__all__ = ["check_spaces"]


def _shape(space: Any) -> Any:
    # A Dict space has no shape of its own: compare its keys and each key's shape.
    spaces = getattr(space, "spaces", None)
    if isinstance(spaces, Mapping):
        return {key: _shape(sub) for key, sub in sorted(spaces.items())}
    return getattr(space, "shape", None)


def check_spaces(dataset: Any, env: Any) -> None:
    """Raise unless ``dataset`` (a ``MinariDataset``) has the observation and action shapes of ``env``.

    Note:
        A ``Dict`` observation space matches when it has the same keys, each with the same shape.

    Example:
        >>> import gymnasium as gym
        >>> from r2wrap.datasets import load
        >>> check_spaces(load("r2wrap/metaworld-reach-v3/expert-v0"), gym.make("Pendulum-v1"))
        Traceback (most recent call last):
        ...
        r2wrap.errors.SpaceMismatchError: the dataset r2wrap/metaworld-reach-v3/expert-v0 does not match the env
        Pendulum-v1: observation shape (39,) in the dataset, (3,) in the env; action shape (4,) ...

    Args:
        dataset: a ``minari.MinariDataset`` (or anything with ``observation_space``/``action_space``).
        env: a ``gym.Env`` (or anything with ``observation_space``/``action_space``).

    Raises:
        SpaceMismatchError: the shapes differ; the message names both.
    """
    problems = []
    for kind in ("observation", "action"):
        ds, ev = _shape(getattr(dataset, f"{kind}_space")), _shape(getattr(env, f"{kind}_space"))
        if ds != ev:
            problems.append(f"{kind} shape {ds} in the dataset, {ev} in the env")
    if problems:
        ds_id = getattr(getattr(dataset, "spec", None), "dataset_id", None) or repr(dataset)
        spec = getattr(env, "spec", None)
        env_id = getattr(spec, "id", None) or repr(env)
        raise SpaceMismatchError(f"the dataset {ds_id} does not match the env {env_id}: {'; '.join(problems)}")
