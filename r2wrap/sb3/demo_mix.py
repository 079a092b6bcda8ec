"""Replay buffers that keep the demonstrations apart and put a fixed share of them in every batch.

RLPD (Ball et al. 2023, arXiv 2302.02948) draws half of every minibatch from the demonstrations
("symmetric sampling"); with that, a plain off-policy learner uses a handful of demos that would
otherwise age out of its buffer or be a few percent of each batch. Here that is a buffer, not a
learner: any SB3 off-policy algorithm takes it through ``replay_buffer_class=``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer, NStepReplayBuffer, ReplayBuffer
from stable_baselines3.her.her_replay_buffer import HerReplayBuffer

from r2wrap.errors import InvalidParameterError, NoDemonstrationsError, R2Error
from r2wrap.sb3._gamma import require_gamma
from r2wrap.sb3.boundaries import EpisodeBoundaryMixin
from r2wrap.sb3.buffer import R2BufferMixin, R2DictReplayBuffer, R2NStepReplayBuffer, R2ReplayBuffer
from r2wrap.sb3.success_store import (
    SuccessRecorderMixin,
    SuccessShelf,
    grown_store,
    used_rows,
    validate_success_store,
    write_shelf,
)
from r2wrap.transitions import Transitions

__all__ = [
    "DemoMixDictReplayBuffer",
    "DemoMixHerReplayBuffer",
    "DemoMixMixin",
    "DemoMixNStepReplayBuffer",
    "DemoMixReplayBuffer",
    "R2DemoMixDictReplayBuffer",
    "R2DemoMixNStepReplayBuffer",
    "R2DemoMixReplayBuffer",
    "demo_rows",
    "open_demos",
    "validate_demo_fraction",
]

# Options of the R² bonus that the demo store must not get: it shares the online buffer's schedule.
_SCHEDULE_KEYS = ("bonus", "schedule", "schedule_kwargs")


def open_demos(demos: Any) -> Any:
    """``demos`` as :func:`r2wrap.sb3.add_demonstrations` takes them: a dataset id is loaded first.

    Note:
        A string is an r2wrap (Minari) dataset id, loaded with :func:`r2wrap.datasets.load` (its
        digest checked); anything else (a ``MinariDataset``, episodes, ``Transitions``) is returned as
        it is. An id keeps ``replay_buffer_kwargs`` small and readable (an rl-zoo3 YAML can name it);
        ``Cls.load`` reads the dataset again, so it must be found then too.

    Raises:
        InvalidParameterError: an id found nowhere (the message names every place looked in).
    """
    if isinstance(demos, str):
        from r2wrap.datasets import load

        return load(demos)
    return demos


def validate_demo_fraction(demo_fraction: object) -> float:
    """``demo_fraction`` as a float in [0, 1], or a named error.

    Example:
        >>> validate_demo_fraction(0.5)
        0.5
        >>> validate_demo_fraction(1.5)
        Traceback (most recent call last):
        ...
        r2wrap.errors.InvalidParameterError: `demo_fraction` should be a number in [0, 1]. Received 1.5

    Raises:
        InvalidParameterError: not a number, not finite, or outside [0, 1].
    """
    if isinstance(demo_fraction, int | float | np.floating) and not isinstance(demo_fraction, bool):
        value = float(demo_fraction)
        if 0.0 <= value <= 1.0:  # NaN fails both comparisons
            return value
    raise InvalidParameterError(f"`demo_fraction` should be a number in [0, 1]. Received {demo_fraction!r}")


def demo_rows(batch_size: int, demo_fraction: float) -> int:
    """How many of ``batch_size`` rows come from the demonstrations: ``round(batch_size · demo_fraction)``.

    Note:
        Python's ``round``: an exact half goes to the even number (5 · 0.5 → 2, 7 · 0.5 → 4).

    Example:
        >>> demo_rows(64, 0.5), demo_rows(256, 0.1), demo_rows(5, 0.5), demo_rows(10, 1.0)
        (32, 26, 2, 10)
    """
    return round(batch_size * demo_fraction)


def _cat(online: Any, demo: Any) -> Any:
    """Concatenate two samples of the same type field by field (nested samples too)."""
    if online is None or demo is None:
        if online is not None or demo is not None:
            raise R2Error("the online and demonstration samples differ in their fields")
        return None
    if isinstance(online, tuple):
        return type(online)(*(_cat(a, b) for a, b in zip(online, demo, strict=True)))
    if isinstance(online, dict):  # Dict observations: key by key
        return {key: _cat(value, demo[key]) for key, value in online.items()}
    return th.cat([online, demo], dim=0)


class DemoMixMixin(SuccessRecorderMixin):
    """Keeps demonstrations in a store of their own and draws a fixed share of every batch from it.

    Note:
        Mixed in before an SB3 buffer class (``ReplayBuffer``, ``NStepReplayBuffer``, the R²
        buffers, or a learner's buffer): the class's own arrays are the **online** ring buffer, as in
        SB3, and ``demo_buffer`` is a second instance of that class (``demo_store_class``) that holds
        only demonstrations, written once and never overwritten (the online ring may wrap any number
        of times). ``sample(n)`` returns ``n − k`` online rows (first, SB3's own sample) and then
        ``k = round(n · demo_fraction)`` demo rows (SB3's own sample of the store), concatenated; a
        sample type with an ``is_demo`` field gets it filled. With ``demo_fraction=0`` ``sample`` is
        the parent class's, draw for draw.

        Demonstrations enter through :func:`r2wrap.sb3.add_demonstrations` (it writes into
        ``demo_store``) or through ``demos=`` here, which is the form that survives
        ``model.save``/``load``: SB3 saves ``replay_buffer_kwargs`` with the model and rebuilds the
        buffer from them on load, so the demos are written again then. ``save_replay_buffer`` /
        ``load_replay_buffer`` pickle the store with the online data. The store is sized to the
        demos written first (or ``demo_buffer_size`` transitions, if larger); a later write that does
        not fit grows it (the demos already there keep their rows), so no demo is ever overwritten.

        With an R² buffer the store shares the online buffer's schedule (ζ counts online episodes
        only, one bonus b·(1−ζ) for both): before each demo sample the store is pointed at the
        online buffer's current schedule object (which a resume may have replaced) and rewrites its
        bonus rows if the value moved, as the online buffer does when an episode ends. In n-step
        buffers each demo column holds consecutive transitions (``add_demonstrations``' layout), so
        n-step sums stay inside demo episodes. ``size()`` counts online rows, as SB3 reads it;
        ``demo_size()`` counts demo rows. ``reset()`` clears the online rows, with every record the
        buffer keeps of them (:meth:`r2wrap.sb3.R2BufferMixin.reset`), and keeps the demos.

        ``demos=`` takes a dataset id too (``"r2wrap/metaworld-button-press-v3/expert-v0"``, loaded
        with :func:`r2wrap.datasets.load`), and the dataset's own R (its metadata
        ``success_reward``) is read as :func:`r2wrap.sb3.add_demonstrations` reads it: it sets the
        bonus bound of a plain store and must agree with an R² buffer's ``success_reward``.

        ``success_store=K`` (transitions, default 0: off) writes each successful online episode
        into the store too, as it ends (the paper, Section 2: a success is relabelled as a
        demonstration is), with ``demo_options`` as the demos: R² labels from the one schedule in
        an R² buffer, the same bonus or raw rewards in a plain one. At most K transitions of the
        store come from online successes: a new one evicts the oldest online-sourced episodes, never
        the demonstrations (:mod:`r2wrap.sb3.success_store`). The demo share of each batch stays
        ``demo_fraction``; the online part and ζ are as without it (ζ counts each online episode
        once, in the online ``add``). Failed, truncated and abandoned episodes never enter.
        ``demo_size()`` counts every row of the store, ``success_size()`` the online-sourced ones;
        ``save_replay_buffer`` keeps them, ``reset()`` empties them with the online rows.
    """

    demo_store_class: ClassVar[type[ReplayBuffer]]
    #: Options of the online buffer that its demo store does not take (HER's own).
    online_only_options: ClassVar[tuple[str, ...]] = ()
    size: Any  # the SB3 buffer's
    buffer_size: int
    n_envs: int
    device: th.device
    observation_space: Any
    action_space: Any

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "demo_store_class" not in cls.__dict__:
            for base in cls.__mro__[1:]:
                if issubclass(base, ReplayBuffer) and not issubclass(base, DemoMixMixin):
                    cls.demo_store_class = base
                    break

    #: Class defaults, so buffers pickled before the success store existed still load and run.
    success_store: int = 0
    success_shelf: SuccessShelf | None = None
    _demo_rows: int | None = None  # rows of the store that hold demonstrations (None: re-read before the next write)
    _shelf_dirty: bool = False  # the shelf's rows were dropped for a demo write and are due again

    def __init__(
        self,
        buffer_size: int,
        observation_space: Any,
        action_space: Any,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        *,
        demo_fraction: float = 0.5,
        demos: Any = None,
        demo_options: dict[str, Any] | None = None,
        demo_buffer_size: int | None = None,
        success_store: int = 0,
        **kwargs: Any,
    ) -> None:
        self.demo_fraction = validate_demo_fraction(demo_fraction)
        if demo_buffer_size is not None and (
            isinstance(demo_buffer_size, bool) or not isinstance(demo_buffer_size, int) or demo_buffer_size < 1
        ):
            raise InvalidParameterError(
                f"`demo_buffer_size` should be None or an integer >= 1. Received {demo_buffer_size!r}"
            )
        if demo_options is not None and not isinstance(demo_options, dict):
            raise InvalidParameterError(
                f"`demo_options` should be a dict of add_demonstrations options. Received {demo_options!r}"
            )
        cap = validate_success_store(success_store)
        # what the user wrote, for an error of the parent buffer's that shows the kwargs to write
        self._given_options = {"demo_fraction": demo_fraction, **({} if demos is None else {"demos": demos})}
        super().__init__(  # type: ignore[call-arg]
            buffer_size,
            observation_space,
            action_space,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            **kwargs,
        )
        del self._given_options  # only for that message: the demos are not kept twice
        self.demo_buffer_size = demo_buffer_size
        self.demo_buffer: ReplayBuffer | None = None
        skip = (*_SCHEDULE_KEYS, *self.online_only_options)
        self._store_kwargs = {k: v for k, v in kwargs.items() if k not in skip}
        self.demo_options = dict(demo_options or {})
        self._last_written: Transitions | None = None
        self.success_store = cap
        self.success_shelf = SuccessShelf(cap) if cap else None
        self.record_successes(cap)
        if demos is not None:
            from r2wrap.sb3.demos import _declared_success_reward, add_demonstrations

            # The dataset itself goes in, so its own R (metadata success_reward) is read as
            # add_demonstrations reads it; the store converts it once (demo_store).
            source = open_demos(demos)
            add_demonstrations(self, source, **self.demo_options)  # type: ignore[arg-type]
            written, self._last_written = self._last_written, None
            assert written is not None  # demo_store ran
            self.after_demonstrations(written)
            declared = _declared_success_reward(source)
            if declared is not None:  # online successes are labelled for the same R
                self.demo_options.setdefault("success_reward", declared)

    # -- the store ---------------------------------------------------------------------------------
    def demo_store(self, demos: Any) -> tuple[ReplayBuffer, Transitions]:
        """The buffer ``add_demonstrations`` writes ``demos`` into (made on first use, grown to fit), and the demos."""
        from r2wrap.sb3.demos import as_transitions

        t = as_transitions(demos)
        self._last_written = t
        rows = -(-len(t) // self.n_envs)
        store = self.demo_buffer
        if store is None:
            size = max(rows * self.n_envs, self.demo_buffer_size or 0)
            kwargs = dict(self._store_kwargs)
            if isinstance(self, R2BufferMixin):
                kwargs["schedule"] = self.schedule
            # The store discounts as the online part does, also when built after the model (no model
            # in sight for the R² buffers' own look-up then): the n-step, bound or return gamma.
            for name in ("gamma", "bound_gamma", "return_gamma"):
                if getattr(self, name, None) is not None:
                    kwargs.setdefault("gamma", getattr(self, name))
                    break
            store = self.demo_store_class(
                size, self.observation_space, self.action_space, device=self.device, n_envs=self.n_envs, **kwargs
            )
            self.demo_buffer = store
            return store, t
        if self._demo_rows is not None:
            # Online successes were written after the demos: new demos go right after the old ones
            # and the successes come back after them before the next sample.
            store.pos, store.full = self._demo_rows, False
            self._demo_rows = None
            self._shelf_dirty = self.success_size() > 0
        free = 0 if store.full else store.buffer_size - store.pos
        if rows > free:
            store = grown_store(store, rows - free)
            self.demo_buffer = store
        return store, t

    def _shelf_start(self, store: ReplayBuffer) -> int:
        if self._demo_rows is None:
            self._demo_rows = used_rows(store)
        return self._demo_rows

    def _write_shelf(self) -> None:
        store, shelf = self.demo_buffer, self.success_shelf
        if shelf is None:
            return
        if store is None:  # no demonstrations: the store starts with the first success
            first = shelf.transitions()
            if first is None:
                return
            store, _ = self.demo_store(first)  # made to the first success's size; write_shelf grows it
            self._last_written = None
            self._demo_rows = 0
        self.demo_buffer = write_shelf(store, self._shelf_start(store), shelf, self.demo_options)
        self._shelf_dirty = False

    def _online_success(self, episode: Transitions) -> None:
        """A successful online episode: onto the shelf, and the store's shelf rows written anew."""
        shelf = self.success_shelf
        if shelf is not None and shelf.admit(episode):
            self._write_shelf()

    def success_size(self) -> int:
        """How many of the store's transitions are online successes (0 with ``success_store=0``)."""
        return 0 if self.success_shelf is None else self.success_shelf.size

    def after_demonstrations(self, demos: Transitions) -> None:
        """Pass the learners' after-write hook (stored returns) to the store the demos went into."""
        after = getattr(self.demo_buffer, "after_demonstrations", None)
        if after is not None:
            after(demos)

    def demo_size(self) -> int:
        """How many transitions the store holds (0 before any are written), online successes included."""
        store = self.demo_buffer
        if store is not None and self._shelf_dirty:
            self._write_shelf()
        return 0 if store is None else self.demo_buffer.size() * self.n_envs  # type: ignore[union-attr]

    def _ready_store(self, n_demo: int) -> ReplayBuffer:
        if self._shelf_dirty:
            self._write_shelf()
        store = self.demo_buffer
        if store is None or store.size() == 0:
            raise NoDemonstrationsError(
                f"`demo_fraction`={self.demo_fraction} asks for {n_demo} demonstration rows per batch, but "
                f"{type(self).__name__} holds no demonstrations: pass `demos=` in replay_buffer_kwargs, call "
                "r2wrap.sb3.add_demonstrations(model.replay_buffer, demos) before learn(), or set demo_fraction=0"
            )
        store.device = self.device
        if isinstance(self, R2BufferMixin) and isinstance(store, R2BufferMixin):
            store.schedule = self.schedule  # the one schedule (a resume may have put a new object here)
            store.sync_bonus()
        return store

    def reset(self) -> None:
        """Empty the online rows and every record of them, the online successes in the store too; keep the demos."""
        super().reset()
        if self.success_shelf is not None and self.success_shelf.episodes:
            self.success_shelf.clear()
            self._write_shelf()

    # -- sampling ----------------------------------------------------------------------------------
    def sample(self, batch_size: int, env: Any = None) -> Any:
        """``batch_size − k`` online rows, then ``k = round(batch_size · demo_fraction)`` demo rows.

        Raises:
            NoDemonstrationsError: ``k > 0`` and no demonstrations were written.
        """
        n_demo = demo_rows(batch_size, self.demo_fraction)
        if n_demo == 0:
            return super().sample(batch_size, env)  # type: ignore[misc]
        store = self._ready_store(n_demo)
        n_online = batch_size - n_demo
        if n_online and self.size() == 0:
            raise R2Error(
                f"{type(self).__name__} holds no online transitions yet; sample after at least one env step "
                "(SB3's learning_starts)"
            )
        online = super().sample(n_online, env) if n_online else None  # type: ignore[misc]
        demo = store.sample(n_demo, env)
        batch = demo if online is None else _cat(online, demo)
        if "is_demo" in getattr(batch, "_fields", ()):
            flags = th.arange(batch_size, device=self.device).reshape(-1, 1) >= n_online
            batch = batch._replace(is_demo=flags)  # type: ignore[call-arg]
        return batch


class DemoMixReplayBuffer(DemoMixMixin, EpisodeBoundaryMixin, ReplayBuffer):
    """SB3's ``ReplayBuffer`` with the demonstrations kept apart and ``demo_fraction`` of every batch.

    Note:
        For any SB3 off-policy learner: ``TD3("MlpPolicy", env, replay_buffer_class=DemoMixReplayBuffer,
        replay_buffer_kwargs=dict(demo_fraction=0.5, demos=dataset))``. The demos are labelled as
        :func:`r2wrap.sb3.add_demonstrations` labels them for a plain buffer (``demo_options``: its
        keyword arguments, e.g. ``dict(relabel=False)`` for raw rewards, ``gamma`` for the bound).
        See :class:`DemoMixMixin` for how the store, sampling and saving work.

    Example:
        >>> import gymnasium as gym
        >>> from r2wrap.baselines._toy import toy_demos
        >>> buf = DemoMixReplayBuffer(100, gym.spaces.Box(-9, 9, (3,)), gym.spaces.Box(-1, 1, (1,)),
        ...                           demo_fraction=0.25, demos=toy_demos(2, 3), demo_options=dict(relabel=False))
        >>> z = -np.ones((1, 3)); a = np.zeros((1, 1))
        >>> buf.add(z, z, a, np.zeros(1), np.zeros(1), [{}])
        >>> buf.size(), buf.demo_size(), buf.demo_buffer.rewards[:6, 0]
        (1, 6, array([  0.,   0., 100.,   0.,   0., 100.], dtype=float32))
        >>> _ = np.random.seed(0); batch = buf.sample(8)
        >>> batch.observations[:, 0].tolist()  # 6 online rows (tagged -1), then 2 demo rows (episode 0 or 1)
        [-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1.0]

    Args:
        buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage: SB3's.
        demo_fraction: the share of every batch drawn from the demonstrations, in [0, 1] (0: SB3's buffer).
        demos: demonstrations to write now (a ``Transitions``, a Minari dataset or episodes).
        demo_options: keyword arguments for :func:`r2wrap.sb3.add_demonstrations`.
        demo_buffer_size: transitions the store holds at least (default: exactly the first demos).
        **kwargs: the parent buffer's (``handle_timeout_termination``, ``n_steps``, ``gamma``, R² options).

    Raises:
        InvalidParameterError: ``demo_fraction`` outside [0, 1], a bad ``demo_buffer_size`` or ``demo_options``.
    """


class DemoMixNStepReplayBuffer(DemoMixMixin, EpisodeBoundaryMixin, NStepReplayBuffer):
    """SB3's ``NStepReplayBuffer`` with the demo mix: n-step sums in each part, never across the two.

    Note:
        ``gamma``, the n-step discount, is required: SB3 passes its gamma only to its own
        ``NStepReplayBuffer``, so write ``replay_buffer_kwargs=dict(n_steps=5, gamma=model_gamma, ...)``.

    Raises:
        MissingGammaError: no ``gamma``.
    """

    def __init__(self, *args: Any, gamma: float | None = None, **kwargs: Any) -> None:
        options: dict[str, Any] = {k: kwargs[k] for k in ("demo_fraction", "demos", "n_steps") if k in kwargs}
        gamma = require_gamma(gamma, type(self).__name__, "its n-step discount", options)
        super().__init__(*args, gamma=gamma, **kwargs)


class R2DemoMixReplayBuffer(DemoMixMixin, R2ReplayBuffer):
    """:class:`r2wrap.sb3.R2ReplayBuffer` with the demo mix: one schedule, one bonus for online and demo rows.

    Note:
        ``SAC("MlpPolicy", env, gamma=0.95, replay_buffer_class=R2DemoMixReplayBuffer,
        replay_buffer_kwargs=dict(demo_fraction=0.5, demos=dataset, gamma=0.95))``. The demos get R²
        labels from the buffer's schedule (their rewards follow b·(1−ζ) as it changes); ζ counts the
        online episodes only.

    Example:
        >>> import gymnasium as gym
        >>> from r2wrap.baselines._toy import toy_demos
        >>> buf = R2DemoMixReplayBuffer(100, gym.spaces.Box(-9, 9, (3,)), gym.spaces.Box(-1, 1, (1,)),
        ...                             horizon=1, bonus=10.0, demos=toy_demos(2, 3))
        >>> buf.demo_buffer.rewards[:3, 0], buf.demo_buffer.schedule is buf.schedule
        (array([  0.,  10., 100.], dtype=float32), True)
    """


class R2DemoMixNStepReplayBuffer(DemoMixMixin, R2NStepReplayBuffer):
    """:class:`r2wrap.sb3.R2NStepReplayBuffer` with the demo mix (the bonus enters both parts' n-step sums)."""


class DemoMixDictReplayBuffer(DemoMixMixin, EpisodeBoundaryMixin, DictReplayBuffer):
    """SB3's ``DictReplayBuffer`` (Dict observations, e.g. Fetch) with the demo mix.

    Note:
        The store is a ``DictReplayBuffer`` too; demonstrations come as
        :func:`r2wrap.datasets.to_transitions` gives Dict observations (a structured array, a field
        per key) and are written key by key. ``sample`` concatenates the two parts key by key.
        Everything else is :class:`DemoMixMixin`'s.
    """


class R2DemoMixDictReplayBuffer(DemoMixMixin, R2DictReplayBuffer):
    """:class:`r2wrap.sb3.R2DictReplayBuffer` with the demo mix: one schedule, one bonus for online and demo rows."""


class DemoMixHerReplayBuffer(DemoMixMixin, HerReplayBuffer):
    """SB3's ``HerReplayBuffer`` with the demonstrations in a store of their own and ``demo_fraction`` of every batch.

    Note:
        The online part is SB3's HER buffer and its own ``sample``: HER relabels the goals of the
        online rows only (``n_sampled_goal``, ``goal_selection_strategy``, SB3's). The demo part is a
        plain ``DictReplayBuffer``: its rows keep the goals they were recorded with (each row's own
        ``desired_goal``, ``achieved_goal``) and the reward written with them (with
        ``demo_options``: R² labels, a bonus b fixed when written, since no R² schedule lives in a
        HER buffer; ``relabel=False`` for the raw rewards). So demo rows are never virtual goals,
        and their rewards are the recorded success, not ``compute_reward`` of another goal. As SB3's
        HER, the online part samples only finished episodes: ``learning_starts`` must let the first
        online episode end (or ``demo_fraction=1``). The R² bonus of the online successes is
        :class:`r2wrap.sb3.R2Callback`'s, as with SB3's buffer.
    """

    demo_store_class = DictReplayBuffer
    online_only_options = ("env", "n_sampled_goal", "goal_selection_strategy", "copy_info_dict")

    def truncate_last_trajectory(self) -> None:
        """SB3's (the running episodes end where they stopped); the recorder forgets them too."""
        if self.success_recorder is not None:
            self.success_recorder.drop()
        super().truncate_last_trajectory()
