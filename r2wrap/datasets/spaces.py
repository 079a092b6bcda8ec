"""Datasets against an env's spaces: ``check_spaces`` refuses a mismatch, naming both shapes;
``fit_to_env`` puts raw demo observations into the form of an env that extends them."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from r2wrap.errors import SpaceMismatchError
from r2wrap.transitions import Transitions

__all__ = ["check_spaces", "fit_to_env"]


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


def fit_to_env(demos: Transitions, env: Any) -> Transitions:
    """``demos`` with their observations in ``env``'s form.

    Note:
        A dataset stores an env's raw observations. An env whose observations extend the raw ones (a
        Meta-World task with ``relative_features=True``) says how through ``extend_observations`` on
        its unwrapped env; the demos' observations and next observations go through it. Demos that
        already have the env's observation shape, Dict observations, and envs without the method are
        left as they are: a mismatch is then the buffer's to report (``SpaceMismatchError``).
        ``r2wrap train`` calls this; call it yourself before ``add_demonstrations`` in your own loop.

    Example:
        >>> from r2wrap.datasets import load, to_transitions
        >>> from r2wrap.tasks import make_env
        >>> demos = to_transitions(load("r2wrap/metaworld-reach-v3/expert-v0"))
        >>> fit_to_env(demos, make_env("reach-v3", relative_features=True)).observations.shape[1:]
        (51,)

    Raises:
        InvalidParameterError: the env's ``extend_observations`` refuses the demos' observations.
    """
    shape = getattr(getattr(env, "observation_space", None), "shape", None)
    extend = getattr(getattr(env, "unwrapped", env), "extend_observations", None)
    obs = demos.observations
    if extend is None or shape is None or not isinstance(obs, np.ndarray) or obs.shape[1:] == shape:
        return demos
    return dataclasses.replace(demos, observations=extend(obs), next_observations=extend(demos.next_observations))
