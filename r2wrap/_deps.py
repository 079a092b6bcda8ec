"""Lazy loading of optional dependencies with an install hint."""

from __future__ import annotations

import importlib
from types import ModuleType

from r2wrap.errors import DependencyNotInstalled

_EXTRA_OF = {
    "torch": "sb3",
    "stable_baselines3": "sb3",
    "tqdm": "sb3",
    "matplotlib": "sb3",
    "yaml": "sb3",
    "tensorboard": "sb3",
    "statsmodels": "sb3",
    "minari": "minari",
    "h5py": "minari",
    "metaworld": "metaworld",
    "torchrl": "torchrl",
    "tensordict": "torchrl",
    "pybullet": "pybullet",
    "pybullet_data": "pybullet",
    "gymnasium_robotics": "robotics",
    "ray": "ray",
    "rliable": "bench",
}


def require(module: str) -> ModuleType:
    """Import ``module`` or raise :class:`DependencyNotInstalled` naming the extra that provides it.

    Example:
        >>> require("numpy").__name__
        'numpy'
        >>> require("not_a_module_r2wrap")
        Traceback (most recent call last):
        ...
        r2wrap.errors.DependencyNotInstalled: not_a_module_r2wrap is not installed; run `pip install "r2wrap[all]"`
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        extra = _EXTRA_OF.get(module.split(".")[0], "all")
        hint = f'run `pip install "r2wrap[{extra}]"`'
        if extra in ("sb3", "torchrl"):  # a plain torch requirement would pull a CUDA build
            hint = f'run `pip install torch==2.13.0` first, then `pip install "r2wrap[{extra}]"`'
        raise DependencyNotInstalled(f"{module} is not installed; {hint}") from exc
