"""Writing whole demonstration episodes into an SB3 replay buffer, labelled the R² way."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from r2wrap.bound import check_bonus, default_bonus, validate_horizon, validate_success_reward
from r2wrap.episodes import episode_ends, last_step_flags
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.relabel import Mode, bonus_mask, validate_mode
from r2wrap.sb3.buffer import R2BufferMixin
from r2wrap.transitions import Transitions

__all__ = ["add_demonstrations", "as_transitions", "buffer_actions", "demo_layout"]

DEFAULT_SUCCESS_REWARD = 100.0


def _declared_success_reward(demos: Any) -> float | None:
    if isinstance(demos, Transitions):
        return None
    from r2wrap.datasets.convert import dataset_success_reward

    return dataset_success_reward(demos)


def as_transitions(demos: Any) -> Transitions:
    """A :class:`Transitions` from a Minari dataset, an iterable of Minari episodes, or Transitions."""
    if isinstance(demos, Transitions):
        return demos
    from r2wrap.datasets import to_transitions

    return to_transitions(demos, bonus=0.0)


def _shapes(obs: Any) -> Any:
    """The shape of each demo observation; with Dict observations a dict key -> shape."""
    names = getattr(obs.dtype, "names", None)  # Dict demos: a structured array, a field per key
    if names:
        return {key: tuple(obs[key].shape[1:]) for key in sorted(names)}
    return tuple(obs.shape[1:])


def _check_spaces(buffer: ReplayBuffer, demos: Transitions) -> None:
    obs_shape, act_shape = _shapes(demos.observations), tuple(demos.actions.shape[1:])
    want = buffer.obs_shape  # a DictReplayBuffer's is a dict key -> shape
    want_obs = {k: tuple(v) for k, v in sorted(want.items())} if isinstance(want, dict) else tuple(want)
    want_act = (buffer.action_dim,)
    if isinstance(buffer.action_space, spaces.Discrete) and act_shape == ():
        act_shape = want_act  # a Discrete action is a scalar per step; SB3 stores it in a column of 1
    if obs_shape != want_obs or act_shape != want_act:
        raise SpaceMismatchError(
            f"demonstrations do not match the buffer: observations {obs_shape} vs the buffer's {want_obs}, "
            f"actions {act_shape} vs the buffer's {want_act}"
        )


def buffer_actions(action_space: Any, actions: Any) -> np.ndarray:
    """Actions in env units as SB3 stores them in its buffers: scaled to [-1, 1] for a ``Box``.

    Note:
        SB3's off-policy learners (SAC, TD3, DDPG) store ``policy.scale_action(a) = 2 (a − low) /
        (high − low) − 1`` for a ``Box`` action space and feed that to the critics and the actor
        (``OffPolicyAlgorithm._sample_action``); other spaces (DQN's ``Discrete``, ``MultiDiscrete``,
        ``MultiBinary``) are stored as they are. Demonstrations are written the same way, so a BC loss
        compares the policy's output with demo actions on one scale. The map is SB3's, unclipped: a
        demo action outside the box lands outside [-1, 1].

    Example:
        >>> buffer_actions(spaces.Box(-2, 2, (1,)), np.array([[2.0], [-1.0]])).tolist()
        [[1.0], [-0.5]]
        >>> buffer_actions(spaces.Discrete(3), np.array([2, 0])).tolist()
        [2, 0]

    Raises:
        InvalidParameterError: a ``Box`` with an infinite bound (SB3 cannot scale into it either).
    """
    a = np.asarray(actions)
    if not isinstance(action_space, spaces.Box):
        return a
    low, high = (np.asarray(x, dtype=np.float64).reshape(-1) for x in (action_space.low, action_space.high))
    if not (np.isfinite(low).all() and np.isfinite(high).all()):
        raise InvalidParameterError(
            f"SB3 stores Box actions scaled to [-1, 1] from the space's bounds; the action space {action_space} "
            "has an infinite bound, so demonstration actions cannot be stored on SB3's scale"
        )
    flat = a.reshape(len(a), -1).astype(np.float64)
    return (2.0 * ((flat - low) / (high - low)) - 1.0).reshape(a.shape)


def _success_reward(buffer: ReplayBuffer, given: float | None, declared: float | None) -> float:
    """R: an R² buffer's own (``given`` and the dataset's must agree), else ``given``, the dataset's, 100."""
    own = getattr(buffer, "success_reward", None) if isinstance(buffer, R2BufferMixin) else None
    if own is None:
        r = given if given is not None else (declared if declared is not None else DEFAULT_SUCCESS_REWARD)
        return validate_success_reward(r)
    for what, value in (("`success_reward`", given), ("the dataset's success_reward", declared)):
        if value is not None and float(value) != float(own):
            raise InvalidParameterError(
                f"{what} is {value:g} but the R2 buffer's success_reward is {own:g}: "
                f"its bonus bound is for R = {own:g}. "
                "Build the buffer with the dataset's R (replay_buffer_kwargs=dict(success_reward=...)); "
                "nothing was written"
            )
    return float(own)


def _write_observations(store: Any, values: Any, idx: np.ndarray, rows: np.ndarray) -> None:
    if isinstance(store, dict):  # DictReplayBuffer: one array per key, a field of the demos' structured array
        for key, arr in store.items():
            arr[rows] = values[key][idx].reshape(arr[rows].shape)
    else:
        store[rows] = np.asarray(values)[idx].reshape(store[rows].shape)


def _her_episodes(buffer: HerReplayBuffer, rows: np.ndarray, idx: np.ndarray, steps: np.ndarray) -> None:
    """Register the demo rows as HER episodes (HER samples only rows of an episode it knows the length of).

    A column's episode is a run of consecutive transitions of one demo episode; a run ends after an
    episode's last transition or where ``demo_layout`` cuts the column.
    """
    for c in range(idx.shape[1]):
        col = idx[:, c]
        new = np.ones(len(col), dtype=bool)
        new[1:] = (steps[col[:-1]] == 0) | (col[1:] != col[:-1] + 1)
        run, first = np.cumsum(new) - 1, np.flatnonzero(new)
        buffer.ep_start[rows, c] = rows[first][run]
        buffer.ep_length[rows, c] = np.diff(np.append(first, len(col)))[run]
    buffer._current_ep_start[:] = (rows[-1] + 1) % buffer.buffer_size


def demo_layout(n: int, n_envs: int) -> np.ndarray:
    """Index matrix (rows, n_envs): column c holds consecutive transitions, so n-step sums stay
    inside episodes. ``n`` transitions fill ``ceil(n / n_envs)`` rows; the few cells left in the
    last column repeat the first transitions (at most n_envs - 1 duplicates).

    Example:
        >>> demo_layout(5, 2)
        array([[0, 3],
               [1, 4],
               [2, 0]])
    """
    rows = -(-n // n_envs)
    order = np.concatenate([np.arange(n), np.arange(rows * n_envs - n) % n])
    return order.reshape(n_envs, rows).T


def add_demonstrations(
    buffer: ReplayBuffer,
    demos: Any,
    *,
    horizon: int | None = None,
    bonus: float | None = None,
    success_reward: float | None = None,
    gamma: float | None = None,
    relabel: bool = True,
    mode: Mode = "add",
    allow_above_bound: bool = False,
) -> int:
    """Write whole demonstration episodes into ``buffer``, labelled the R² way; return how many.

    Note:
        Each episode's final transition keeps its reward (R on success) and, when ``relabel`` is
        on and the episode succeeded, the L non-final transitions before it get the bonus b.
        Into an :class:`r2wrap.sb3.R2ReplayBuffer` the bonus follows that buffer's schedule (pass no
        ``bonus``); into any other SB3 buffer b is written once (default: the largest eq. (1) allows
        for R and ``gamma``). How each episode ended is :func:`r2wrap.episodes.episode_ends` of its
        last step, the one reading every dataset loader shares: terminated with the success signal on
        is a success; a time-limit cut never is, whatever ``success`` says (its last row is written
        as a timeout and bootstraps); a last step with neither flag is written as a cut too. R is
        ``success_reward``, else the dataset's metadata ``success_reward`` (a ``MinariDataset``),
        else 100; an R² buffer's own R must agree with both. Actions are stored on SB3's scale
        (:func:`buffer_actions`: scaled to [-1, 1] for a ``Box``, as SB3 stores its own; as they are
        for ``Discrete``). The writes are vectorized: one array assignment per field. With
        ``n_envs > 1`` each env column holds consecutive transitions; where an episode is split
        between two columns its last transition in the first column is marked as a time-limit
        truncation (bootstrapped, never terminal), so 1-step and n-step targets stay exact. Call it
        before ``learn()`` or between episodes: the bonus of an episode running across the write is
        skipped. A buffer that keeps more per transition (the SAIL/STIR² return buffers' G_t) fills
        it here too, so this and the learners' ``model.add_demonstrations`` give the same buffer.
        Dict observations (Fetch; a structured array with a field per key, as
        :func:`r2wrap.datasets.to_transitions` gives them) go key by key into a ``DictReplayBuffer``,
        an :class:`r2wrap.sb3.R2DictReplayBuffer` or SB3's ``HerReplayBuffer``. Into a
        ``HerReplayBuffer`` each demonstration episode is also registered as a HER episode, so HER
        relabels its goals too: those virtual transitions get ``compute_reward``'s reward and no
        bonus, as online ones do.

    Example:
        >>> import gymnasium as gym
        >>> from r2wrap.transitions import Transitions
        >>> buf = ReplayBuffer(100, gym.spaces.Box(-1, 1, (2,)), gym.spaces.Box(-1, 1, (1,)))
        >>> ends = np.array([3, 2, 1, 0])
        >>> demo = Transitions(np.zeros((4, 2)), np.zeros((4, 1)), np.array([0, 0, 0, 100.0]),
        ...     np.zeros((4, 2)), ends == 0, np.zeros(4, bool), ends, np.ones(4, bool), np.ones(4, bool))
        >>> add_demonstrations(buf, demo, horizon=2, bonus=5.0)
        4
        >>> buf.rewards[:4, 0]
        array([  0.,   5.,   5., 100.], dtype=float32)

    Args:
        buffer: an SB3 replay buffer (``model.replay_buffer``).
        demos: a ``minari.MinariDataset``, an iterable of Minari episodes, or a ``Transitions``.
        horizon: L, the number of steps before a success that get the bonus (not the episode length);
            default 5, an R² buffer's own.
        bonus: b for a plain buffer (default: ``max_bonus(R, L, gamma)``).
        success_reward: R (default: an R² buffer's; for another buffer the dataset's metadata
            ``success_reward``, else 100).
        gamma: the learner's discount, for the default bonus of a plain buffer (without it, the
            undiscounted bound R/L, with an :class:`~r2wrap.errors.UndiscountedBoundWarning`).
        relabel: False writes the rewards as they are (SAC-Demo).
        mode: "add" or "replace".
        allow_above_bound: warn instead of raising when ``bonus`` is above eq. (1).

    Raises:
        SpaceMismatchError: the demos' observation/action shapes differ from the buffer's (both named).
        BonusAboveBoundError: ``bonus`` above eq. (1) for R, L and ``gamma``.
        InvalidParameterError: a bonus given for an R² buffer, bad L/b/mode, more demos than the buffer holds,
            non-finite rewards, an R (given or the dataset's) other than an R² buffer's, a ``Box``
            action space with an infinite bound.
    """
    declared = _declared_success_reward(demos)  # a Transitions does not carry it: read it before converting
    store = getattr(buffer, "demo_store", None)
    if callable(store):  # a demo-mixing buffer keeps its demonstrations apart (r2wrap/sb3/demo_mix.py)
        buffer, demos = store(demos)
    if not isinstance(buffer, ReplayBuffer):
        raise InvalidParameterError(
            "`buffer` should be an SB3 ReplayBuffer (ReplayBuffer, DictReplayBuffer, HerReplayBuffer, "
            f"NStepReplayBuffer or an R2 buffer). Received {type(buffer).__name__}"
        )
    r2_horizon = buffer.horizon if isinstance(buffer, R2BufferMixin) else None
    is_r2 = r2_horizon is not None
    if r2_horizon is not None and horizon is not None and horizon != r2_horizon:
        raise InvalidParameterError(
            f"`horizon` is the R2 buffer's ({r2_horizon}); pass the same or none. Received {horizon!r}"
        )
    L = r2_horizon if r2_horizon is not None else validate_horizon(5 if horizon is None else horizon)
    m = validate_mode(mode)
    t = as_transitions(demos)
    _check_spaces(buffer, t)
    raw = np.asarray(t.unlabelled_rewards, dtype=np.float32)  # labels already in `t` are not added twice
    bad = np.flatnonzero(~np.isfinite(raw))
    if bad.size:
        raise InvalidParameterError(
            f"demonstration `rewards` should be finite; transition {int(bad[0])} holds {raw[bad[0]]} "
            f"({bad.size} non-finite in all); nothing was written"
        )
    n = len(t)
    idx = demo_layout(n, buffer.n_envs)
    rows_needed = idx.shape[0]
    if rows_needed > buffer.buffer_size:
        raise InvalidParameterError(
            f"{n} demonstration transitions need {rows_needed} rows per env; the buffer holds {buffer.buffer_size}"
        )
    if is_r2 and bonus is not None:
        raise InvalidParameterError(
            "`bonus` is set by the R2 buffer's schedule; pass it as replay_buffer_kwargs, not here. "
            f"Received bonus={bonus!r}"
        )
    r = _success_reward(buffer, success_reward, declared)
    actions = buffer_actions(buffer.action_space, t.actions)
    b = 0.0  # validated before anything is written: a bad input leaves the buffer as it was
    if relabel and not is_r2:
        if bonus is None:
            b = default_bonus(r, L, gamma, owner="add_demonstrations")
        else:
            b = check_bonus(bonus, r, L, gamma, allow_above_bound=allow_above_bound)
    lengths = t.lengths
    ends = episode_ends(lengths, t.terminations, t.truncations, t.success)  # a time-limit cut is never a success
    success = np.repeat([end.success for end in ends], lengths).astype(bool)
    mask = bonus_mask(lengths, success[np.cumsum(lengths) - 1], L) if relabel else np.zeros(n, bool)
    steps = np.asarray(t.steps_to_end, dtype=np.int64)
    terminal, timeout = last_step_flags(lengths, ends, t.terminations, t.truncations)
    # A column that ends inside an episode: bootstrap there, as at a time limit.
    cut = np.zeros(idx.shape, dtype=bool)
    cut[-1] = steps[idx[-1]] != 0

    rows = (buffer.pos + np.arange(rows_needed)) % buffer.buffer_size
    _write_observations(buffer.observations, t.observations, idx, rows)
    _write_observations(buffer.next_observations, t.next_observations, idx, rows)
    buffer.actions[rows] = actions[idx].reshape(buffer.actions[rows].shape)
    buffer.dones[rows] = (terminal | timeout)[idx] | cut
    buffer.timeouts[rows] = timeout[idx] | cut
    if isinstance(buffer, R2BufferMixin):
        # The R2 buffer keeps the distance to the success for the bonus steps and the final one.
        kept = np.where(mask | (relabel & (steps == 0) & success), steps, -1)
        buffer._after_demo_rows(rows, raw[idx], kept[idx].astype(np.int32), np.ones(idx.shape, dtype=bool))
    else:
        labelled = raw.copy()
        labelled[mask] = (0.0 if m == "replace" else labelled[mask]) + b
        buffer.rewards[rows] = labelled[idx]
    if isinstance(buffer, HerReplayBuffer):
        _her_episodes(buffer, rows, idx, steps)
    buffer.full = buffer.full or buffer.pos + rows_needed >= buffer.buffer_size
    buffer.pos = int((buffer.pos + rows_needed) % buffer.buffer_size)
    written = getattr(buffer, "_demonstrations_written", None)
    if written is not None:  # a buffer that keeps more per transition (SAIL's returns) fills it now
        written(t)
    return n
