"""Joining two SB3 samples row-wise: the online rows of a batch, then its demonstration rows."""

from __future__ import annotations

from typing import Any

import torch as th

from r2wrap.errors import R2Error

__all__ = ["cat_samples"]


def cat_samples(online: Any, demo: Any) -> Any:
    """Concatenate two samples of one layout along the batch dimension, field by field.

    Note:
        The samples are SB3's (``ReplayBufferSamples``, ``DictReplayBufferSamples``, the R² and
        n-step ones) or any NamedTuple of tensors: a field that is a NamedTuple is joined field by
        field, a dict (Dict observations) key by key, a field None in both stays None. The online
        rows come first, so row ``i < len(online)`` of the result is online row ``i``.

    Example:
        >>> from stable_baselines3.common.type_aliases import ReplayBufferSamples
        >>> a = ReplayBufferSamples(*(th.zeros(2, 1) for _ in range(5)), discounts=None)
        >>> b = ReplayBufferSamples(*(th.ones(1, 1) for _ in range(5)), discounts=None)
        >>> joined = cat_samples(a, b)
        >>> joined.rewards.reshape(-1).tolist(), joined.discounts
        ([0.0, 0.0, 1.0], None)

    Raises:
        R2Error: a field that only one of the samples has.
    """
    if online is None or demo is None:
        if online is not None or demo is not None:
            raise R2Error("the online and demonstration samples differ in their fields")
        return None
    if isinstance(online, tuple):
        return type(online)(*(cat_samples(a, b) for a, b in zip(online, demo, strict=True)))
    if isinstance(online, dict):  # Dict observations: key by key
        return {key: cat_samples(value, demo[key]) for key, value in online.items()}
    return th.cat([online, demo], dim=0)
