"""The old import paths of the tasks' names, handed on with a ``DeprecationWarning`` for one release."""

from __future__ import annotations

import warnings
from collections.abc import Collection
from types import ModuleType
from typing import Any

__all__ = ["check_moved", "moved"]


def check_moved(old: str, name: str, names: Collection[str]) -> None:
    """Raise the ``AttributeError`` of a missing attribute unless ``name`` is one of the moved ``names``.

    A module's ``__getattr__`` calls it first, before it imports the new place: an import system
    that probes the old module for a submodule's name then gets its answer at once.
    """
    if name not in names:
        raise AttributeError(f"module {old!r} has no attribute {name!r}")


def moved(old: str, name: str, new: ModuleType) -> Any:
    """The attribute ``name`` of the module ``old``, which now lives in the module ``new``, with a warning.

    A module's ``__getattr__`` (PEP 562) calls it, so the warning points at the line that used the
    old path, and names the new one.

    Example:
        >>> import math, warnings
        >>> with warnings.catch_warnings(record=True) as caught:
        ...     warnings.simplefilter("always")
        ...     value = moved("old.place", "pi", math)
        >>> value == math.pi, str(caught[0].message)
        (True, 'old.place.pi is deprecated; use math.pi')
    """
    warnings.warn(f"{old}.{name} is deprecated; use {new.__name__}.{name}", DeprecationWarning, stacklevel=3)
    return getattr(new, name)
