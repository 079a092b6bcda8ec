"""Writing whole demonstration episodes into an SB3 replay buffer, labelled the R² way."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from r2wrap.bound import check_bonus, default_bonus, validate_horizon
from r2wrap.errors import InvalidParameterError, SpaceMismatchError
from r2wrap.relabel import Mode, bonus_mask, validate_mode
from r2wrap.sb3.buffer import R2BufferMixin
from r2wrap.transitions import Transitions

__all__ = ["add_demonstrations", "as_transitions", "demo_layout"]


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
    if obs_shape != want_obs or act_shape != want_act:
        raise SpaceMismatchError(
            f"demonstrations do not match the buffer: observations {obs_shape} vs the buffer's {want_obs}, "
            f"actions {act_shape} vs the buffer's {want_act}"
        )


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
        for R and ``gamma``). The writes are vectorized: one array assignment per field. With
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
        horizon: L (default 5; an R² buffer's own).
        bonus: b for a plain buffer (default: ``max_bonus(R, L, gamma)``).
        success_reward: R (default: the R² buffer's, else 100).
        gamma: the learner's discount, for the default bonus of a plain buffer (without it, the
            undiscounted bound R/L, with an :class:`~r2wrap.errors.UndiscountedBoundWarning`).
        relabel: False writes the rewards as they are (SAC-Demo).
        mode: "add" or "replace".
        allow_above_bound: warn instead of raising when ``bonus`` is above eq. (1).

    Raises:
        SpaceMismatchError: the demos' observation/action shapes differ from the buffer's (both named).
        BonusAboveBoundError: ``bonus`` above eq. (1) for R, L and ``gamma``.
        InvalidParameterError: a bonus given for an R² buffer, bad L/b/mode, more demos than the buffer holds,
            non-finite rewards.
    """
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
    b = 0.0  # validated before anything is written: a bad input leaves the buffer as it was
    if relabel and not is_r2:
        r = 100.0 if success_reward is None else success_reward
        if bonus is None:
            b = default_bonus(r, L, gamma, owner="add_demonstrations")
        else:
            b = check_bonus(bonus, r, L, gamma, allow_above_bound=allow_above_bound)
    lengths = t.lengths
    ends = np.cumsum(lengths) - 1
    mask = bonus_mask(lengths, np.asarray(t.success, dtype=bool)[ends], L) if relabel else np.zeros(n, bool)
    steps = np.asarray(t.steps_to_end, dtype=np.int64)
    terminal = np.asarray(t.terminations, dtype=bool)
    timeout = np.asarray(t.truncations, dtype=bool) & ~terminal
    # A column that ends inside an episode: bootstrap there, as at a time limit.
    cut = np.zeros(idx.shape, dtype=bool)
    cut[-1] = steps[idx[-1]] != 0

    rows = (buffer.pos + np.arange(rows_needed)) % buffer.buffer_size
    _write_observations(buffer.observations, t.observations, idx, rows)
    _write_observations(buffer.next_observations, t.next_observations, idx, rows)
    buffer.actions[rows] = np.asarray(t.actions)[idx].reshape(buffer.actions[rows].shape)
    buffer.dones[rows] = (terminal | timeout)[idx] | cut
    buffer.timeouts[rows] = timeout[idx] | cut
    if isinstance(buffer, R2BufferMixin):
        # The R2 buffer keeps the distance to the success for the bonus steps and the final one.
        kept = np.where(mask | (relabel & (steps == 0) & np.asarray(t.success, dtype=bool)), steps, -1)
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
