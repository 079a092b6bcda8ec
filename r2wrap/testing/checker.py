"""``check_env``: is an environment ready for R²? Like SB3's ``check_env``, for R²'s needs."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from r2wrap._validate import check_int
from r2wrap.errors import InvalidParameterError, MissingSuccessSignalError, R2Error
from r2wrap.success import SUCCESS_KEYS, success_key_in

__all__ = ["RULES", "EnvCheckError", "Issue", "Report", "check_env"]

#: Every rule :func:`check_env` applies, with what it asks of the env.
RULES: dict[str, str] = {
    "api": "reset() returns (obs, info) and step() returns (obs, reward, terminated, truncated, info), "
    "with bool flags and a dict info",
    "action-space": "action_space is a gymnasium Space and step() accepts its samples",
    "observation-space": "every observation reset() and step() return lies in observation_space",
    "reward": "every reward is a finite scalar",
    "success-signal": "info holds the success signal at reset and at every step",
    "success-type": "the success signal is a bool",
    "success-at-reset": "success is never reported at reset",
    "success-ends-episode": "a success step ends the episode (terminated=True): it is the final transition",
    "success-seen": "random actions reached at least one success, so the success rules could be checked",
    "time-limit-truncation": "a time limit ends an episode with truncated=True, not terminated=True",
    "truncation-not-success": "a time-limit truncation is never reported as a success",
    "seeding": "reset(seed=s) gives the same first observations every time",
}

Severity = Literal["error", "warning"]
_SEED_STEPS = 3  # steps compared after the seeded reset


class EnvCheckError(R2Error, ValueError):
    """Raised by :meth:`Report.raise_if_failed` when the env breaks one of the R² rules."""


@dataclass(frozen=True)
class Issue:
    """One broken rule.

    Attributes:
        rule: the rule's name, a key of :data:`RULES`.
        severity: "error" (R² would learn from wrong labels) or "warning" (worth a look).
        message: what was seen, and where.
        fix: what to change.
    """

    rule: str
    severity: Severity
    message: str
    fix: str

    def __str__(self) -> str:
        return f"{self.severity:<7} {self.rule}: {self.message}\n          fix: {self.fix}"


@dataclass
class Report:
    """The result of :func:`check_env`.

    Attributes:
        env: a short name of the env checked.
        issues: every broken rule, errors first.
        episodes: episodes run.
        steps: steps taken.
        success_key: the info key read for success (None when none was found).
    """

    env: str
    issues: list[Issue] = field(default_factory=list)
    episodes: int = 0
    steps: int = 0
    success_key: str | None = None

    @property
    def errors(self) -> list[Issue]:
        """The issues of severity "error"."""
        return [i for i in self.issues if i.severity == "error"]

    @property
    def warnings(self) -> list[Issue]:
        """The issues of severity "warning"."""
        return [i for i in self.issues if i.severity == "warning"]

    @property
    def ok(self) -> bool:
        """True when there is no error (warnings allowed)."""
        return not self.errors

    @property
    def rules(self) -> set[str]:
        """The names of the rules broken (errors and warnings)."""
        return {i.rule for i in self.issues}

    def __str__(self) -> str:
        verdict = "ready for R²" if self.ok else "NOT ready for R²"
        head = (
            f"{self.env}: {verdict}: {len(self.errors)} error(s), {len(self.warnings)} warning(s) "
            f"({self.episodes} episode(s), {self.steps} step(s), success key {self.success_key!r})"
        )
        return "\n".join([head, *(f"  {i}" for i in self.issues)])

    def raise_if_failed(self) -> None:
        """Raise :class:`EnvCheckError` listing the errors, if there are any."""
        if not self.ok:
            raise EnvCheckError(str(self))


class _Collector:
    """Keeps the first occurrence of each (rule, severity) and counts the rest."""

    def __init__(self) -> None:
        self.first: dict[tuple[str, Severity], Issue] = {}
        self.count: dict[tuple[str, Severity], int] = {}

    def add(self, rule: str, severity: Severity, message: str, fix: str) -> None:
        key = (rule, severity)
        self.count[key] = self.count.get(key, 0) + 1
        self.first.setdefault(key, Issue(rule, severity, message, fix))

    def issues(self) -> list[Issue]:
        out = []
        for key, issue in self.first.items():
            more = self.count[key] - 1
            msg = issue.message + (f" (and {more} more time(s))" if more else "")
            out.append(Issue(issue.rule, issue.severity, msg, issue.fix))
        return sorted(out, key=lambda i: (i.severity != "error", list(RULES).index(i.rule)))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    x, y = np.asarray(a), np.asarray(b)
    return x.shape == y.shape and bool(np.array_equal(x, y, equal_nan=x.dtype.kind == "f"))


def _describe_obs(obs: Any) -> str:
    if isinstance(obs, Mapping):
        return "{" + ", ".join(f"{k!r}: {_describe_obs(v)}" for k, v in obs.items()) + "}"
    arr = np.asarray(obs)
    return f"shape {arr.shape} dtype {arr.dtype}"


def _time_limit(env: gym.Env[Any, Any]) -> int | None:
    e: Any = env
    while e is not None:
        for name in ("_max_episode_steps", "max_episode_steps", "max_path_length"):
            value = getattr(e, "__dict__", {}).get(name)  # instance attributes only, never a property
            if isinstance(value, int | np.integer) and not isinstance(value, bool) and value > 0:
                return int(value)
        spec = getattr(e, "spec", None)
        if spec is not None and getattr(spec, "max_episode_steps", None):
            return int(spec.max_episode_steps)
        e = getattr(e, "env", None)
    return None


def _first_observations(env: gym.Env[Any, Any], seed: int) -> list[Any]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(_SEED_STEPS):
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        out.append(obs)
        if terminated or truncated:
            break
    return out


class _Checker:
    def __init__(
        self,
        env: gym.Env[Any, Any],
        seed: int,
        success_key: str | None,
        max_steps: int,
        policy: Callable[[Any], Any] | None = None,
    ) -> None:
        self.env, self.seed, self.success_key, self.max_steps = env, seed, success_key, max_steps
        self.policy = policy
        self.last_obs: Any = None
        self.out = _Collector()
        self.report = Report(env=_name(env))
        self.key: str | None = success_key
        self.signal_missing = False
        self.successes = 0

    # -- one reset / one step ---------------------------------------------------------------
    def success_of(self, info: Any, where: str, at_reset: bool) -> bool:
        if not isinstance(info, dict):
            return False
        key = self.key
        if key is None:
            key = success_key_in(info)
            self.key = key
        if key is None or key not in info:
            self.signal_missing = True
            wanted = [self.success_key] if self.success_key else list(SUCCESS_KEYS)
            self.out.add(
                "success-signal",
                "error",
                f"info at {where} has keys {sorted(info)}, none of {wanted}",
                "put the success flag in info (e.g. info['success'] = bool(solved)) at reset and every step, "
                "or name its key with success_key=",
            )
            return False
        value = info[key]
        if not isinstance(value, bool | np.bool_):
            if isinstance(value, int | float | np.integer | np.floating) and value in (0, 1):
                self.out.add(
                    "success-type",
                    "warning",
                    f"info[{key!r}] at {where} is {value!r} ({type(value).__name__}), not a bool",
                    f"report bool(...) in info[{key!r}]; r2wrap reads it as bool",
                )
            else:
                self.out.add(
                    "success-type",
                    "error",
                    f"info[{key!r}] at {where} is {value!r} ({type(value).__name__}), not a bool",
                    f"report a single bool in info[{key!r}]",
                )
                self.signal_missing = True  # unreadable: the success rules cannot be judged
                return False
        success = bool(value)
        if at_reset and success:
            self.out.add(
                "success-at-reset",
                "error",
                f"info[{key!r}] is True at {where}",
                f"report info[{key!r}] = False at reset: success can only follow a step",
            )
        return success

    def check_obs(self, obs: Any, where: str) -> None:
        space = self.env.observation_space
        try:
            inside = space.contains(obs)
        except Exception:  # a malformed observation may make contains() itself fail
            inside = False
        if not inside:
            self.out.add(
                "observation-space",
                "error",
                f"the observation at {where} ({_describe_obs(obs)}) is not in observation_space {space}",
                "return observations of the space's shape and dtype, within its bounds, or fix observation_space",
            )

    def reset(self, episode: int) -> bool:
        where = f"reset of episode {episode}"
        result = self.env.reset(seed=self.seed) if episode == 0 else self.env.reset()
        if not (isinstance(result, tuple) and len(result) == 2 and isinstance(result[1], dict)):
            self.out.add(
                "api",
                "error",
                f"reset() returned {type(result).__name__} {_short(result)}, not (obs, info)",
                "return (observation, info_dict) from reset() (gymnasium >= 0.26 API)",
            )
            return False
        self.check_obs(result[0], where)
        self.last_obs = result[0]
        self.success_of(result[1], where, at_reset=True)
        return True

    def step(self, episode: int, t: int) -> tuple[bool, bool, bool] | None:
        where = f"episode {episode} step {t}"
        action = self.env.action_space.sample() if self.policy is None else self.policy(self.last_obs)
        try:
            result = self.env.step(action)
        except MissingSuccessSignalError as exc:
            self.signal_missing = True
            self.out.add("success-signal", "error", str(exc), "put the success flag in info, or pass success_key=")
            return None
        except Exception as exc:
            self.out.add(
                "action-space",
                "error",
                f"step() raised {type(exc).__name__}: {exc} on the action {_short(action)}",
                "make action_space describe the actions step() accepts",
            )
            return None
        if not (isinstance(result, tuple) and len(result) == 5):
            self.out.add(
                "api",
                "error",
                f"step() returned {type(result).__name__} {_short(result)}, not 5 values",
                "return (obs, reward, terminated, truncated, info) from step() (gymnasium >= 0.26 API)",
            )
            return None
        obs, reward, terminated, truncated, info = result
        if not (isinstance(terminated, bool | np.bool_) and isinstance(truncated, bool | np.bool_)):
            self.out.add(
                "api",
                "error",
                f"terminated={terminated!r}, truncated={truncated!r} at {where} are not bools",
                "return bool terminated and truncated flags",
            )
            return None
        if not isinstance(info, dict):
            self.out.add("api", "error", f"info at {where} is {type(info).__name__}", "return a dict info")
            return None
        self.check_obs(obs, where)
        self.last_obs = obs
        if not _finite_scalar(reward):
            self.out.add(
                "reward",
                "error",
                f"reward at {where} is {reward!r}",
                "return a finite scalar reward (R on the success step, 0 elsewhere for R²)",
            )
        success = self.success_of(info, where, at_reset=False)
        return success, bool(terminated), bool(truncated)

    # -- the whole run ----------------------------------------------------------------------
    def run(self, n_episodes: int) -> None:
        space_ok = isinstance(self.env.observation_space, gym.spaces.Space)
        if not isinstance(self.env.action_space, gym.spaces.Space):
            self.out.add(
                "action-space",
                "error",
                f"action_space is {self.env.action_space!r}",
                "set action_space to a gymnasium.spaces.Space",
            )
            return
        if not space_ok:
            self.out.add(
                "observation-space",
                "error",
                f"observation_space is {self.env.observation_space!r}",
                "set observation_space to a gymnasium.spaces.Space",
            )
            return
        self.env.action_space.seed(self.seed)
        limit = _time_limit(self.env)
        timeout_lengths: list[int] = []
        for episode in range(n_episodes):
            if not self.reset(episode):
                return
            self.report.episodes += 1
            for t in range(1, self.max_steps + 1):
                outcome = self.step(episode, t)
                if outcome is None:
                    return
                self.report.steps += 1
                success, terminated, truncated = outcome
                self.successes += success
                self.judge_step(episode, t, success, terminated, truncated, limit)
                if terminated and not success:
                    timeout_lengths.append(t)
                if terminated or truncated:
                    break
            else:
                self.out.add(
                    "time-limit-truncation",
                    "warning",
                    f"episode {episode} did not end within {self.max_steps} steps",
                    "wrap the env in gymnasium.wrappers.TimeLimit so episodes end with truncated=True",
                )
        if limit is None and len(timeout_lengths) >= 2 and len(set(timeout_lengths)) == 1:
            self.out.add(
                "time-limit-truncation",
                "warning",
                f"{len(timeout_lengths)} failed episodes all ended with terminated=True at step {timeout_lengths[0]}",
                "if that is a time limit, report it as truncated=True (terminated=False)",
            )
        if self.successes == 0 and not self.signal_missing:
            self.out.add(
                "success-seen",
                "warning",
                f"no success in {self.report.episodes} episode(s) of "
                + ("random actions" if self.policy is None else "the policy's actions"),
                "pass policy= (e.g. a scripted expert: r2wrap.experts.for_task(task); `r2wrap check --expert`) "
                "so that successes happen and the success rules are checked",
            )

    def judge_step(
        self, episode: int, t: int, success: bool, terminated: bool, truncated: bool, limit: int | None
    ) -> None:
        where = f"episode {episode} step {t}"
        if success and truncated and not terminated:
            self.out.add(
                "truncation-not-success",
                "error",
                f"success is reported at {where}, which ends by truncation (terminated=False)",
                "report success only when the task is solved, and then end with terminated=True; "
                "a time limit is never a success",
            )
        elif success and not terminated:
            self.out.add(
                "success-ends-episode",
                "error",
                f"success at {where} did not end the episode",
                "wrap with r2wrap.RewardRelabelWrapper(env, terminate_on_success=True) or end the episode on success",
            )
        if terminated and not success and limit is not None and t == limit:
            self.out.add(
                "time-limit-truncation",
                "error",
                f"{where} reached the time limit ({limit}) with terminated=True, truncated={truncated}",
                "end time-limited episodes with truncated=True, terminated=False (gymnasium.wrappers.TimeLimit)",
            )

    def seeding(self, copies: tuple[gym.Env[Any, Any], gym.Env[Any, Any]] | None) -> None:
        a, b = copies if copies is not None else (self.env, self.env)
        try:
            first, second = _first_observations(a, self.seed), _first_observations(b, self.seed)
        except Exception:  # broken reset/step: the main run reports it
            return
        if len(first) != len(second) or not all(_same(x, y) for x, y in zip(first, second, strict=False)):
            k = next((i for i, (x, y) in enumerate(zip(first, second, strict=False)) if not _same(x, y)), 0)
            what = "the reset observation" if k == 0 else f"the observation after step {k}"
            self.out.add(
                "seeding",
                "error",
                f"two runs from reset(seed={self.seed}) with the same seeded actions differ at {what}",
                "call super().reset(seed=seed) in reset() and draw all randomness from self.np_random",
            )


def _finite_scalar(value: Any) -> bool:
    arr = np.asarray(value)
    return arr.ndim == 0 and arr.dtype.kind in "biuf" and math.isfinite(float(arr))


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _name(env: Any) -> str:
    names: list[str] = []
    e = env
    while e is not None and len(names) < 6:
        names.append(type(e).__name__)
        e = getattr(e, "env", None)
    return "(".join(names) + ")" * (len(names) - 1)


def _fresh_copies(
    env: gym.Env[Any, Any], factory: Callable[[], gym.Env[Any, Any]] | None
) -> tuple[gym.Env[Any, Any], gym.Env[Any, Any]] | None:
    try:
        if factory is not None:
            return factory(), factory()
        return copy.deepcopy(env), copy.deepcopy(env)
    except Exception:  # not copyable (some simulators): compare two resets of the env itself
        return None


def check_env(
    env: gym.Env[Any, Any] | Callable[[], gym.Env[Any, Any]],
    *,
    seed: int = 0,
    n_episodes: int = 5,
    success_key: str | None = None,
    max_steps: int = 1000,
    policy: Callable[[Any], Any] | None = None,
) -> Report:
    """Check that ``env`` is ready for R², and report what to change.

    Note:
        The rules are those of :data:`RULES`: the success signal exists and is a bool at reset and
        every step (``success_key``, else ``"success"`` or ``"is_success"`` as
        :class:`~r2wrap.RewardRelabelWrapper` reads it), success is never reported at reset, a
        success step ends the episode, time limits come as truncations and never as successes,
        observations lie in ``observation_space``, rewards are finite, and the same seed gives the
        same first observations (compared on two fresh copies of the env: made by ``env`` when it is
        a factory, else deep copies taken before anything else, else two resets of ``env``). The
        run takes ``n_episodes`` episodes of seeded random actions (or of ``policy``'s, e.g. a
        scripted expert, where random actions never succeed), each at most ``max_steps`` long. An
        env that raises does not crash the check: the exception becomes an error.

    Example:
        >>> from r2wrap import RewardRelabelWrapper
        >>> from r2wrap.testing import TaggedEnv
        >>> print(check_env(RewardRelabelWrapper(TaggedEnv(success_at=3))))
        RewardRelabelWrapper(TaggedEnv): ready for R²: 0 error(s), 0 warning(s) (5 episode(s), ...)
        >>> report = check_env(TaggedEnv(success_at=3))   # Meta-World style: success does not end the episode
        >>> report.ok, sorted(report.rules)
        (False, ['success-ends-episode'])

    Args:
        env: the env, or a function without arguments that builds it.
        seed: the seed of the resets and of the random actions.
        n_episodes: episodes to run (≥ 1).
        success_key: the info key that holds success, if not one of :data:`~r2wrap.SUCCESS_KEYS`.
        max_steps: the longest an episode may run before the check gives up on it.
        policy: a function ``obs -> action`` to act with instead of random actions (the seeding
            rule always uses seeded random actions).

    Returns:
        A :class:`Report`: ``report.ok``, ``report.errors``, ``report.warnings``, ``str(report)``,
        ``report.raise_if_failed()``.

    Raises:
        InvalidParameterError: ``n_episodes`` or ``max_steps`` < 1, or ``env`` neither an env nor a factory.
    """
    check_int("n_episodes", n_episodes)
    check_int("max_steps", max_steps)
    factory = None
    if not isinstance(env, gym.Env):
        if not callable(env):
            raise InvalidParameterError(
                f"`env` should be a gymnasium.Env or a function that builds one. Received {env!r}"
            )
        factory = env
        env = factory()
        if not isinstance(env, gym.Env):
            raise InvalidParameterError(f"`env` should build a gymnasium.Env. It built {env!r}")
    copies = _fresh_copies(env, factory)
    if policy is not None and not callable(policy):
        raise InvalidParameterError(f"`policy` should be a function obs -> action. Received {policy!r}")
    checker = _Checker(env, seed, success_key, max_steps, policy)
    checker.run(n_episodes)
    if copies is not None or not checker.out.first:
        checker.seeding(copies)
    for c in copies or ():
        c.close()
    checker.report.issues = checker.out.issues()
    checker.report.success_key = checker.key
    return checker.report
