"""What a checkpoint holds of an SB3 run, and how a freshly built run takes it back.

The model is rebuilt by :func:`r2wrap.baselines.build` exactly as in the first session (same
method, settings and seed), so the objects the builder wires together (buffer, callbacks,
schedules) keep their identity; the checkpoint then loads *state* into them:

- ``model.zip`` (``model.save``: weights, optimizers, entropy coefficient) — loaded with
  ``set_parameters`` and the saved torch variables;
- ``replay_buffer.pkl`` (``save_replay_buffer``: every array, R²'s ``steps_to_end``/``is_demo``
  included); the builder's schedule objects are put back into the unpickled buffer;
- ``state.pkl``: SB3's counters and last observation, every :class:`r2wrap.BonusSchedule`'s
  ``state_dict()`` by where it was found, callbacks' ``state_dict()``, the generators (Python,
  numpy, torch, the action space's, the env's as of its last reset) and the evaluation history.
"""

from __future__ import annotations

import pickle
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from r2wrap._deps import require
from r2wrap.schedule import BonusSchedule
from r2wrap.training.rng import ResetSnapshot, global_rng_state, set_global_rng_state

require("stable_baselines3")

from stable_baselines3.common.buffers import ReplayBuffer  # noqa: E402
from stable_baselines3.common.save_util import load_from_zip_file, recursive_setattr  # noqa: E402
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer  # noqa: E402

from r2wrap.sb3.boundaries import abandon_episodes  # noqa: E402

__all__ = ["find_schedules", "load_state", "save_state"]

#: SB3 attributes that ``model.save`` pickles but ``set_parameters`` does not restore.
SB3_ATTRS = (
    "num_timesteps",
    "_n_updates",
    "_episode_num",
    "_last_obs",
    "_last_original_obs",
    "_last_episode_starts",
    "ep_info_buffer",
    "ep_success_buffer",
    "_current_progress_remaining",
)


def _owners(model: Any, callbacks: Sequence[Any]) -> list[tuple[str, Any]]:
    owners = [("model", model), ("replay_buffer", getattr(model, "replay_buffer", None))]
    return owners + [(f"callback{i}", cb) for i, cb in enumerate(callbacks)]


def find_schedules(model: Any, callbacks: Sequence[Any]) -> dict[str, BonusSchedule]:
    """Every schedule held by the model, its buffer or a callback, by ``owner.attribute``.

    The same schedule may appear under several paths (``R2Callback`` puts its own on the model):
    all are saved, so whichever object a fresh build wires up gets the state back.
    """
    out: dict[str, BonusSchedule] = {}
    for prefix, owner in _owners(model, callbacks):
        if owner is None:
            continue
        for name, value in vars(owner).items():
            if isinstance(value, BonusSchedule):
                out[f"{prefix}.{name}"] = value
    return out


def _snapshot_wrapper(model: Any) -> ResetSnapshot | None:
    venv = model.get_env()
    envs = getattr(venv, "envs", None)
    if not envs or len(envs) != 1:
        return None
    layer: Any = envs[0]
    while layer is not None:
        if isinstance(layer, ResetSnapshot):
            return layer
        layer = getattr(layer, "env", None)
    return None


def save_state(folder: Path, model: Any, callbacks: Sequence[Any], extra: dict[str, Any]) -> None:
    """Write ``model.zip``, ``replay_buffer.pkl`` and ``state.pkl`` into ``folder``."""
    model.save(folder / "model.zip")
    if getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(folder / "replay_buffer.pkl")
    snap = _snapshot_wrapper(model)
    state = {
        "sb3": {k: getattr(model, k) for k in SB3_ATTRS if hasattr(model, k)},
        "action_space_rng": _space_rng(model.action_space),
        "global_rng": global_rng_state(),
        "env_reset": None if snap is None else snap.snapshot,
        "schedules": {path: s.state_dict() for path, s in find_schedules(model, callbacks).items()},
        "callbacks": {
            i: cb.state_dict() for i, cb in enumerate(callbacks) if callable(getattr(cb, "state_dict", None))
        },
        **extra,
    }
    with open(folder / "state.pkl", "wb") as f:
        pickle.dump(state, f, protocol=pickle.HIGHEST_PROTOCOL)


def _space_rng(space: Any) -> Any:
    gen = getattr(space, "_np_random", None)
    return None if gen is None else gen.bit_generator.state


def _load_buffer(model: Any, path: Path) -> None:
    fresh = model.replay_buffer
    model.load_replay_buffer(path)
    loaded = model.replay_buffer
    # keep the builder's schedule objects (shared with callbacks); their state is loaded below
    for name, value in list(vars(loaded).items()):
        if isinstance(value, BonusSchedule) and isinstance(getattr(fresh, name, None), BonusSchedule):
            setattr(loaded, name, getattr(fresh, name))


def _load_schedules(model: Any, callbacks: Sequence[Any], saved: dict[str, Any]) -> None:
    owners = dict(_owners(model, callbacks))
    for path, sd in saved.items():
        prefix, _, name = path.partition(".")
        owner = owners.get(prefix)
        if owner is None:
            continue
        current = getattr(owner, name, None)
        if isinstance(current, BonusSchedule):
            current.load_state_dict(sd)
        elif prefix == "model":  # R2Callback takes the model's schedule when it starts
            setattr(owner, name, BonusSchedule.from_state_dict(sd))


def load_state(folder: Path, model: Any, callbacks: Sequence[Any]) -> dict[str, Any]:
    """Load a checkpoint written by :func:`save_state` into a freshly built ``model``.

    Returns the ``state.pkl`` dict (with the caller's extra entries). The env is reset from the
    generator states it had before its last reset; if that does not reproduce the saved
    observation (an env with state beyond its generators), a warning says so and training goes
    on from the fresh reset.
    """
    with open(folder / "state.pkl", "rb") as f:
        state: dict[str, Any] = pickle.load(f)
    _, params, torch_vars = load_from_zip_file(folder / "model.zip", device=model.device, load_data=False)
    model.set_parameters(params, exact_match=True, device=model.device)
    for name, value in (torch_vars or {}).items():
        recursive_setattr(model, f"{name}.data", value.data)
    if (folder / "replay_buffer.pkl").is_file() and getattr(model, "replay_buffer", None) is not None:
        _load_buffer(model, folder / "replay_buffer.pkl")
    for k, v in state["sb3"].items():
        setattr(model, k, v)
    if state.get("action_space_rng") is not None:
        model.action_space.np_random.bit_generator.state = state["action_space_rng"]
    _load_schedules(model, callbacks, state["schedules"])
    for i, sd in state.get("callbacks", {}).items():
        if i < len(callbacks) and callable(getattr(callbacks[i], "load_state_dict", None)):
            callbacks[i].load_state_dict(sd)
    _reset_env(model, state)
    set_global_rng_state(state["global_rng"])
    return state


def _same_obs(obs: Any, saved: Any) -> bool:
    """Whether two VecEnv observations (arrays, or dicts of arrays for Dict spaces) agree."""
    if isinstance(obs, dict) and isinstance(saved, dict):
        return obs.keys() == saved.keys() and all(_same_obs(obs[k], saved[k]) for k in obs)
    if isinstance(saved, np.ndarray) and isinstance(obs, np.ndarray) and obs.shape == saved.shape:
        return bool(np.allclose(obs, saved))
    return False


def _reset_env(model: Any, state: dict[str, Any]) -> None:
    venv = model.get_env()
    if hasattr(venv, "_seeds"):  # a seed left for the next reset would override the restored generators
        venv._seeds = [None] * venv.num_envs
    snap = _snapshot_wrapper(model)
    if snap is not None and state.get("env_reset") is not None:
        snap.restore_before_reset(state["env_reset"])
    obs = venv.reset()
    saved = state["sb3"].get("_last_obs")
    boundary = bool(state.get("at_episode_boundary", True))
    same = _same_obs(obs, saved)
    if not same or not boundary:
        why = "the checkpoint was taken mid-episode" if not boundary else "the env has state beyond its generators"
        warnings.warn(
            f"the training env could not be put back exactly ({why}): training goes on from a fresh reset",
            stacklevel=3,
        )
        model._last_obs = obs
        model._last_episode_starts = np.ones((venv.num_envs,), dtype=bool)
        buf: Any = getattr(model, "replay_buffer", None)
        if isinstance(buf, ReplayBuffer) and not isinstance(buf, HerReplayBuffer):
            # the interrupted episode is abandoned (EpisodeEnd.ABANDONED): its last row becomes a cut,
            # so no R² bonus, return-to-go or n-step sum joins it to the next one, in every buffer
            abandon_episodes(buf)
