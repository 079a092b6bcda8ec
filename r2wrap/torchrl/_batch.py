"""Reading a TorchRL batch (collector output, hand-built tensordicts) into flat per-step numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from tensordict import TensorDictBase, unravel_key

from r2wrap.episodes import EpisodeEnd, episode_end
from r2wrap.errors import InvalidParameterError, MissingSuccessSignalError
from r2wrap.success import SUCCESS_KEYS as INFO_SUCCESS_KEYS

__all__ = ["SUCCESS_KEYS", "TRAJ_KEY", "Steps", "read_steps", "validate_key"]

#: Success keys looked for, in order, when no ``success_key`` is given: r2wrap's info keys
#: (:data:`r2wrap.success.SUCCESS_KEYS`) under ``"next"``.
SUCCESS_KEYS: tuple[tuple[str, str], ...] = tuple(("next", key) for key in INFO_SUCCESS_KEYS)
#: The key TorchRL's collectors write trajectory ids under.
TRAJ_KEY = ("collector", "traj_ids")
REWARD_KEY = ("next", "reward")
DONE_KEY, TERMINATED_KEY, TRUNCATED_KEY = ("next", "done"), ("next", "terminated"), ("next", "truncated")


def validate_key(name: str, key: object) -> Any:
    """A TorchRL nested key (a str or a tuple of str), or :class:`InvalidParameterError`."""
    try:
        return unravel_key(key)  # type: ignore[arg-type]
    except Exception:
        raise InvalidParameterError(
            f"`{name}` should be a key of the tensordict: a str or a tuple of str such as ('next', 'is_success'). "
            f"Received {key!r}"
        ) from None


def _present(td: TensorDictBase) -> list[Any]:
    return sorted((k for k in td.keys(True, True)), key=str)


@dataclass(frozen=True)
class Steps:
    """One batch as flat arrays in storage order (row-major over the batch dims).

    Attributes:
        reward: (N,) the rewards as the env gave them.
        terminated: (N,) the step terminated its episode.
        truncated: (N,) the step cut its episode without terminating it (a time limit, or a done
            that is not a termination).
        flag: (N,) the success key's value on the step.
        stream: (N,) the trajectory each step continues: a collector's trajectory id, else the env index.
        by_traj: whether ``stream`` holds trajectory ids (else env indices).
        time: (N,) the step's time index within the batch, to order episodes that end in one batch.
        fresh: (N,) the step starts a new episode (``step_count == 0`` from TorchRL's ``StepCounter``,
            or ``is_init`` from its ``InitTracker``), when the batch says so.
    """

    reward: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    flag: NDArray[np.bool_]
    stream: NDArray[np.int64]
    by_traj: bool
    time: NDArray[np.int64]
    fresh: NDArray[np.bool_] | None

    @property
    def done(self) -> NDArray[np.bool_]:
        """(N,) the step ended its episode."""
        return self.terminated | self.truncated

    def end(self, p: int) -> EpisodeEnd | None:
        """How step ``p`` ends its episode (:func:`r2wrap.episodes.episode_end`), None if it goes on."""
        return episode_end(bool(self.terminated[p]), bool(self.truncated[p]), bool(self.flag[p]))


def _flat(td: TensorDictBase, key: Any, dtype: Any) -> NDArray[Any]:
    value = td.get(key)
    shape = tuple(value.shape)
    batch = tuple(td.batch_size)
    if shape != batch and shape != (*batch, 1):
        raise InvalidParameterError(
            f"{key!r} should have the batch shape {list(batch)} (or {[*batch, 1]}). Received {list(shape)}"
        )
    return np.asarray(value.detach().cpu().reshape(-1).numpy(), dtype=dtype)


def _success_key(td: TensorDictBase, success_key: Any | None) -> Any:
    keys = set(td.keys(True, True))
    candidates = (success_key,) if success_key is not None else SUCCESS_KEYS
    for key in candidates:
        if key in keys:
            return key
    raise MissingSuccessSignalError(
        f"the batch has no success key: looked for {list(candidates)}; it holds {_present(td)}. "
        "Read the env's info into the tensordict (r2wrap.torchrl.wrap_env / make_env do) or pass `success_key=`"
    )


def _dones(td: TensorDictBase) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """(terminated, truncated) per step; without a terminated key, a done that is not a truncation terminates."""
    keys = set(td.keys(True, True))
    if not keys & {DONE_KEY, TERMINATED_KEY, TRUNCATED_KEY}:
        raise InvalidParameterError(
            f"the batch should hold {DONE_KEY!r} (or {TERMINATED_KEY!r} and {TRUNCATED_KEY!r}); it holds {_present(td)}"
        )
    n = int(np.prod(tuple(td.batch_size), dtype=np.int64))
    trunc = _flat(td, TRUNCATED_KEY, bool) if TRUNCATED_KEY in keys else np.zeros(n, bool)
    done = (_flat(td, DONE_KEY, bool) if DONE_KEY in keys else np.zeros(n, bool)) | trunc
    term = _flat(td, TERMINATED_KEY, bool) if TERMINATED_KEY in keys else done & ~trunc
    return term, (done | trunc) & ~term


def read_steps(td: TensorDictBase, success_key: Any | None = None) -> Steps:
    """Read the per-step R² signals of a batch: ``[T]``, ``[n_envs, T]`` or any shape with trajectory ids.

    Note:
        A ``[n_envs, T]`` batch is read as env ``i`` in row ``i``, time along the last dim; a 1-d
        batch without trajectory ids as one env's consecutive steps. With ``("collector",
        "traj_ids")`` the ids say which steps belong together, whatever the layout; steps of one
        trajectory must come in time order along the flattened batch (as collectors write them).
        A step whose ``step_count`` is 0 or whose ``is_init`` is set starts a new episode: the env
        says it was reset, so a running episode before it was abandoned. Trajectory ids alone cannot
        say it (a new collector numbers its trajectories from 0 again).
        Success is the flag of the success key on a step that terminates the episode (termination
        wins when a step is both terminated and truncated, as :func:`r2wrap.episodes.episode_end`
        says); a step that is only truncated is never a success, whatever the flag says.

    Raises:
        InvalidParameterError: a missing reward or done key, shapes that do not match the batch,
            a non-finite reward, a batch with more than 2 dims and no trajectory ids.
        MissingSuccessSignalError: no success key (the message lists the keys the batch holds).
    """
    if td.batch_dims == 0:
        td = td.unsqueeze(0)
    keys = set(td.keys(True, True))
    if REWARD_KEY not in keys:
        raise InvalidParameterError(f"the batch should hold {REWARD_KEY!r}; it holds {_present(td)}")
    reward = _flat(td, REWARD_KEY, np.float64)
    bad = np.flatnonzero(~np.isfinite(reward))
    if bad.size:
        raise InvalidParameterError(
            f"{REWARD_KEY!r} should be finite; flat index {int(bad[0])} holds {reward[bad[0]]} "
            f"({bad.size} non-finite in all); nothing was written"
        )
    term, trunc = _dones(td)
    flag = _flat(td, _success_key(td, success_key), bool)
    shape = tuple(td.batch_size)
    n = reward.size
    time = np.broadcast_to(np.arange(shape[-1], dtype=np.int64), shape).reshape(-1)
    by_traj = TRAJ_KEY in keys
    if by_traj:
        stream = _flat(td, TRAJ_KEY, np.int64)
    elif len(shape) <= 2:
        stream = np.repeat(np.arange(n // shape[-1], dtype=np.int64), shape[-1])
    else:
        raise InvalidParameterError(
            f"a batch with {len(shape)} dims ({list(shape)}) needs {TRAJ_KEY!r} to tell its trajectories apart; "
            "pass [T] or [n_envs, T], or collector output"
        )
    # A reset the env itself reports: StepCounter's step_count back to 0, InitTracker's is_init.
    marks = [_flat(td, "step_count", np.int64) == 0] if "step_count" in keys else []
    if "is_init" in keys:
        marks.append(_flat(td, "is_init", bool))
    fresh = np.logical_or.reduce(marks) if marks else None
    return Steps(reward, term, trunc, flag, stream, by_traj, time, fresh)


def as_tensor_like(values: NDArray[Any], like: torch.Tensor) -> torch.Tensor:
    """``values`` (flat) as a tensor of ``like``'s shape, dtype and device."""
    return torch.as_tensor(values).reshape(like.shape).to(dtype=like.dtype, device=like.device)
