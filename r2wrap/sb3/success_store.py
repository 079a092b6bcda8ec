"""The agent's own successes in the demonstration store: recorded as they come, kept under a cap.

R² treats every successful episode collected online as a demonstration once it has ended (the
paper, Section 2, "Reward bonus to successful episodes"). With few demonstrations the store of a
demo-mixing buffer (:class:`r2wrap.sb3.DemoMixReplayBuffer` and its R² forms) or a BC learner's demo
buffer (:class:`r2wrap.baselines.SACBC`, :class:`r2wrap.baselines.STIR2`) then holds a handful of
episodes; writing each online success into it as well makes the demo share of every batch (and a
BC term) draw on the agent's successes too.

- :class:`EpisodeRecorder` keeps each env's running episode as the buffer's ``add`` receives it and
  hands out the episodes that end in success (:attr:`r2wrap.episodes.EpisodeEnd.SUCCESS`, read by
  :func:`r2wrap.sb3._success.step_end` as the R² buffers read it: failed, truncated and abandoned
  episodes never come out).
- :class:`SuccessShelf` holds the successes a store took, oldest first, at most ``cap`` transitions:
  a new one evicts the oldest online-sourced episodes; the original demonstrations are never touched.
- :func:`write_shelf` writes the shelf into the store's rows after the demonstrations with
  :func:`r2wrap.sb3.add_demonstrations`, so they are labelled exactly as the demonstrations are
  (the same options: R² labels from the store's schedule, raw rewards for SAC-BC, stored returns
  and n-step views where the store keeps them).
- :class:`SuccessRecorderMixin` gives an SB3 buffer the recorder (``record_successes(cap)``); the
  successes wait in ``pending_successes`` until a learner moves them into its demo buffer
  (:meth:`SuccessShelf.take`), or, in a demo-mixing buffer, go straight into its own store.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from r2wrap.episodes import EpisodeEnd
from r2wrap.errors import InvalidParameterError
from r2wrap.sb3._success import step_end
from r2wrap.sb3.boundaries import EpisodeBoundaryMixin
from r2wrap.transitions import Transitions

__all__ = [
    "EpisodeRecorder",
    "SuccessRecorderMixin",
    "SuccessShelf",
    "env_actions",
    "grown_store",
    "used_rows",
    "validate_success_store",
    "write_shelf",
]


def validate_success_store(success_store: object) -> int:
    """``success_store`` (a transitions cap, 0 = off) as an int >= 0, or a named error.

    Example:
        >>> validate_success_store(2000), validate_success_store(0)
        (2000, 0)
        >>> validate_success_store(-1)
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `success_store` should be an integer >= 0 (transitions; 0: off)...
    """
    if isinstance(success_store, int | np.integer) and not isinstance(success_store, bool) and success_store >= 0:
        return int(success_store)
    raise InvalidParameterError(
        f"`success_store` should be an integer >= 0 (transitions; 0: off). Received {success_store!r}"
    )


def env_actions(action_space: Any, stored: np.ndarray) -> np.ndarray:
    """Actions as SB3 stores them, back in env units (the inverse of :func:`r2wrap.sb3.buffer_actions`).

    Note:
        SB3 stores ``Box`` actions scaled to [-1, 1]; :func:`r2wrap.sb3.add_demonstrations` takes
        env units and scales them, so an online episode goes back through this map first. For a
        [-1, 1] box both maps are exact; other spaces are stored as they are.

    Example:
        >>> env_actions(spaces.Box(-2, 2, (1,)), np.array([[1.0], [-0.5]])).tolist()
        [[2.0], [-1.0]]
    """
    a = np.asarray(stored)
    if not isinstance(action_space, spaces.Box):
        return a
    low, high = (np.asarray(x, dtype=np.float64).reshape(-1) for x in (action_space.low, action_space.high))
    flat = a.reshape(len(a), -1).astype(np.float64)
    return (low + (flat + 1.0) * 0.5 * (high - low)).reshape(a.shape)


def used_rows(buffer: ReplayBuffer) -> int:
    """The rows per env a store holds (``buffer_size`` once full)."""
    return int(buffer.buffer_size if buffer.full else buffer.pos)


class EpisodeRecorder:
    """Each env's running episode as an SB3 buffer's ``add`` receives it; successes come out whole.

    Note:
        ``classify`` reads how each ``done`` step ended (before the row is stored, so a missing
        success signal is refused before anything is written); ``record`` then keeps the step
        (observation, next observation, action as SB3 stores it, reward) and returns the episodes
        that ended here in success as :class:`~r2wrap.transitions.Transitions` (actions in env
        units, raw rewards, terminal last step). An episode that grows past ``cap`` steps is dropped
        (it could never fit the store); :meth:`drop` forgets abandoned episodes.

    Example:
        >>> rec = EpisodeRecorder(1, cap=10, action_space=spaces.Box(-1, 1, (1,)))
        >>> for t in range(3):
        ...     done = np.array([t == 2]); info = [{"is_success": t == 2}]
        ...     ends = rec.classify(done, info)
        ...     obs, reward = np.full((1, 2), t), np.array([50.0 * (t == 2)])
        ...     out = rec.record(obs, obs + 1, np.zeros((1, 1)), reward, ends)
        >>> len(out), out[0].rewards.tolist(), out[0].steps_to_end.tolist()
        (1, [0.0, 0.0, 50.0], [2, 1, 0])
    """

    def __init__(self, n_envs: int, cap: int, action_space: Any) -> None:
        self.n_envs, self.cap, self.action_space = int(n_envs), int(cap), action_space
        self._steps: list[list[tuple[Any, Any, np.ndarray, float]]] = [[] for _ in range(self.n_envs)]
        self._dropped = np.zeros(self.n_envs, dtype=bool)  # env e's episode outgrew the cap

    def classify(self, done: Any, infos: list[dict[str, Any]]) -> list[EpisodeEnd | None]:
        """How each env's step ends its episode (None: it runs on)."""
        flags = np.asarray(done, dtype=bool).reshape(self.n_envs)
        return [step_end(infos[e], e) if flags[e] else None for e in range(self.n_envs)]

    def record(
        self, obs: Any, next_obs: Any, action: Any, reward: Any, ends: list[EpisodeEnd | None]
    ) -> list[Transitions]:
        """Keep one step per env; return the episodes that ended here in success."""
        acts = np.asarray(action).reshape(self.n_envs, -1)
        rews = np.asarray(reward, dtype=np.float64).reshape(self.n_envs)
        out = []
        for e in range(self.n_envs):
            if not self._dropped[e]:
                self._steps[e].append((_row(obs, e), _row(next_obs, e), acts[e].copy(), float(rews[e])))
                if len(self._steps[e]) > self.cap:
                    self._steps[e], self._dropped[e] = [], True
            end = ends[e]
            if end is None:
                continue
            if end is EpisodeEnd.SUCCESS and not self._dropped[e]:
                out.append(self._episode(self._steps[e]))
            self._steps[e], self._dropped[e] = [], False
        return out

    def drop(self, envs: Any = None) -> None:
        """Forget the running episodes of ``envs`` (default: all): abandoned, never a success."""
        for e in range(self.n_envs) if envs is None else np.asarray(envs, dtype=np.int64).reshape(-1).tolist():
            self._steps[e], self._dropped[e] = [], False

    def running_steps(self, env: int) -> int:
        """How many steps of env ``env``'s running episode are kept."""
        return len(self._steps[env])

    def _episode(self, steps: list[tuple[Any, Any, np.ndarray, float]]) -> Transitions:
        n = len(steps)
        last = np.arange(n) == n - 1
        rewards = np.array([s[3] for s in steps], dtype=np.float64)
        return Transitions(
            observations=_stack([s[0] for s in steps]),
            actions=env_actions(self.action_space, np.stack([s[2] for s in steps])),
            rewards=rewards,
            next_observations=_stack([s[1] for s in steps]),
            terminations=last.copy(),
            truncations=np.zeros(n, dtype=bool),
            steps_to_end=np.arange(n - 1, -1, -1, dtype=np.int64),
            success=np.ones(n, dtype=bool),
            is_demo=np.zeros(n, dtype=bool),
        )


def _row(x: Any, e: int) -> Any:
    if isinstance(x, dict):  # Dict observations: one array per key
        return {k: np.array(v[e]) for k, v in x.items()}
    return np.array(x[e])


def _stack(rows: list[Any]) -> Any:
    if isinstance(rows[0], dict):
        from r2wrap.datasets.convert import as_records

        return as_records({k: np.stack([r[k] for r in rows]) for k in rows[0]})
    return np.stack(rows)


def _concat(episodes: list[Transitions]) -> Transitions:
    names = ("observations", "actions", "rewards", "next_observations", "terminations", "truncations",
             "steps_to_end", "success", "is_demo")  # fmt: skip
    return Transitions(**{k: np.concatenate([getattr(t, k) for t in episodes]) for k in names})


class SuccessShelf:
    """The online successes a demo store holds after its demonstrations: at most ``cap`` transitions.

    Note:
        ``admit`` appends an episode and evicts the oldest online-sourced episodes until the shelf
        holds at most ``cap`` transitions; an episode longer than ``cap`` is refused. The
        demonstrations are not on the shelf and are never evicted. Counters: ``admitted``,
        ``evicted``, ``refused`` (episodes).

    Example:
        >>> from r2wrap.baselines._toy import toy_demos
        >>> shelf = SuccessShelf(7)
        >>> [shelf.admit(toy_demos(1, 3)) for _ in range(3)], shelf.size, shelf.evicted
        ([True, True, True], 6, 1)
    """

    def __init__(self, cap: int) -> None:
        self.cap = validate_success_store(cap)
        self.episodes: list[Transitions] = []
        self.admitted = self.evicted = self.refused = 0

    @property
    def size(self) -> int:
        """Transitions on the shelf."""
        return sum(len(t) for t in self.episodes)

    def admit(self, episode: Transitions) -> bool:
        """Put ``episode`` on the shelf (evicting the oldest); False when it is longer than the cap."""
        if len(episode) > self.cap:
            self.refused += 1
            return False
        self.episodes.append(episode)
        self.admitted += 1
        while self.size > self.cap:
            self.episodes.pop(0)
            self.evicted += 1
        return True

    def transitions(self) -> Transitions | None:
        """Every episode on the shelf, oldest first, as one ``Transitions`` (None when empty)."""
        return _concat(self.episodes) if self.episodes else None

    def clear(self) -> None:
        """Take every episode off the shelf (the counters stay)."""
        self.episodes = []


def grown_store(store: ReplayBuffer, extra: int) -> ReplayBuffer:
    """The store with ``extra`` more rows per env after the ones it holds, which keep their place.

    Every per-row array (SB3's and a mixin's: shape ``(buffer_size, n_envs, ...)``, also each key's
    array of a ``DictReplayBuffer``'s observations) is extended; everything else (the schedule,
    counters, spaces) is the store's own, shared.
    """
    size, used = store.buffer_size + extra, store.buffer_size if store.full else store.pos
    rows = (store.buffer_size, store.n_envs)

    def wider(value: np.ndarray) -> np.ndarray:
        out = np.zeros((size, *value.shape[1:]), dtype=value.dtype)
        out[: store.buffer_size] = value
        return out

    grown = copy.copy(store)
    for name, value in vars(store).items():
        if isinstance(value, np.ndarray) and value.shape[:2] == rows:
            setattr(grown, name, wider(value))
        elif (
            isinstance(value, dict)
            and value
            and all(isinstance(v, np.ndarray) and v.shape[:2] == rows for v in value.values())
        ):
            setattr(grown, name, {k: wider(v) for k, v in value.items()})
    grown.buffer_size, grown.pos, grown.full = size, used, False
    return grown


def write_shelf(store: ReplayBuffer, demo_rows: int, shelf: SuccessShelf, options: dict[str, Any]) -> ReplayBuffer:
    """``store`` with the shelf's episodes in the rows after its first ``demo_rows`` (the demonstrations).

    Note:
        Rows ``[0, demo_rows)`` are left as they are. The shelf is written anew after them with
        :func:`r2wrap.sb3.add_demonstrations` (``options``: the ones the demonstrations were written
        with), so its episodes get the demos' labels, returns and column layout; the store then
        samples rows ``[0, demo_rows + ceil(shelf.size / n_envs))``. A store too small for the
        demonstrations plus ``cap`` transitions is grown first (the rows it holds keep their place).

    Returns:
        The store written into (a grown copy when it had to grow).
    """
    from r2wrap.sb3.demos import add_demonstrations

    need = demo_rows + -(-shelf.cap // store.n_envs)
    store.pos, store.full = demo_rows, False  # the rows after the demos are the shelf's
    if store.buffer_size < need:
        store = grown_store(store, need - store.buffer_size)
    if hasattr(store, "bonus_mask"):  # rows past the shelf keep no bonus mark (the R² store rewrites marked rows)
        store.bonus_mask[demo_rows:] = False
    t = shelf.transitions()
    if t is not None:
        add_demonstrations(store, t, **options)
    return store


class SuccessRecorderMixin(EpisodeBoundaryMixin):
    """An SB3 buffer that records its online episodes and keeps the successful ones for a demo store.

    Note:
        Off until :meth:`record_successes` turns it on (``add`` is then the parent's, unchanged).
        On, each ``add`` also keeps the step; each episode that ends in success (read before the
        row is written, as the R² buffers read it) goes to :meth:`_online_success`, which appends
        it to ``pending_successes`` (at most ``cap`` transitions waiting, the oldest dropped) for a
        learner to move into its demo buffer (:meth:`pop_successes`). Abandoned episodes
        (:func:`r2wrap.sb3.abandon_episodes`, the opt-in continuity check) and ``reset()`` forget
        the running episodes. The schedule (ζ) is not touched: it counts each online episode once,
        in the buffer's own ``add``.
    """

    n_envs: int
    action_space: Any
    #: Class defaults, so buffers pickled before the recorder existed still load and run.
    success_recorder: EpisodeRecorder | None = None
    pending_successes: list[Transitions] | None = None

    def record_successes(self, cap: int) -> None:
        """Record online episodes from now on, for a store of ``cap`` transitions (0: stop)."""
        cap = validate_success_store(cap)
        if cap == 0:
            self.success_recorder, self.pending_successes = None, None
        elif self.success_recorder is None or self.success_recorder.cap != cap:
            self.success_recorder = EpisodeRecorder(self.n_envs, cap, self.action_space)
            self.pending_successes = []

    def add(self, obs: Any, next_obs: Any, action: Any, reward: Any, done: Any, infos: list[dict[str, Any]]) -> None:
        recorder = self.success_recorder
        if recorder is None:
            super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[safe-super]
            return
        ends = recorder.classify(done, infos)
        super().add(obs, next_obs, action, reward, done, infos)  # type: ignore[safe-super]
        for episode in recorder.record(obs, next_obs, action, reward, ends):
            self._online_success(episode)

    def _online_success(self, episode: Transitions) -> None:
        """A successful online episode, whole: kept for the learner's demo buffer."""
        pending = self.pending_successes if self.pending_successes is not None else []
        pending.append(episode)
        cap = self.success_recorder.cap if self.success_recorder is not None else 0
        while sum(len(t) for t in pending) > cap:
            pending.pop(0)
        self.pending_successes = pending

    def pop_successes(self) -> list[Transitions]:
        """The successes recorded since the last call, oldest first."""
        out = list(self.pending_successes or [])
        self.pending_successes = [] if self.success_recorder is not None else None
        return out

    def _episodes_abandoned(self, envs: np.ndarray) -> None:
        if self.success_recorder is not None:
            self.success_recorder.drop(envs)
        super()._episodes_abandoned(envs)

    def reset(self) -> None:
        """The parent's ``reset``; the running episodes and the successes waiting are forgotten."""
        super().reset()
        if self.success_recorder is not None:
            self.success_recorder.drop()
            self.pending_successes = []
