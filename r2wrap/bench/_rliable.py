"""Import rliable (the ``bench`` extra), with an install hint when it is missing."""

from __future__ import annotations

import importlib
import warnings
from typing import Any

from r2wrap.errors import DependencyNotInstalled

__all__ = ["load"]


def load() -> tuple[Any, Any, Any]:
    """``rliable.library``, ``rliable.metrics`` and ``rliable.plot_utils``.

    Note:
        The ``bench`` extra pins what rliable 1.2.0 imports cleanly with: ``arch<8`` (arch 8 drops
        the ``random_state`` argument rliable passes) and ``pandas<3`` (arch 7.2's ``arch.univariate``
        fails to import under pandas 3, as statsmodels/statsmodels#9614 does).

    Raises:
        DependencyNotInstalled: rliable or arch is not installed.
    """
    # arch 7 warns on every bootstrap that rliable's `random_state=` is deprecated: not ours to fix
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    try:
        library = importlib.import_module("rliable.library")
        metrics = importlib.import_module("rliable.metrics")
        plot_utils = importlib.import_module("rliable.plot_utils")
    except ImportError as exc:
        raise DependencyNotInstalled('rliable is not installed; run `pip install "r2wrap[bench]"`') from exc
    return library, metrics, plot_utils
