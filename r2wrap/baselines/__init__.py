"""The paper's comparison learners as small subclasses of SB3's SAC, by name.

``METHODS``, :func:`defaults` and :func:`build` need no torch until a model is built; the learner
classes load on first access (``from r2wrap.baselines import SACBC``).
"""

from __future__ import annotations

import importlib
from typing import Any

from r2wrap.baselines.registry import METHODS, build, defaults, method_keys

__all__ = [
    "METHODS",
    "SACBC",
    "SACSAIL",
    "STIR2",
    "BCOnly",
    "SACDemo",
    "SACfD",
    "build",
    "defaults",
    "method_keys",
]

_LAZY = {
    "SACDemo": "r2wrap.baselines.demo",
    "SACfD": "r2wrap.baselines.fd",
    "SACBC": "r2wrap.baselines.bc",
    "SACSAIL": "r2wrap.baselines.sail",
    "STIR2": "r2wrap.baselines.stir2",
    "BCOnly": "r2wrap.baselines.bconly",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'r2wrap.baselines' has no attribute {name!r}")
