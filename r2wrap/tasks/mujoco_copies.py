"""Copies of the MuJoCo envs inside the Meta-World and Fetch tasks that hold their whole simulation.

``copy.deepcopy``, ``pickle`` and the ``cloudpickle`` of ``SubprocVecEnv`` go through an object's
``__getstate__``/``__setstate__``, and both simulators define their own, which lose the simulation:

- Meta-World 3.1.1's Sawyer env keeps only ``qpos`` and ``qvel`` and reloads the model from its XML
  file, so the copy loses the mocap target that drives the hand, the controls, the solver's warm
  start and the object placement a reset wrote into the model (``model.body("box").pos``): stepped
  with the same actions, a copy and its original part at once.
- Gymnasium-Robotics' Fetch envs are ``EzPickle``: the copy is a new env built from the constructor's
  arguments, never reset (no goal: its first step fails).

:func:`plain_state` and :func:`from_plain_state` copy such an env as a plain object instead: every
attribute (``MjModel`` and ``MjData`` copy and pickle whole), modules by name, and the renderer without
its viewers (an OpenGL context does not copy; the copy opens its own when it renders).
:class:`HoldsSimulation` gives an r2wrap env that holds such an env in one attribute its copying,
rendering and closing.
"""

from __future__ import annotations

import copy
import importlib
import types
from typing import Any, ClassVar

__all__ = ["HoldsSimulation", "from_plain_state", "plain_state"]


class _Module:
    """A module, by name (a module does not pickle)."""

    def __init__(self, name: str) -> None:
        self.name = name


def plain_state(env: Any) -> tuple[type[Any], dict[str, Any]]:
    """The class and the attributes of ``env``, to copy it as a plain object (bypassing its ``__getstate__``).

    Example:
        >>> import math
        >>> class Sim:
        ...     def __getstate__(self):
        ...         return {}  # a simulator that forgets its state when copied
        >>> sim = Sim(); sim.time, sim.lib = 2.5, math
        >>> twin = from_plain_state(copy.deepcopy(plain_state(sim)))
        >>> twin.time, twin.lib is math, twin is sim
        (2.5, True, False)
    """
    attrs: dict[str, Any] = {}
    for name, value in vars(env).items():
        if isinstance(value, types.ModuleType):
            attrs[name] = _Module(value.__name__)
        elif name == "mujoco_renderer" and hasattr(value, "_viewers"):
            renderer = copy.copy(value)  # the same model and data, which the copy then maps to their copies
            renderer._viewers, renderer.viewer = {}, None
            attrs[name] = renderer
        else:
            attrs[name] = value
    return type(env), attrs


def from_plain_state(state: tuple[type[Any], dict[str, Any]]) -> Any:
    """The object :func:`plain_state` described (its class's ``__init__`` and ``__setstate__`` are not called)."""
    cls, attrs = state
    env = object.__new__(cls)  # as pickle does: no __init__ (the attributes follow)
    env.__dict__.update(
        {name: importlib.import_module(v.name) if isinstance(v, _Module) else v for name, v in attrs.items()}
    )
    return env


class HoldsSimulation:
    """An env that holds a simulator's env in its attribute ``simulation_attr``: copied whole, rendered, closed.

    Note:
        A mixin before ``gymnasium.Env`` in the bases. ``__getstate__`` copies the held env with
        :func:`plain_state` (its own ``__getstate__`` loses the simulation: the module's note), so
        ``copy.deepcopy``, ``pickle`` and ``SubprocVecEnv`` give a copy whose simulation is the original's.
    """

    simulation_attr: ClassVar[str]

    def render(self) -> Any:
        """Render with the held env's renderer (``render_mode`` set at construction)."""
        return getattr(self, self.simulation_attr).render()

    def close(self) -> None:
        """Close the held env (and its renderer)."""
        getattr(self, self.simulation_attr).close()

    def __getstate__(self) -> dict[str, Any]:
        """This env's attributes, the held env's whole (:func:`plain_state`)."""
        return {**self.__dict__, self.simulation_attr: plain_state(getattr(self, self.simulation_attr))}

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`__getstate__` gave: the copy's simulation is the original's."""
        self.__dict__.update({**state, self.simulation_attr: from_plain_state(state[self.simulation_attr])})
