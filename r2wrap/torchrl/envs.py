"""TorchRL envs in R² form: Gymnasium envs wrapped so that every step's tensordict carries the success flag."""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import Categorical, Composite
from torchrl.envs import EnvBase, GymWrapper, ParallelEnv, SerialEnv, StepCounter, TransformedEnv
from torchrl.envs.gym_like import BaseInfoDictReader

from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError, MissingSuccessSignalError
from r2wrap.success import SUCCESS_KEYS, read_success

__all__ = ["SuccessReader", "make_batched_env", "make_env", "wrap_env"]


class SuccessReader(BaseInfoDictReader):
    """A TorchRL info reader: writes each step's success flag as a bool ``[1]`` entry ``is_success``.

    Note:
        TorchRL's ``default_info_dict_reader`` fails on a Python ``bool`` in the info; this one
        reads the first of ``info_keys`` present. A reset's info need not hold it (it reads False);
        a step's must, else :class:`~r2wrap.errors.MissingSuccessSignalError` names the keys it holds.
        The collector then writes ``("next", "is_success")``, which
        :class:`~r2wrap.torchrl.R2ReplayBuffer` reads.

    Args:
        info_keys: info keys to read, in order (default :data:`r2wrap.success.SUCCESS_KEYS`).
        out_key: the tensordict key written.
    """

    def __init__(self, info_keys: Sequence[str] = SUCCESS_KEYS, out_key: str = "is_success") -> None:
        if isinstance(info_keys, str) or not info_keys or not all(isinstance(k, str) for k in info_keys):
            raise InvalidParameterError(f"`info_keys` should be a non-empty sequence of str. Received {info_keys!r}")
        self.info_keys, self.out_key = tuple(info_keys), out_key
        self._spec = Composite({out_key: Categorical(2, shape=(1,), dtype=torch.bool)}, shape=())

    def __call__(self, info_dict: Mapping[str, Any], tensordict: TensorDictBase) -> TensorDictBase:
        """Write the flag of ``info_dict`` into ``tensordict``."""
        success = read_success(info_dict, self.info_keys)
        if success is not None:
            tensordict.set(self.out_key, torch.tensor([success]))
            return tensordict
        if "reward" in tensordict.keys():  # a step, not a reset
            raise MissingSuccessSignalError(
                f"the env's step info has keys {sorted(info_dict)}, none of {list(self.info_keys)}. "
                "Wrap the env in r2wrap.RewardRelabelWrapper (with `success_key=` or `success_fn=`) "
                "or pass `info_keys=`"
            )
        tensordict.set(self.out_key, torch.tensor([False]))
        return tensordict

    @property
    def info_spec(self) -> Composite:
        """The spec of the entry written."""
        return self._spec


def wrap_env(
    env: Any, *, info_keys: Sequence[str] = SUCCESS_KEYS, device: Any = None, step_counter: bool = True
) -> EnvBase:
    """A Gymnasium env as a TorchRL env whose tensordicts carry ``is_success`` (and ``step_count``).

    Note:
        ``GymWrapper(env)`` with a :class:`SuccessReader`, inside a ``TransformedEnv`` with a
        ``StepCounter``: the step count lets :class:`~r2wrap.torchrl.R2ReplayBuffer` tell a fresh
        episode from a continuing one. Append transforms of your own with ``env.append_transform``;
        transforms that do not delete keys keep ``is_success``.

    Example:
        >>> from r2wrap import RewardRelabelWrapper
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = wrap_env(RewardRelabelWrapper(TaggedEnv(success_at=3), terminate_on_success=True, gamma=0.95))
        >>> td = env.rollout(5)
        >>> td["next", "is_success"].reshape(-1).tolist(), td["next", "reward"].reshape(-1).tolist()
        ([False, False, True], [0.0, 0.0, 100.0])

    Args:
        env: a ``gymnasium.Env`` whose step infos hold a success flag (``r2wrap.make_env`` envs do).
        info_keys: info keys read for success.
        device: the TorchRL device.
        step_counter: add a ``StepCounter``.
    """
    wrapped = GymWrapper(env, device=device)
    wrapped.set_info_dict_reader(SuccessReader(info_keys))
    return TransformedEnv(wrapped, StepCounter()) if step_counter else TransformedEnv(wrapped)


def make_env(task: str, seed: int | None = None, *, device: Any = None, **options: Any) -> EnvBase:
    """``r2wrap.make_env(task, seed, **options)`` (R² form: R on success, ends on success) as a TorchRL env.

    Example:
        >>> env = make_env("metaworld/reach-v3", seed=0)
        >>> sorted(env.observation_spec.keys()), env.action_spec.shape
        (['is_success', 'observation', 'step_count'], torch.Size([4]))
    """
    from r2wrap.tasks import make_env as _make_env

    return wrap_env(_make_env(task, seed=seed, **options), device=device)


def make_batched_env(
    task: str, n_envs: int, seed: int = 0, *, parallel: bool = False, device: Any = None, **options: Any
) -> EnvBase:
    """``n_envs`` copies of :func:`make_env` (seeds ``seed``, ``seed + 1``, ...) as one batched TorchRL env.

    Note:
        ``parallel=False`` builds a ``SerialEnv`` (one process: right for small CPU machines);
        ``parallel=True`` a ``ParallelEnv`` (one process per env, started with ``spawn``: run it
        under ``if __name__ == "__main__":``). A collector over it yields ``[n_envs, T]`` batches.

    Raises:
        InvalidParameterError: ``n_envs`` < 1.
    """
    check_int("n_envs", n_envs)
    makers = [functools.partial(make_env, task, seed + i, device=device, **options) for i in range(n_envs)]
    cls = ParallelEnv if parallel else SerialEnv
    return cls(n_envs, makers)
