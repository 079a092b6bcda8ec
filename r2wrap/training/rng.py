"""Random-number-generator states of a run: the global ones and those inside an env."""

from __future__ import annotations

import random
import sys
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "ResetSnapshot",
    "env_rng_state",
    "global_rng_state",
    "preserved_global_rng",
    "set_env_rng_state",
    "set_global_rng_state",
]


def global_rng_state() -> dict[str, Any]:
    """The states of Python's ``random``, numpy's global generator and (if imported) torch's CPU one."""
    state: dict[str, Any] = {"python": random.getstate(), "numpy": np.random.get_state()}
    torch = sys.modules.get("torch")
    if torch is not None:
        state["torch"] = torch.get_rng_state()
    return state


def set_global_rng_state(state: Mapping[str, Any]) -> None:
    """Restore what :func:`global_rng_state` returned."""
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch = sys.modules.get("torch")
    if torch is not None and "torch" in state:
        torch.set_rng_state(state["torch"])


@contextmanager
def preserved_global_rng() -> Iterator[None]:
    """Run a block (an evaluation) without it moving any global generator.

    Example:
        >>> np.random.seed(0)
        >>> with preserved_global_rng():
        ...     _ = np.random.random(5)
        >>> float(np.random.random()) == float(np.random.RandomState(0).random())
        True
    """
    state = global_rng_state()
    try:
        yield
    finally:
        set_global_rng_state(state)


def _generators(env: Any, max_depth: int = 16) -> dict[str, Any]:
    """Every numpy ``Generator``/``RandomState`` and ``random.Random`` held by an env, its wrappers,
    the envs it holds (Meta-World's ``sawyer``) and their spaces, by attribute path (each object once).
    """
    found: dict[str, Any] = {}
    seen: set[int] = set()

    def visit(obj: Any, path: str, depth: int) -> None:
        if id(obj) in seen or depth > max_depth:
            return
        seen.add(id(obj))
        if isinstance(obj, np.random.Generator | np.random.RandomState | random.Random):
            found[path] = obj
            return
        if not isinstance(obj, gym.Env | gym.spaces.Space):
            return
        for name, value in sorted(vars(obj).items()):
            if isinstance(
                value, gym.Env | gym.spaces.Space | np.random.Generator | np.random.RandomState | random.Random
            ):
                visit(value, f"{path}.{name}", depth + 1)

    visit(env, "env", 0)
    return found


def env_rng_state(env: gym.Env[Any, Any]) -> dict[str, Any]:
    """The states of the generators inside ``env`` (see :func:`set_env_rng_state`).

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = TaggedEnv(); _ = env.reset(seed=1); _ = env.action_space.seed(2)
        >>> state = env_rng_state(env); a = env.action_space.sample()
        >>> set_env_rng_state(env, state), bool((env.action_space.sample() == a).all())
        ([], True)
    """
    out: dict[str, Any] = {}
    for path, gen in _generators(env).items():
        if isinstance(gen, np.random.Generator):
            out[path] = ("generator", gen.bit_generator.state)
        elif isinstance(gen, np.random.RandomState):
            out[path] = ("randomstate", gen.get_state())
        else:
            out[path] = ("random", gen.getstate())
    return out


def set_env_rng_state(env: gym.Env[Any, Any], state: Mapping[str, Any]) -> list[str]:
    """Restore generator states by path; returns the paths that were not found in ``env``."""
    gens = _generators(env)
    missing = []
    for path, (kind, value) in state.items():
        gen = gens.get(path)
        if gen is None and kind == "generator":
            gen = _create_generator(env, path, value)
        if gen is None:
            missing.append(path)
        elif kind == "generator" and isinstance(gen, np.random.Generator):
            gen.bit_generator.state = value
        elif kind == "randomstate" and isinstance(gen, np.random.RandomState):
            gen.set_state(value)
        elif kind == "random" and isinstance(gen, random.Random):
            gen.setstate(value)
        else:
            missing.append(path)
    return missing


def _create_generator(env: Any, path: str, state: Mapping[str, Any]) -> np.random.Generator | None:
    """Make the generator at ``path`` when the env has not made it yet (gymnasium's ``_np_random``
    is None until the first reset)."""
    owner: Any = env
    *parents, name = path.split(".")[1:]
    for part in parents:
        owner = getattr(owner, part, None)
    if owner is None or not hasattr(owner, name) or getattr(owner, name) is not None:
        return None
    bit_generator = getattr(np.random, str(state.get("bit_generator", "")), None)
    if bit_generator is None:
        return None
    gen = np.random.Generator(bit_generator())
    setattr(owner, name, gen)
    return gen


class ResetSnapshot(gym.Wrapper[Any, Any, Any, Any]):
    """Remember the generator states just before each reset, so a resumed run can redo that reset.

    Note:
        A checkpoint is taken right after an episode ended, when the env has already been reset
        (SB3 resets it inside ``step``). Meta-World's simulator state cannot be pickled faithfully,
        but what a reset produces is a function of the generators, so the checkpoint keeps their
        states from before the reset (and the global ones), and :meth:`restore_before_reset` makes
        the next ``reset()`` start from them again.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = ResetSnapshot(TaggedEnv()); _ = env.reset(seed=3)
        >>> sorted(env.snapshot)
        ['env', 'global']
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.snapshot: dict[str, Any] | None = None
        self._pending: dict[str, Any] | None = None
        self.missing: list[str] = []

    def restore_before_reset(self, snapshot: Mapping[str, Any]) -> None:
        """Make the next ``reset()`` start from ``snapshot`` (a former :attr:`snapshot`)."""
        self._pending = dict(snapshot)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if self._pending is not None:
            layer: Any = self.env
            while layer is not None:  # a seed waiting for the first reset would undo the restore
                if callable(getattr(layer, "forget_seed", None)):  # the task envs: make_env(seed=) waits there
                    layer.forget_seed()
                layer = getattr(layer, "env", None)
            self.missing = set_env_rng_state(self.env, self._pending["env"])
            set_global_rng_state(self._pending["global"])
            self.snapshot, self._pending = self._pending, None
        else:
            self.snapshot = {"env": env_rng_state(self.env), "global": global_rng_state()}
        return self.env.reset(seed=seed, options=options)
