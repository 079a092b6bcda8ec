"""Writing whole demonstration episodes into a TorchRL replay buffer, labelled the R² way."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import TensorDictReplayBuffer

from r2wrap.bound import check_bonus, max_bonus, validate_gamma, validate_horizon, validate_success_reward
from r2wrap.episodes import EpisodeEnd, episode_ends, last_step_flags
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.relabel import Mode, bonus_mask, validate_mode
from r2wrap.torchrl._batch import validate_key
from r2wrap.torchrl.buffer import DEMO_KEY, STEPS_KEY, R2ReplayBuffer
from r2wrap.transitions import Transitions

__all__ = ["add_demonstrations", "as_transitions", "demo_tensordict"]

DEFAULT_SUCCESS_REWARD = 100.0


def as_transitions(demos: Any, horizon: int, gamma: float | None) -> Transitions:
    """A :class:`~r2wrap.transitions.Transitions` from a Minari dataset, its episodes, or Transitions.

    Args:
        demos: the demonstrations (Transitions are returned as they are).
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        gamma: the learner's discount (the bound of eq. (1)), or None.
    """
    if isinstance(demos, Transitions):
        return demos
    from r2wrap.datasets import to_transitions

    return to_transitions(demos, horizon=horizon, bonus=0.0, gamma=gamma)


def _ends(t: Transitions) -> list[EpisodeEnd]:
    # The one reading of a recorded episode's end, shared with the SB3 loader and to_transitions.
    return episode_ends(t.lengths, t.terminations, t.truncations, t.success)


def _steps_to_success(t: Transitions, ends: list[EpisodeEnd], horizon: int, relabel: bool) -> np.ndarray:
    """Per transition: the distance to its episode's success step on its final L+1 steps, else -1."""
    steps = np.asarray(t.steps_to_end, dtype=np.int64)
    if not relabel:
        return np.full(steps.shape, -1, dtype=np.int64)
    lengths = t.lengths
    success = np.array([end.success for end in ends], dtype=bool)  # a time-limit cut never is one
    mask = bonus_mask(lengths, success, horizon)
    final = (steps == 0) & np.repeat(success, lengths)
    return np.where(mask | final, steps, -1)


def demo_tensordict(
    demos: Transitions,
    *,
    horizon: int,
    relabel: bool = True,
    observation_key: Any = "observation",
    action_key: Any = "action",
    dtypes: tuple[torch.dtype, torch.dtype] = (torch.float32, torch.float32),
) -> TensorDictBase:
    """Demonstration transitions as a TorchRL tensordict with the R² marks, rewards raw.

    Note:
        Keys as a collector writes them (TorchRL's TED layout): ``observation``, ``action``,
        ``("next", "observation" | "reward" | "done" | "terminated" | "truncated" | "is_success")``
        (the flags ``[N, 1]``), plus ``("r2", "steps_to_end")`` (the distance to the success step on
        a successful episode's final L+1 transitions, else -1) and ``("r2", "is_demo")``. How each
        episode ended is :func:`r2wrap.episodes.episode_ends` of its last step, as for every dataset
        reader: a time-limit cut is never a success, and a last step with neither flag is written
        as ``truncated`` (a cut to bootstrap through). Actions stay in env units, as a TorchRL
        collector stores them (an actor with ``TanhNormal(low=, high=)`` from the action spec
        outputs env units too).

    Example:
        >>> ends = np.array([2, 1, 0])
        >>> t = Transitions(np.zeros((3, 2)), np.zeros((3, 1)), np.array([0, 0, 100.0]), np.zeros((3, 2)),
        ...                 ends == 0, np.zeros(3, bool), ends, np.ones(3, bool), np.ones(3, bool))
        >>> td = demo_tensordict(t, horizon=1)
        >>> td["r2", "steps_to_end"].reshape(-1).tolist(), td["next", "reward"].reshape(-1).tolist()
        ([-1, 1, 0], [0.0, 0.0, 100.0])

    Args:
        demos: the demonstration transitions.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        relabel: mark the final L+1 steps of each successful episode (else none is marked).
        observation_key, action_key: the tensordict keys written.
        dtypes: the dtypes of the observations and the actions.
    """
    n = len(demos)
    obs_dtype, act_dtype = dtypes
    raw = torch.as_tensor(np.asarray(demos.unlabelled_rewards, dtype=np.float32)).reshape(n, 1)
    ends = _ends(demos)
    terminal, cut = last_step_flags(demos.lengths, ends, demos.terminations, demos.truncations)
    term = torch.as_tensor(terminal).reshape(n, 1)
    trunc = torch.as_tensor(cut).reshape(n, 1)
    steps = torch.as_tensor(_steps_to_success(demos, ends, horizon, relabel)).reshape(n, 1)
    final = np.asarray(demos.steps_to_end) == 0
    won = np.repeat([end.success for end in ends], demos.lengths).astype(bool)
    success = torch.as_tensor(final & won).reshape(n, 1)
    false = torch.zeros(n, 1, dtype=torch.bool)
    td = TensorDict(
        {
            observation_key: torch.as_tensor(np.asarray(demos.observations)).to(obs_dtype),
            action_key: torch.as_tensor(np.asarray(demos.actions)).to(act_dtype),
            "done": false,
            "terminated": false.clone(),
            "truncated": false.clone(),
            "next": {
                observation_key: torch.as_tensor(np.asarray(demos.next_observations)).to(obs_dtype),
                "reward": raw,
                "done": term | trunc,
                "terminated": term,
                "truncated": trunc,
                "is_success": success,
            },
        },
        batch_size=[n],
    )
    td.set(STEPS_KEY, steps)
    td.set(DEMO_KEY, torch.ones(n, 1, dtype=torch.bool))
    return td


def _shapes_of(source: TensorDictBase, obs_key: Any, act_key: Any) -> tuple[Any, Any, Any, Any] | None:
    keys = set(source.keys(True, True))
    if obs_key not in keys or act_key not in keys:
        return None
    obs, act = source.get(obs_key), source.get(act_key)
    return tuple(obs.shape), tuple(act.shape), obs.dtype, act.dtype


def _env_shapes(env: Any, obs_key: Any) -> tuple[Any, Any, Any, Any]:
    nb = len(tuple(env.batch_size))
    try:
        obs_spec = env.observation_spec[obs_key]
    except KeyError:
        raise InvalidParameterError(
            f"`observation_key` {obs_key!r} is not in the env's observation_spec; it holds "
            f"{sorted(env.observation_spec.keys(True, True), key=str)}"
        ) from None
    act_spec = env.action_spec
    return tuple(obs_spec.shape[nb:]), tuple(act_spec.shape[nb:]), obs_spec.dtype, act_spec.dtype


def _reference(
    buffer: TensorDictReplayBuffer, env: Any, obs_key: Any, act_key: Any
) -> list[tuple[str, tuple[Any, Any, Any, Any]]]:
    refs: list[tuple[str, tuple[Any, Any, Any, Any]]] = []
    if env is not None:
        refs.append(("the env", _env_shapes(env, obs_key)))
    if isinstance(buffer, R2ReplayBuffer) and buffer.demos is not None:
        found = _shapes_of(buffer.demos[0], obs_key, act_key)
        if found is not None:
            refs.append(("the buffer's demonstrations", found))
    if len(buffer) > 0:
        found = _shapes_of(buffer.storage[0], obs_key, act_key)
        if found is not None:
            refs.append(("the buffer", found))
    return refs


def add_demonstrations(
    rb: TensorDictReplayBuffer,
    dataset: Any,
    *,
    horizon: int | None = None,
    gamma: float | None = None,
    bonus: float | None = None,
    success_reward: float | None = None,
    relabel: bool = True,
    mode: Mode = "add",
    env: Any = None,
    observation_key: Any = "observation",
    action_key: Any = "action",
    allow_above_bound: bool = False,
) -> int:
    """Write whole demonstration episodes into a TorchRL buffer, labelled the R² way; return how many.

    Note:
        Into an :class:`~r2wrap.torchrl.R2ReplayBuffer` the transitions go to its separate
        demonstration storage — never overwritten — with their distance to the success step, so
        their bonus is the buffer's schedule value at sample time, as for online episodes (pass no
        ``bonus``); each batch then mixes ``demo_fraction`` of demo rows. Into any other
        ``TensorDictReplayBuffer`` they are written once with b fixed (default: the largest eq. (1)
        allows for R, L and ``gamma``, R being ``success_reward``, else the dataset's metadata
        ``success_reward``, else 100) and age out with the ring storage like any row; an R² buffer's
        own R must agree with both. Each
        successful episode's final transition keeps R and its L non-final transitions before it get
        the bonus; failed and truncated episodes keep their rewards. The writes are vectorized (one
        tensordict for the whole dataset). Shapes are checked against ``env`` (when given) and
        against what the buffer already holds; observations and actions take their dtypes.

    Example:
        >>> ends = np.array([2, 1, 0])
        >>> t = Transitions(np.zeros((3, 2)), np.zeros((3, 1)), np.array([0, 0, 100.0]), np.zeros((3, 2)),
        ...                 ends == 0, np.zeros(3, bool), ends, np.ones(3, bool), np.ones(3, bool))
        >>> rb = R2ReplayBuffer(capacity=100, horizon=2, gamma=0.95, batch_size=4)
        >>> add_demonstrations(rb, t)
        3
        >>> rb.labelled_rewards(demos=True).round(decimals=2).tolist()  # b = max_bonus(100, 2, 0.95)
        [46.28, 46.28, 100.0]
        >>> rb.sample()["r2", "is_demo"].all().item()  # no online data yet: the batch is all demos
        True

    Args:
        rb: an :class:`~r2wrap.torchrl.R2ReplayBuffer` or any TorchRL ``TensorDictReplayBuffer``.
        dataset: a ``minari.MinariDataset`` (``r2wrap.datasets.load(...)``), its episodes, or a
            :class:`~r2wrap.transitions.Transitions` (``r2wrap.datasets.to_transitions``; its raw
            rewards are used, labels already in it are not added twice).
        horizon: L, the number of steps before a success that get the bonus (not the episode length);
            an R² buffer's own by default, 5 for another buffer.
        gamma: the learner's discount; required for a plain buffer (the bound), checked against an
            R² buffer's.
        bonus: b for a plain buffer (default: the bound of eq. (1)).
        success_reward: R for a plain buffer (default: the dataset's metadata ``success_reward``, else
            100); checked against an R² buffer's, as the dataset's is.
        relabel: False writes the rewards as they are, with no bonus (SAC-Demo).
        mode: "add" or "replace" (a plain buffer; an R² buffer uses its own).
        env: a TorchRL env whose observation and action specs the demos must match.
        observation_key, action_key: the keys the env and the buffer use.
        allow_above_bound: warn instead of raising when ``bonus`` is above eq. (1).

    Raises:
        SpaceMismatchError: observation or action shapes differ from the env's or the buffer's (both named).
        InvalidParameterError: a bad buffer, L, γ, b or mode, a γ, L or R (given or the dataset's) that
            differs from the R² buffer's,
            a ``bonus`` for an R² buffer, non-finite rewards, more demos than a plain buffer holds;
            nothing is written.
        BonusAboveBoundError: ``bonus`` above eq. (1).
    """
    if not isinstance(rb, TensorDictReplayBuffer):
        raise InvalidParameterError(
            "`rb` should be a TorchRL TensorDictReplayBuffer (r2wrap.torchrl.R2ReplayBuffer). "
            f"Received {type(rb).__name__}"
        )
    declared = _declared_success_reward(dataset)
    obs_key, act_key = validate_key("observation_key", observation_key), validate_key("action_key", action_key)
    is_r2 = isinstance(rb, R2ReplayBuffer)
    if is_r2:
        L = _same("horizon", horizon, rb.horizon)
        _same("gamma", gamma, rb.gamma)
        _same_reward(success_reward, declared, rb.success_reward)
        if bonus is not None:
            raise InvalidParameterError(
                f"`bonus` is the R2ReplayBuffer's schedule's; set it there, not here. Received bonus={bonus!r}"
            )
        g = rb.gamma
    else:
        if gamma is None:
            raise InvalidParameterError(
                "`gamma` is required for a plain buffer: the learner's discount fixes the bound. Received None"
            )
        L, g = validate_horizon(5 if horizon is None else horizon), validate_gamma(gamma)
    m = validate_mode(mode)
    t = as_transitions(dataset, L, g)
    raw = np.asarray(t.unlabelled_rewards, dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(raw))
    if bad.size:
        raise InvalidParameterError(
            f"demonstration rewards should be finite; transition {int(bad[0])} holds {raw[bad[0]]} "
            f"({bad.size} non-finite in all); nothing was written"
        )
    obs_shape, act_shape = tuple(t.observations.shape[1:]), tuple(t.actions.shape[1:])
    dtypes = (torch.float32, torch.float32)
    for source, (want_obs, want_act, obs_dtype, act_dtype) in _reference(rb, env, obs_key, act_key):
        if (obs_shape, act_shape) != (want_obs, want_act):
            raise SpaceMismatchError(
                f"demonstrations do not match {source}: observations {obs_shape} vs {want_obs}, "
                f"actions {act_shape} vs {want_act}; nothing was written"
            )
        dtypes = (obs_dtype, act_dtype)
    td = demo_tensordict(t, horizon=L, relabel=relabel, observation_key=obs_key, action_key=action_key, dtypes=dtypes)
    if is_r2:
        rb._add_demo_rows(td)
        return len(t)
    capacity = getattr(rb.storage, "max_size", None)
    if isinstance(capacity, int) and len(t) > capacity:
        raise InvalidParameterError(
            f"{len(t)} demonstration transitions do not fit the buffer's storage ({capacity}); nothing was written"
        )
    b = 0.0
    if relabel:
        r = validate_success_reward(
            success_reward
            if success_reward is not None
            else (declared if declared is not None else DEFAULT_SUCCESS_REWARD)
        )
        b = max_bonus(r, L, g) if bonus is None else check_bonus(bonus, r, L, g, allow_above_bound=allow_above_bound)
    steps = td.get(STEPS_KEY)
    on = (steps >= 1) & (steps <= L)
    reward = td.get(("next", "reward"))
    td.set(("next", "reward"), torch.where(on, (torch.zeros_like(reward) if m == "replace" else reward) + b, reward))
    td.set(("r2", "raw_reward"), reward)
    rb.extend(td)
    return len(t)


def _declared_success_reward(dataset: Any) -> float | None:
    if isinstance(dataset, Transitions):
        return None
    from r2wrap.datasets.convert import dataset_success_reward

    return dataset_success_reward(dataset)


def _same_reward(given: float | None, declared: float | None, own: float) -> None:
    for what, value in (("`success_reward`", given), ("the dataset's success_reward", declared)):
        if value is not None and float(value) != float(own):
            raise InvalidParameterError(
                f"{what} is {value:g} but the R2ReplayBuffer's success_reward is {own:g}: its bonus bound is for "
                f"R = {own:g}. Build the buffer with the dataset's R (R2ReplayBuffer(success_reward=...)); "
                "nothing was written"
            )


def _same(name: str, given: Any, own: Any) -> Any:
    if given is not None and given != own:
        raise InvalidParameterError(
            f"`{name}` is the R2ReplayBuffer's ({own}); pass the same or none. Received {given!r}"
        )
    return own
