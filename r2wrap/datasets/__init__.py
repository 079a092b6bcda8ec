"""Minari datasets of scripted experts, and their conversion to R²-labelled transitions.

Building needs ``pip install "r2wrap[minari,metaworld]"`` (no jax: episodes are written from whole
arrays with ``minari.create_dataset_from_buffers``). See :func:`load` for where datasets are found.
"""

from __future__ import annotations

from r2wrap.datasets.build import build_dataset
from r2wrap.datasets.convert import episode_success, to_transitions
from r2wrap.datasets.ids import SHIPPED, dataset_id, dataset_version, parse_dataset_id
from r2wrap.datasets.load import CorruptDatasetError, iter_episodes, load
from r2wrap.datasets.location import list_dataset_ids, search_roots
from r2wrap.datasets.spaces import check_spaces, fit_to_env
from r2wrap.datasets.verify import Check, verify

__all__ = [
    "SHIPPED",
    "Check",
    "CorruptDatasetError",
    "build_dataset",
    "check_spaces",
    "dataset_id",
    "dataset_version",
    "episode_success",
    "fit_to_env",
    "iter_episodes",
    "list_dataset_ids",
    "load",
    "parse_dataset_id",
    "search_roots",
    "to_transitions",
    "verify",
]
