"""``R2ReplayBuffer``: a TorchRL ``TensorDictReplayBuffer`` that adds the current R² bonus at sample time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.transforms import Transform

from r2wrap._validate import check_int, check_interval
from r2wrap.bound import validate_gamma, validate_horizon
from r2wrap.episodes import EpisodeEnd
from r2wrap.errors import InvalidParameterError, NoDemonstrationsError, R2Error
from r2wrap.relabel import Mode, validate_mode
from r2wrap.schedule import BonusSchedule, make_schedule
from r2wrap.torchrl._batch import REWARD_KEY, Steps, read_steps, validate_key

__all__ = ["DEMO_KEY", "RAW_REWARD_KEY", "STEPS_KEY", "R2Bonus", "R2ReplayBuffer"]

#: Stored per transition: its distance to the success step (0 there, -1 when it gets no bonus).
STEPS_KEY = ("r2", "steps_to_end")
#: Stored per transition: whether it is a demonstration.
DEMO_KEY = ("r2", "is_demo")
#: Written into each sampled batch: the reward before the bonus.
RAW_REWARD_KEY = ("r2", "raw_reward")
#: The validity mask of a collector built with ``split_trajs=True``.
MASK_KEY = ("collector", "mask")


class R2Bonus(Transform):
    """A sample-time transform: ``("next", "reward")`` gets the schedule's current bonus on the R² steps.

    Note:
        The storage keeps the env's rewards and, per transition, ``("r2", "steps_to_end")``; this
        transform turns them into the R² reward of the batch, ``raw + b_t`` (``b_t`` with
        ``mode="replace"``) where ``1 ≤ steps_to_end ≤ L``, ``b_t`` the schedule's value at the
        moment of sampling, and keeps the raw reward under ``("r2", "raw_reward")``.
        :class:`R2ReplayBuffer` puts it first in its transforms, so transforms of your own see the R²
        reward. Batches without ``("r2", "steps_to_end")`` pass unchanged.

    Args:
        schedule: the :class:`~r2wrap.BonusSchedule` whose value is added.
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        mode: "add" or "replace".
    """

    def __init__(self, schedule: BonusSchedule, horizon: int, mode: Mode = "add") -> None:
        super().__init__(in_keys=[], out_keys=[])
        self.schedule = schedule
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Write the R² reward of every row of ``tensordict``."""
        if STEPS_KEY not in tensordict.keys(True, True) or REWARD_KEY not in tensordict.keys(True, True):
            return tensordict
        raw = tensordict.get(REWARD_KEY)
        steps = tensordict.get(STEPS_KEY).reshape(raw.shape)
        on = (steps >= 1) & (steps <= self.horizon)
        base = torch.zeros_like(raw) if self.mode == "replace" else raw
        tensordict.set(RAW_REWARD_KEY, raw)
        tensordict.set(REWARD_KEY, torch.where(on, base + self.schedule.value, raw))
        return tensordict

    _call = forward

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        return tensordict


class R2ReplayBuffer(TensorDictReplayBuffer):
    """TorchRL's ``TensorDictReplayBuffer`` with R²: successful episodes' last L steps get the current bonus.

    Note:
        ``extend`` takes collector output as it comes — ``[n_envs, T]``, or any layout with
        ``("collector", "traj_ids")`` — and episodes that run across several ``extend`` calls. Each
        stored transition keeps ``("r2", "steps_to_end")``: when an episode ends in success (read
        as :func:`r2wrap.episodes.episode_end` says: terminated with the success key set; a step
        that is only truncated never is a success, whatever its flag), its final L+1 stored
        steps get their distance to the success step (0 on it), every other transition -1. The
        reward stays the env's in storage; :class:`R2Bonus`, the first of the buffer's transforms,
        adds the schedule's value *at sample time*, so the decay reaches every stored transition
        with no rewrite. Failed, truncated and running episodes are untouched; steps the ring storage
        overwrote before their episode ended are skipped, never mislabelled; a trajectory that stops
        without a done is ``EpisodeEnd.ABANDONED``: never relabelled, not counted in ζ (each row
        keeps its own next observation, so a TD target bootstraps there as at a time limit). The
        buffer knows of it where it is told: a ``step_count`` back to 0 or an ``is_init`` in the
        batch (the env reports its reset), or :meth:`abandon_running_episodes`, which you call when
        you build a collector anew (its trajectory ids restart at 0, so without a step count its
        first trajectory would continue the running one).
        The buffer owns the one :class:`~r2wrap.BonusSchedule`: ζ counts every env's finished
        episodes (truncations as failures), in the order they end.

        Demonstrations (:func:`r2wrap.torchrl.add_demonstrations`) live in a separate storage and are
        never overwritten. ``demo_fraction=None`` (the default) samples demos and online rows alike,
        uniformly over both; a number makes every batch ``round(batch_size · demo_fraction)`` demo
        rows after the online ones, as :class:`r2wrap.sb3.DemoMixReplayBuffer` (a named error when
        there are no demos, or no online rows while some are asked for). A mixed batch holds the
        keys both sides hold; demo rows carry ``index`` -1 and ``("r2", "is_demo")``.

        Sampling is uniform: TorchRL's ``PrioritizedSampler`` needs its C++ extension, which the
        torchrl wheel for torch 2.13 (CPU) lacks.

    Example:
        >>> from tensordict import TensorDict
        >>> rb = R2ReplayBuffer(capacity=10, horizon=2, gamma=0.95, bonus=5.0,
        ...                     schedule_kwargs=dict(adaptive=False, decay=False))
        >>> end = torch.tensor([False, False, False, True]).unsqueeze(-1)
        >>> td = TensorDict({"observation": torch.arange(4.0).unsqueeze(-1), "next": {
        ...     "reward": 100.0 * end, "done": end, "terminated": end, "is_success": end}}, [4])
        >>> _ = rb.extend(td)
        >>> rb.labelled_rewards().tolist()
        [0.0, 5.0, 5.0, 100.0]

    Args:
        capacity: the online storage size (a ``LazyTensorStorage``); or give ``storage``.
        gamma: the learner's discount, for the bound of eq. (1) (required).
        horizon: L, the number of steps before a success that get the bonus (not the episode length).
        bonus: b (default: the largest eq. (1) allows for ``success_reward`` and ``gamma``).
        success_reward: R.
        schedule: a ready :class:`~r2wrap.BonusSchedule` instead of ``bonus`` and ``schedule_kwargs``.
        mode: "add" (r + b) or "replace" (b).
        schedule_kwargs: options of :class:`~r2wrap.BonusSchedule` (window, adaptive, decay, ...).
        success_key: the key of the success flag (default ``("next", "is_success")``, then
            ``("next", "success")``).
        demo_fraction: the share of demonstration rows in each batch, in [0, 1], or None.
        storage: a 1-d TorchRL storage instead of ``capacity``.
        **kwargs: passed to ``TensorDictReplayBuffer`` (``batch_size``, ``sampler``, ``transform``, ...).

    Raises:
        InvalidParameterError: no ``gamma``, both or neither of ``capacity`` and ``storage``, a storage
            with more than one dim, a bad L, b, mode, key or ``demo_fraction``.
        BonusAboveBoundError: b above eq. (1).
    """

    def __init__(
        self,
        *,
        capacity: int | None = None,
        gamma: float | None = None,
        horizon: int = 5,
        bonus: float | None = None,
        success_reward: float = 100.0,
        schedule: BonusSchedule | None = None,
        mode: Mode = "add",
        schedule_kwargs: dict[str, Any] | None = None,
        success_key: Any = None,
        demo_fraction: float | None = None,
        storage: Any = None,
        **kwargs: Any,
    ) -> None:
        if gamma is None:
            raise InvalidParameterError(
                "`gamma` is required: pass the learner's discount (the bound of eq. (1) depends on it). Received None"
            )
        self.gamma = validate_gamma(gamma)
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)
        self.success_key = None if success_key is None else validate_key("success_key", success_key)
        self.demo_fraction = _fraction(demo_fraction)
        self.schedule = make_schedule(schedule, bonus, self.horizon, success_reward, gamma, **(schedule_kwargs or {}))
        self.success_reward = float(success_reward)
        storage = _storage(capacity, storage)
        super().__init__(storage=storage, **kwargs)
        self.insert_transform(0, R2Bonus(self.schedule, self.horizon, self.mode))
        self.capacity = int(storage.max_size)
        self._reset_bookkeeping()
        self._demos: TensorDictBase | None = None
        self._demo_generator: torch.Generator | None = kwargs.get("generator")

    def _reset_bookkeeping(self) -> None:
        # stamp[row]: the write count that last wrote storage row `row` (-1: never). A remembered
        # (row, count) pair is still in the storage iff stamp[row] == count.
        self._stamp = np.full(self.capacity, -1, dtype=np.int64)
        self.writes = 0  # rows ever written by extend
        # The running episode of each stream: its last L+1 steps as (row, count) and the last count seen.
        self._tails: dict[tuple[str, int], list[tuple[int, int]]] = {}
        self._last_seen: dict[tuple[str, int], int] = {}
        self.relabelled_episodes = 0  # episodes that ended in success (their stored steps marked)
        self.finished_episodes = 0  # episodes ζ recorded: successes, failures, time-limit cuts
        # Trajectories that stopped without a done: a reset the batch reported (step_count 0, is_init)
        # or abandon_running_episodes().
        self.abandoned_episodes = 0

    # -- writing online data -------------------------------------------------------------------
    def add(self, data: TensorDictBase) -> int:  # type: ignore[override]
        """Add one step (a tensordict with an empty batch shape) of a single env."""
        return int(self.extend(data.unsqueeze(0)).reshape(-1)[0])

    def extend(self, tensordicts: TensorDictBase, *, update_priority: bool | None = None) -> torch.Tensor:  # type: ignore[override]
        """Write a batch (``[T]``, ``[n_envs, T]`` or collector output) and relabel the episodes it ends.

        Returns:
            The storage indices the flattened batch was written to (row-major order).

        Raises:
            InvalidParameterError: a missing reward/done key, a non-finite reward, bad shapes; nothing written.
            MissingSuccessSignalError: no success key in the batch; nothing written.
        """
        if not isinstance(tensordicts, TensorDictBase):
            raise InvalidParameterError(
                f"`tensordicts` should be a TensorDict (collector output). Received {type(tensordicts).__name__}"
            )
        if MASK_KEY in tensordicts.keys(True, True):  # split_trajs=True pads trajectories: drop the padding
            tensordicts = tensordicts[tensordicts.get(MASK_KEY)]
        steps = read_steps(tensordicts, self.success_key)  # validates before anything is written
        flat = tensordicts.reshape(-1) if tensordicts.batch_dims != 1 else tensordicts.copy()
        reward = flat.get(REWARD_KEY)
        flat.set(STEPS_KEY, torch.full(reward.shape, -1, dtype=torch.int64, device=reward.device))
        flat.set(DEMO_KEY, torch.zeros(reward.shape, dtype=torch.bool, device=reward.device))
        # A batch larger than the storage is written in pieces, so each piece's indices are distinct.
        parts = [
            super(R2ReplayBuffer, self).extend(flat[i : i + self.capacity], update_priority=update_priority)
            for i in range(0, flat.shape[0], self.capacity)
        ]
        index = torch.cat([p.reshape(-1) for p in parts])
        rows = index.cpu().numpy().astype(np.int64)
        counts = self.writes + np.arange(rows.size, dtype=np.int64)
        self._stamp[rows] = counts
        self.writes += rows.size
        self._relabel(steps, rows, counts)
        return index

    def _relabel(self, steps: Steps, rows: np.ndarray, counts: np.ndarray) -> None:
        """Close the episodes this batch ends: record them in ζ, mark the successes' last L+1 steps."""
        keep = self.horizon + 1
        ended: list[tuple[int, int, EpisodeEnd, list[tuple[int, int]]]] = []  # (time, order, end, tail)
        kind = "traj" if steps.by_traj else "env"
        done = steps.done
        fresh = steps.fresh if steps.fresh is not None else np.zeros(done.shape, dtype=bool)
        # Group the flat positions by stream (a stable sort keeps each stream's steps in time order) and
        # visit only the steps where something happens (an end, a fresh start): no loop over steps.
        by_stream = np.argsort(steps.stream, kind="stable")
        ids, first, sizes = np.unique(steps.stream, return_index=True, return_counts=True)
        groups = np.split(by_stream, np.cumsum(sizes)[:-1])
        for order, g in enumerate(np.argsort(first)):
            key, pos = (kind, int(ids[g])), groups[g]
            tail = self._tails.pop(key, [])
            start = 0
            for j in np.flatnonzero(done[pos] | fresh[pos]).tolist():
                p = int(pos[j])
                if fresh[p] and (j > start or tail):
                    # a new episode began without a done: the one before is abandoned
                    ended.append((int(steps.time[p]), order, EpisodeEnd.ABANDONED, []))
                    tail, start = [], j
                end = steps.end(p) if done[p] else None
                if end is None:
                    continue
                seg = pos[max(start, j + 1 - keep) : j + 1]
                tail = (tail + list(zip(rows[seg].tolist(), counts[seg].tolist(), strict=True)))[-keep:]
                ended.append((int(steps.time[p]), order, end, tail))
                tail, start = [], j + 1
            seg = pos[max(start, pos.size - keep) :]
            tail = (tail + list(zip(rows[seg].tolist(), counts[seg].tolist(), strict=True)))[-keep:]
            if tail:
                self._tails[key], self._last_seen[key] = tail, int(counts[pos[-1]])
            else:
                self._last_seen.pop(key, None)
        self._forget_overwritten()
        ended.sort(key=lambda e: (e[0], e[1]))
        mark_rows: list[int] = []
        mark_steps: list[int] = []
        for _, _, end, tail in ended:
            if not end.recorded:
                self.abandoned_episodes += 1
                continue
            self.schedule.record(end.success)
            self.finished_episodes += 1
            if not end.success:
                continue
            self.relabelled_episodes += 1
            for dist, (row, count) in enumerate(reversed(tail)):
                if self._stamp[row] == count:  # still in storage: not overwritten since
                    mark_rows.append(row)
                    mark_steps.append(dist)
        if mark_rows:
            shape = self.storage[0].get(STEPS_KEY).shape  # () or (1,), as the rewards were stored
            value = torch.as_tensor(mark_steps, dtype=torch.int64).reshape(-1, *shape)
            self.set_at_(STEPS_KEY, value, torch.as_tensor(mark_rows))

    def _forget_overwritten(self) -> None:
        # A running trajectory none of whose steps is still stored (e.g. abandoned, its traj id never
        # seen again) can never be relabelled: forget it, so the bookkeeping stays bounded.
        stale = [k for k, last in self._last_seen.items() if last < self.writes - self.capacity]
        for k in stale:
            self._tails.pop(k, None)
            self._last_seen.pop(k, None)

    def abandon_running_episodes(self) -> int:
        """End every running episode as ``EpisodeEnd.ABANDONED``; return how many there were.

        Note:
            Call it where your loop resets the envs mid-episode: before the first ``extend`` from a
            collector built anew (it resets its envs without a done and numbers its trajectories from
            0 again, so its first trajectories would otherwise continue the running ones), after a
            collector's ``reset()``, after ``load_state_dict`` in a run whose envs start afresh. The
            abandoned episodes are never relabelled, ζ does not record them, and
            ``abandoned_episodes`` counts them. A batch that says the env was reset —
            ``step_count`` 0 (TorchRL's ``StepCounter``, which :func:`r2wrap.torchrl.wrap_env` adds)
            or ``is_init`` (its ``InitTracker``) on a trajectory's step — is read the same way
            without this call; trajectory ids alone cannot tell a restart from a continuation.

        Example:
            >>> from tensordict import TensorDict
            >>> rb = R2ReplayBuffer(capacity=10, horizon=2, gamma=0.95, bonus=5.0)
            >>> z = torch.zeros(2, 1, dtype=torch.bool)
            >>> _ = rb.extend(TensorDict({"next": {"reward": torch.zeros(2, 1), "done": z, "is_success": z}}, [2]))
            >>> rb.abandon_running_episodes(), rb.abandoned_episodes, rb.abandon_running_episodes()
            (1, 1, 0)
        """
        running = sum(1 for tail in self._tails.values() if tail)
        self.abandoned_episodes += running
        self._tails.clear()
        self._last_seen.clear()
        return running

    def empty(self, empty_write_count: bool = True) -> None:
        """Empty the online storage and its bookkeeping (demonstrations and the schedule stay)."""
        super().empty(empty_write_count)
        self._reset_bookkeeping()

    # -- saving --------------------------------------------------------------------------------
    def _r2_state(self) -> dict[str, Any]:
        return {
            "schedule": self.schedule.state_dict(),
            "stamp": torch.from_numpy(self._stamp.copy()),
            "writes": self.writes,
            "tails": {k: list(v) for k, v in self._tails.items()},
            "last_seen": dict(self._last_seen),
            "relabelled_episodes": self.relabelled_episodes,
            "finished_episodes": self.finished_episodes,
            "abandoned_episodes": self.abandoned_episodes,
            "demos": self._demos,
        }

    def _load_r2_state(self, state: Any) -> None:
        if not isinstance(state, dict) or "stamp" not in state:
            raise InvalidParameterError("the saved state holds no R2ReplayBuffer bookkeeping (key '_r2')")
        if int(state["stamp"].numel()) != self.capacity:
            raise InvalidParameterError(
                f"the saved buffer's capacity is {int(state['stamp'].numel())}; this one's is {self.capacity}"
            )
        self.schedule.load_state_dict(state["schedule"])  # in place: R2Bonus reads this same object
        self._stamp = state["stamp"].numpy().astype(np.int64).copy()
        self.writes = int(state["writes"])
        self._tails = {k: [(int(r), int(c)) for r, c in v] for k, v in state["tails"].items()}
        self._last_seen = {k: int(v) for k, v in state["last_seen"].items()}
        self.relabelled_episodes = int(state["relabelled_episodes"])
        self.finished_episodes = int(state["finished_episodes"])
        self.abandoned_episodes = int(state.get("abandoned_episodes", 0))
        self._demos = state["demos"]

    def state_dict(self) -> dict[str, Any]:
        """TorchRL's state plus the R² bookkeeping: the schedule, running episodes and demonstrations."""
        out = super().state_dict()
        out["_r2"] = self._r2_state()
        return out

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore a state written by :meth:`state_dict`; a resumed buffer goes on exactly where it stopped.

        Raises:
            InvalidParameterError: no R² bookkeeping in the state, or another capacity.
        """
        self._load_r2_state(state_dict.get("_r2"))
        super().load_state_dict(state_dict)

    def dumps(self, path: Any) -> None:
        """TorchRL's ``dumps`` (storage, sampler, writer), plus ``r2_state.pt`` with the R² bookkeeping."""
        super().dumps(path)
        torch.save(self._r2_state(), Path(path).absolute() / "r2_state.pt")

    def loads(self, path: Any) -> None:
        """Load what :meth:`dumps` wrote.

        Raises:
            InvalidParameterError: ``r2_state.pt`` is missing (not saved by an R2ReplayBuffer) or another capacity.
        """
        file = Path(path).absolute() / "r2_state.pt"
        if not file.is_file():
            raise InvalidParameterError(f"{file} is missing: `path` was not written by R2ReplayBuffer.dumps")
        self._load_r2_state(torch.load(file, weights_only=False))  # the user's own file
        super().loads(path)

    # -- reading -------------------------------------------------------------------------------
    def labelled_rewards(self, *, demos: bool = False) -> torch.Tensor:
        """The R² reward, bonus now, of every stored online transition in storage order (``demos=True``:
        of every demonstration transition, in the order written), flat."""
        stored = self._demos if demos else (self.storage[: len(self)] if len(self) else None)
        if stored is None:
            return torch.zeros(0)
        labelled = R2Bonus(self.schedule, self.horizon, self.mode)(stored.copy())
        return labelled.get(REWARD_KEY).reshape(-1)

    @property
    def demos(self) -> TensorDictBase | None:
        """The demonstration transitions (never overwritten), or None before any was added."""
        return self._demos

    @property
    def num_demos(self) -> int:
        """How many demonstration transitions the buffer holds."""
        return 0 if self._demos is None else int(self._demos.shape[0])

    def _add_demo_rows(self, rows: TensorDictBase) -> None:
        """Append R²-marked demonstration rows (``add_demonstrations`` builds them)."""
        old = self._demos
        self._demos = rows if old is None else torch.cat([old, rows.select(*old.keys(True, True))])

    def _demo_count(self, batch_size: int) -> int:
        n_demo, n_online = self.num_demos, len(self)
        if self.demo_fraction is None:  # uniform over demos and online rows together
            if n_demo == 0:
                return 0
            p = torch.full((batch_size,), n_demo / (n_demo + n_online))
            return int(torch.bernoulli(p, generator=self._demo_generator).sum())
        k = round(batch_size * self.demo_fraction)  # exactly, every batch (as r2wrap.sb3.DemoMixReplayBuffer)
        if k and n_demo == 0:
            raise NoDemonstrationsError(
                f"`demo_fraction`={self.demo_fraction} asks for {k} demonstration rows per batch, but the buffer "
                "holds no demonstrations: call r2wrap.torchrl.add_demonstrations(rb, dataset) first, or set "
                "demo_fraction=0 (or None)"
            )
        if k < batch_size and n_online == 0:
            raise R2Error(
                f"R2ReplayBuffer holds no online transitions yet and `demo_fraction`={self.demo_fraction} asks for "
                f"{batch_size - k} online rows; extend it first (or sample demonstrations alone: rb.demos)"
            )
        return k

    # TorchRL's `_sample` is the one place where sampler, storage and transforms meet; mixing the demo
    # rows in here keeps `sample(return_info=...)`, iteration, prefetching and the "index" info as they are.
    def _sample(self, batch_size: int) -> tuple[Any, dict[str, Any]]:
        if len(self) == 0 and self.num_demos == 0:
            raise R2Error("the buffer holds no transitions yet: extend it, or add demonstrations first")
        n_demo = self._demo_count(batch_size)
        if n_demo == 0 or self._demos is None:
            return super()._sample(batch_size)
        pick = torch.randint(self.num_demos, (n_demo,), generator=self._demo_generator)
        demo = self._transform(self._demos[pick].clone())
        demo_index = torch.full((n_demo,), -1, dtype=torch.long)  # -1: not a row of the online storage
        if n_demo == batch_size:
            return demo, {"index": demo_index}
        online, info = super()._sample(batch_size - n_demo)
        common = set(demo.keys(True, True)) & set(online.keys(True, True))
        # online rows first, then the demo rows, as r2wrap.sb3.DemoMixReplayBuffer
        data = torch.cat([online.select(*common), demo.select(*common)])
        return data, {"index": torch.cat([torch.as_tensor(info["index"]).reshape(-1), demo_index])}


def _fraction(value: object) -> float | None:
    return None if value is None else check_interval("demo_fraction", value, 0, 1, note=" or None")


def _storage(capacity: object, storage: Any) -> Any:
    if (capacity is None) == (storage is None):
        raise InvalidParameterError(
            f"pass one of `capacity` (an int >= 1) or `storage` (a TorchRL storage). "
            f"Received capacity={capacity!r}, storage={storage!r}"
        )
    if storage is None:
        return LazyTensorStorage(check_int("capacity", capacity))
    if getattr(storage, "ndim", 1) != 1 or not isinstance(getattr(storage, "max_size", None), int):
        raise InvalidParameterError(
            "`storage` should be a 1-d TorchRL storage with a max_size (LazyTensorStorage(n), LazyMemmapStorage(n)). "
            f"Received {storage!r}"
        )
    return storage
