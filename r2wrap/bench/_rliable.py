"""Import rliable, working around arch 7.2 under pandas 3 (see the note of :func:`load`)."""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types
import warnings
from typing import Any

from r2wrap.errors import DependencyNotInstalled

__all__ = ["load"]


def load() -> tuple[Any, Any, Any]:
    """``rliable.library``, ``rliable.metrics`` and ``rliable.plot_utils``.

    Note:
        rliable 1.2.0 imports ``arch.bootstrap``; ``arch/__init__.py`` (7.2) imports
        ``arch.univariate``, whose ``deprecate_kwarg`` decorator fails under pandas 3 with
        "missing 1 required positional argument: 'new_arg_name'" (pandas changed its signature; the
        same break in statsmodels is statsmodels/statsmodels#9614), and arch 8 drops the
        ``random_state`` argument rliable passes. When the plain import fails that way, ``arch`` is
        registered as a bare package so that only ``arch.bootstrap`` (which rliable uses) is
        imported: the bootstrap code is arch's own, unchanged. The clean fix is pandas < 3.

    Raises:
        DependencyNotInstalled: rliable or arch is not installed.
    """
    try:
        return _import()
    except TypeError as exc:
        if "new_arg_name" not in str(exc):
            raise
    except ImportError as exc:
        raise DependencyNotInstalled('rliable is not installed; run `pip install "r2wrap[bench]"`') from exc
    for name in [m for m in sys.modules if m == "arch" or m.startswith(("arch.", "rliable"))]:
        del sys.modules[name]
    spec = importlib.util.find_spec("arch")
    if spec is None or spec.submodule_search_locations is None:
        raise DependencyNotInstalled('arch is not installed; run `pip install "r2wrap[bench]"`')
    bare = types.ModuleType("arch")
    bare.__path__ = list(spec.submodule_search_locations)
    bare.__spec__ = spec
    sys.modules["arch"] = bare
    return _import()


def _import() -> tuple[Any, Any, Any]:
    # arch 7 warns on every bootstrap that rliable's `random_state=` is deprecated: not ours to fix
    warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
    library = importlib.import_module("rliable.library")
    metrics = importlib.import_module("rliable.metrics")
    plot_utils = importlib.import_module("rliable.plot_utils")
    return library, metrics, plot_utils
