"""``RewardRelabelWrapper``: put any env in R² form (sparse R on success, end on success)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from r2wrap._validate import check_flag
from r2wrap.bound import default_bonus, max_bonus, validate_gamma, validate_horizon, validate_success_reward
from r2wrap.episodes import EpisodeEnd, episode_end
from r2wrap.errors import InvalidParameterError, MissingSuccessSignalError
from r2wrap.relabel import Mode, relabel_rewards, validate_mode
from r2wrap.schedule import BonusSchedule, make_schedule
from r2wrap.success import SUCCESS_KEYS, read_success

__all__ = ["SUCCESS_KEYS", "RewardRelabelWrapper"]

SuccessFn = Callable[[Any, SupportsFloat, bool, bool, dict[str, Any]], bool]


class _Private:
    """The default of ``schedule``: the wrapper keeps a private schedule (distinct from an explicit None)."""

    def __repr__(self) -> str:
        return "PRIVATE"


#: ``schedule``'s default: a private schedule. An explicit ``schedule=None`` is refused, as it is most
#: likely a learner's schedule that does not exist yet.
PRIVATE: Any = _Private()

# What ``env.spec`` holds in place of an argument it cannot carry: a plain string, so the spec still
# pickles and goes through ``to_json()`` (Minari stores it), and a rebuild from it is refused by name
# instead of falling back to another success signal or another schedule.
_NOT_RECORDED = "<not recorded in env.spec: "


def _import_path(fn: object) -> str | None:
    """``"module:qualname"`` if importing it gives ``fn`` back (a module-level function), else None."""
    module, qualname = getattr(fn, "__module__", None), getattr(fn, "__qualname__", None)
    if not isinstance(module, str) or not isinstance(qualname, str) or "<" in qualname:
        return None  # a lambda, a nested function (<locals>), a callable object
    path = f"{module}:{qualname}"
    try:
        found = _load_success_fn(path)
        same = found is fn or bool(found == fn)
    except Exception:  # anything that does not import back is simply not recordable
        return None
    return path if same else None


def _load_success_fn(path: str) -> SuccessFn:
    """The callable an import path ``"module:qualname"`` names."""
    module, sep, qualname = path.partition(":")
    if not sep or not module or not qualname:
        raise InvalidParameterError(
            f"`success_fn` should be callable or an import path 'module:function'. Received {path!r}"
        )
    try:
        found: Any = importlib.import_module(module)
        for attr in qualname.split("."):
            found = getattr(found, attr)
    except (ImportError, AttributeError) as exc:
        raise InvalidParameterError(f"`success_fn` {path!r} does not import: {exc}") from None
    if not callable(found):
        raise InvalidParameterError(f"`success_fn` {path!r} names {found!r}, which is not callable")
    return found  # type: ignore[no-any-return]


def _recorded_success_fn(fn: SuccessFn | str | None) -> str | None:
    """What ``env.spec`` records for ``success_fn``: None, its import path, or a refusal."""
    if fn is None or isinstance(fn, str):
        return fn
    path = _import_path(fn)
    if path is not None:
        return path
    what = getattr(fn, "__qualname__", None) or type(fn).__name__
    return (
        f"{_NOT_RECORDED}success_fn {what} cannot be imported by name> "
        "(gym.make(env.spec) cannot rebuild the same success signal: define the function at module level "
        "or pass success_fn='module:function', then build the env again)"
    )


def _refuse_unrecorded(name: str, value: object) -> None:
    if isinstance(value, str) and value.startswith(_NOT_RECORDED):
        raise InvalidParameterError(
            f"`{name}` was not recorded in the env spec this env is rebuilt from, so gym.make(spec) would "
            f"build an env with another {'success signal' if name == 'success_fn' else 'schedule'}: {value!r}"
        )


class RewardRelabelWrapper(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Sparse reward R on the success step, 0 otherwise; the episode ends on success.

    Note:
        Success comes from ``success_fn(obs, reward, terminated, truncated, info)`` if given, else from
        ``info[success_key]``, else from the first of :data:`SUCCESS_KEYS` the info holds:
        ``info["is_success"]`` (Gymnasium-Robotics, panda-gym), then ``info["success"]`` (Meta-World),
        the order every r2wrap layer reads (:mod:`r2wrap.success`). An env with none of them gets
        :class:`~r2wrap.errors.MissingSuccessSignalError` on the first step. A time-limit
        truncation is never a success (:class:`r2wrap.episodes.EpisodeEnd`): with
        ``terminate_on_success=False`` a success on the last, truncated step keeps its reward R
        but the episode is reported and counted as not successful (``is_success`` False on that
        step, no bonus), as every learner-side layer counts it, because the learner bootstraps
        through it. Each step's info gets ``env_reward`` (the env's own reward)
        and ``is_success`` (read by SB3's ``rollout/success_rate``); the step that ends an episode
        gets ``info["r2"]`` with ``success``, ``length``, ``bonus``, ``rewards`` (the episode's
        rewards relabelled, a tuple) and ``success_rate`` (ζ).

        **Who owns ζ.** The wrapper never changes what the learner stores: relabelling happens
        learner-side (:class:`r2wrap.sb3.R2Callback`, :class:`r2wrap.sb3.R2ReplayBuffer` or
        :class:`r2wrap.EpisodeRelabeler`), and that object owns the one schedule whose ζ counts the
        episodes of every sub-env. ``info["r2"]`` is a report. Without ``schedule`` the wrapper keeps
        a private one (right for a single env in a loop of your own); in a vector env pass the
        learner's schedule (``schedule=callback.schedule``) to every sub-env that runs in this
        process (``gym.vector.SyncVectorEnv``, SB3's ``DummyVecEnv``), and the wrapper then only reads
        it, so the report matches what the learner writes. Sub-envs in other processes
        (``SubprocVecEnv``, ``AsyncVectorEnv``) cannot see it and report their private ζ.

        **Rebuilding from** ``env.spec``. The spec records every argument, so ``gym.make(env.spec)``
        (after pickling or ``to_json()`` too, as Minari's ``recover_environment()`` does) builds the
        same env: a ``success_fn`` is recorded by its import path ``"module:function"``. Two things no
        spec can carry are recorded as a marker instead, and the rebuild raises
        :class:`~r2wrap.errors.InvalidParameterError` saying so rather than build an env with another
        success signal: a ``success_fn`` that cannot be imported by name (a lambda, a nested function,
        a callable object) and a learner's ``schedule`` (live state). Build such an env again by hand.

    Example:
        >>> from r2wrap.testing.envs import TaggedEnv
        >>> env = RewardRelabelWrapper(TaggedEnv(success_at=3), horizon=2, bonus=10.0)
        >>> _ = env.reset(seed=0)
        >>> for _ in range(3):
        ...     obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        >>> reward, terminated, info["r2"]["rewards"]
        (100.0, True, (10.0, 10.0, 100.0))

    Args:
        env: the env to wrap.
        success_reward: R (> 0), given on the success step.
        terminate_on_success: end the episode at the first success.
        success_key: the info key that holds success, if not one of :data:`SUCCESS_KEYS`.
        success_fn: a function ``(obs, reward, terminated, truncated, info) -> bool``, or its import
            path ``"module:function"``.
        keep_env_reward: pass the env's own reward through instead of the sparse one.
        horizon: L, the number of steps before a success that get the bonus (not the episode length);
            for the report in ``info["r2"]``.
        bonus: b for a private schedule (default: the largest eq. (1) allows for R, L and ``gamma``).
        gamma: the learner's discount, for the bound (None: the undiscounted bound R/L, with an
            :class:`~r2wrap.errors.UndiscountedBoundWarning` at the first report, when neither
            ``bonus`` nor ``schedule`` is given).
        schedule: a schedule owned by the learner, read only (default: a private schedule; an
            explicit None is refused).
        mode: "add" or "replace".
        allow_above_bound: let a private schedule's ``bonus`` exceed eq. (1), with a warning
            (:class:`~r2wrap.BonusSchedule`'s check); refused beside ``schedule``.

    Raises:
        InvalidParameterError: R ≤ 0, L < 1, b < 0, γ outside (0, 1], an unknown mode,
            ``schedule=None`` passed explicitly, a ``success_fn`` that is neither callable nor an
            import path that imports; a rebuild from a spec that could not record ``success_fn`` or
            ``schedule``.
        BonusAboveBoundError: b above eq. (1) without ``allow_above_bound``.
        MissingSuccessSignalError: on the first step, when no success signal is found.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        success_reward: float = 100.0,
        terminate_on_success: bool = True,
        *,
        success_key: str | None = None,
        success_fn: SuccessFn | str | None = None,
        keep_env_reward: bool = False,
        horizon: int = 5,
        bonus: float | None = None,
        gamma: float | None = None,
        schedule: BonusSchedule = PRIVATE,
        mode: Mode = "add",
        allow_above_bound: bool = False,
    ) -> None:
        _refuse_unrecorded("success_fn", success_fn)
        _refuse_unrecorded("schedule", schedule)
        if success_fn is not None and not isinstance(success_fn, str) and not callable(success_fn):
            raise InvalidParameterError(
                f"`success_fn` should be callable or an import path 'module:function'. Received {success_fn!r}"
            )
        # env.spec records every argument, so gym.make(env.spec) rebuilds the same env: success_fn by
        # its import path, and in place of what no spec can carry (a lambda, a learner's live schedule)
        # a marker that makes the rebuild fail by name. The three are recorded only when given, so the
        # spec of an env without them (a shipped dataset's env_spec) is what it always was.
        recorded: dict[str, Any] = {}
        if success_fn is not None:
            recorded["success_fn"] = _recorded_success_fn(success_fn)
        if allow_above_bound is not False:
            recorded["allow_above_bound"] = allow_above_bound
        if schedule is not PRIVATE:
            recorded["schedule"] = (
                f"{_NOT_RECORDED}a learner's schedule is live state the spec cannot carry> (gym.make(env.spec) "
                "cannot rebuild an env that reads it: build the env again with "
                "RewardRelabelWrapper(env, schedule=<the learner's schedule>, ...) or make_env(task, schedule=...))"
            )
        gym.utils.RecordConstructorArgs.__init__(
            self,
            success_reward=success_reward,
            terminate_on_success=terminate_on_success,
            success_key=success_key,
            keep_env_reward=keep_env_reward,
            horizon=horizon,
            bonus=bonus,
            gamma=gamma,
            mode=mode,
            **recorded,
        )
        gym.Wrapper.__init__(self, env)
        self.success_reward = validate_success_reward(success_reward)
        self.horizon = validate_horizon(horizon)
        self.mode = validate_mode(mode)
        fn = _load_success_fn(success_fn) if isinstance(success_fn, str) else success_fn
        self.success_key, self.success_fn = success_key, fn
        self.terminate_on_success, self.keep_env_reward = bool(terminate_on_success), bool(keep_env_reward)
        self.gamma = validate_gamma(gamma)
        if schedule is None:
            raise InvalidParameterError(
                "`schedule` is None: pass the learner's schedule (R2Callback(...).schedule, R2ReplayBuffer's "
                "`.schedule` or EpisodeRelabeler's `.schedule` exist once built), or leave `schedule` out for a "
                "private one"
            )
        if schedule is not PRIVATE and not isinstance(schedule, BonusSchedule):
            raise InvalidParameterError(f"`schedule` should be an r2wrap.BonusSchedule. Received {schedule!r}")
        shared: BonusSchedule | None = None if schedule is PRIVATE else schedule
        self.owns_schedule = shared is None
        # Without gamma the private schedule's default bonus is the undiscounted bound; say so when
        # it is first reported (an env built only to be stepped by a learner never reports it).
        self._warn_undiscounted = shared is None and bonus is None and gamma is None
        if self._warn_undiscounted:
            bonus = max_bonus(self.success_reward, self.horizon)
        # only an explicit True reaches make_schedule, which refuses it beside a learner's schedule
        # (that schedule was checked, or not, where it was built)
        above: dict[str, Any] = (
            {"allow_above_bound": True} if check_flag("allow_above_bound", allow_above_bound) else {}
        )
        self.schedule = make_schedule(shared, bonus, self.horizon, self.success_reward, gamma, **above)
        self._rewards: list[float] = []

    def _success(self, obs: Any, reward: SupportsFloat, term: bool, trunc: bool, info: dict[str, Any]) -> bool:
        if self.success_fn is not None:
            return bool(self.success_fn(obs, reward, term, trunc, info))
        keys = (self.success_key,) if self.success_key is not None else SUCCESS_KEYS
        success = read_success(info, keys)
        if success is not None:
            return success
        raise MissingSuccessSignalError(
            f"{self.env} reports no success: its info has keys {sorted(info)}, none of {list(keys)}. "
            "Pass `success_key=` naming the info key that holds success, or "
            "`success_fn=lambda obs, reward, terminated, truncated, info: ...`"
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        """Reset the env and start a new episode record."""
        self._rewards = []
        obs, info = self.env.reset(seed=seed, options=options)
        info["is_success"] = False
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; the reward is R on success, else 0 (or the env's own with ``keep_env_reward``)."""
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        success = self._success(obs, env_reward, terminated, truncated, info)
        reward = float(env_reward) if self.keep_env_reward else (self.success_reward if success else 0.0)
        if not np.isfinite(reward):
            raise InvalidParameterError(
                f"the env returned a non-finite reward {env_reward!r} at step {len(self._rewards)}"
            )
        terminated = bool(terminated) or (success and self.terminate_on_success)
        end = episode_end(terminated, bool(truncated), success)
        # A truncation is never a success: on a time-limit step that does not terminate,
        # is_success is False even if the success signal is on (EpisodeEnd.TRUNCATED).
        info["env_reward"], info["is_success"] = float(env_reward), success if end is None else end.success
        self._rewards.append(reward)
        if end is not None:
            self._report(info, end)
        return obs, reward, terminated, bool(truncated), info

    def _report(self, info: dict[str, Any], end: EpisodeEnd) -> None:
        success = end.success
        if self._warn_undiscounted:
            self._warn_undiscounted = False
            default_bonus(self.success_reward, self.horizon, None, owner="RewardRelabelWrapper", stacklevel=4)
        bonus = self.schedule.value if success else 0.0
        rewards = np.asarray(self._rewards, dtype=np.float64)
        info["r2"] = {
            "success": success,
            "length": int(rewards.size),
            "bonus": bonus,
            # a tuple, not an array: episodes differ in length, and gymnasium's vector envs stack
            # array infos as if they had one shape (they keep other objects in an object array)
            "rewards": tuple(relabel_rewards(rewards, success, self.horizon, bonus, mode=self.mode).tolist()),
            "success_rate": self.schedule.success_rate,
        }
        if self.owns_schedule:
            self.schedule.record(success)
        self._rewards = []
