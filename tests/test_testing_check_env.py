"""check_env: a correct env passes, and a deliberately broken env for each rule flags exactly that rule."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from r2wrap import RewardRelabelWrapper
from r2wrap.testing import EnvCheckError, Report, TaggedEnv, check_env
from r2wrap.testing.checker import RULES


def r2_env(**kwargs: Any) -> gym.Env[Any, Any]:
    return RewardRelabelWrapper(TaggedEnv(**{"success_at": 3, "max_episode_steps": 10, **kwargs}))


class ResetReturnsObsOnly(TaggedEnv):
    def reset(self, **kwargs: Any) -> Any:  # type: ignore[override]
        return super().reset(**kwargs)[0]


class StepTakesTwoActions(TaggedEnv):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def step(self, action: np.ndarray) -> Any:
        np.asarray(action).reshape(1)  # really takes one action
        return super().step(action)


class ObsOfWrongShape(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        obs, *rest = super().step(action)
        return (np.concatenate([obs, [0.0]]).astype(np.float32), *rest)


class NanReward(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        obs, reward, *rest = super().step(action)
        return (obs, float("nan") if self.t == 2 else reward, *rest)


class FloatSuccess(TaggedEnv):
    def reset(self, **kwargs: Any) -> Any:
        obs, info = super().reset(**kwargs)
        return obs, {"success": float(info["success"])}

    def step(self, action: np.ndarray) -> Any:
        *head, info = super().step(action)
        return (*head, {"success": float(info["success"])})


class ArraySuccess(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        *head, info = super().step(action)
        return (*head, {"success": np.array([info["success"], False])})


class SuccessAtReset(TaggedEnv):
    def reset(self, **kwargs: Any) -> Any:
        obs, _ = super().reset(**kwargs)
        return obs, {"success": True}


class TimeLimitAsTermination(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, reward, terminated or truncated, False, info


class SuccessOnTimeout(TaggedEnv):
    def step(self, action: np.ndarray) -> Any:
        obs, reward, terminated, truncated, info = super().step(action)
        if truncated:
            info["success"] = True
        return obs, reward, terminated, truncated, info


class UnseededNoise(TaggedEnv):
    def _obs(self) -> Any:
        obs = super()._obs()
        obs[3] = np.random.random()  # global RNG, ignores reset(seed=...)
        return obs


# rule -> an env that breaks that rule only (terminate_on_success so the other success rules hold)
BROKEN: dict[str, Any] = {
    "api": lambda: ResetReturnsObsOnly(terminate_on_success=True),
    "action-space": lambda: StepTakesTwoActions(terminate_on_success=True),
    "observation-space": lambda: ObsOfWrongShape(terminate_on_success=True),
    "reward": lambda: NanReward(success_at=5, terminate_on_success=True),
    "success-signal": lambda: TaggedEnv(success_key=None, terminate_on_success=True),
    "success-type": lambda: ArraySuccess(terminate_on_success=True),
    "success-at-reset": lambda: SuccessAtReset(terminate_on_success=True),
    "success-ends-episode": lambda: TaggedEnv(success_at=3),
    "success-seen": lambda: TaggedEnv(success_at=None, terminate_on_success=True),
    "time-limit-truncation": lambda: TimeLimitAsTermination(success_at=[3, None], terminate_on_success=True),
    "truncation-not-success": lambda: SuccessOnTimeout(success_at=[3, None], terminate_on_success=True),
    "seeding": lambda: UnseededNoise(obs_dim=4, terminate_on_success=True),
}


def test_every_rule_has_a_broken_env() -> None:
    assert set(BROKEN) == set(RULES)


@pytest.mark.parametrize("rule", sorted(BROKEN))
def test_broken_env_flags_exactly_its_rule(rule: str) -> None:
    report = check_env(BROKEN[rule]())
    assert report.rules == {rule}, str(report)
    issue = report.issues[0]
    assert issue.fix and issue.message
    assert rule in str(report)


@pytest.mark.parametrize("rule", sorted(r for r in BROKEN if r != "success-seen"))
def test_broken_env_fails(rule: str) -> None:
    report = check_env(BROKEN[rule]())
    assert not report.ok
    with pytest.raises(EnvCheckError, match=rule):
        report.raise_if_failed()


def test_float_success_is_a_warning_only() -> None:
    report = check_env(FloatSuccess(terminate_on_success=True))
    assert report.ok and report.rules == {"success-type"} and report.warnings[0].severity == "warning"


def test_never_succeeding_env_is_ok_with_a_warning() -> None:
    report = check_env(BROKEN["success-seen"]())
    assert report.ok and [w.rule for w in report.warnings] == ["success-seen"]


@pytest.mark.parametrize("n_episodes", [1, 3])
def test_wrapped_tagged_env_passes(n_episodes: int) -> None:
    report = check_env(r2_env(success_at=[3, None]), n_episodes=n_episodes)
    assert isinstance(report, Report)
    assert report.ok and not report.issues, str(report)
    assert report.episodes == n_episodes and report.success_key == "is_success"  # the wrapper's verdict, read first
    report.raise_if_failed()


def test_factory_and_gymnasium_time_limit() -> None:
    def make() -> gym.Env[Any, Any]:
        env = TaggedEnv(success_at=[2, None], max_episode_steps=100, terminate_on_success=True)
        return gym.wrappers.TimeLimit(env, max_episode_steps=4)

    report = check_env(make)
    assert report.ok and not report.issues, str(report)


def test_time_limit_without_known_limit_is_a_warning() -> None:
    class Hidden(TimeLimitAsTermination):
        def __init__(self, **kwargs: Any) -> None:
            super().__init__(**kwargs)
            self.limit = self.__dict__.pop("max_episode_steps")  # the checker cannot see it

        def __getattr__(self, name: str) -> Any:
            if name == "max_episode_steps":
                return self.__dict__["limit"]
            raise AttributeError(name)

    report = check_env(Hidden(success_at=None, terminate_on_success=True))
    assert report.rules == {"time-limit-truncation", "success-seen"}
    assert report.ok


def test_success_key_is_honoured() -> None:
    env = TaggedEnv(success_key="solved", terminate_on_success=True)
    assert check_env(env, success_key="solved").ok
    assert check_env(TaggedEnv(success_key="solved", terminate_on_success=True)).rules == {"success-signal"}


def test_wrapper_without_success_signal_is_reported_not_raised() -> None:
    report = check_env(RewardRelabelWrapper(TaggedEnv(success_key=None)))
    assert report.rules == {"success-signal"}


def test_endless_episode_is_reported() -> None:
    env = TaggedEnv(success_at=None, max_episode_steps=10**6, terminate_on_success=True)
    report = check_env(env, n_episodes=1, max_steps=20)
    assert "time-limit-truncation" in report.rules and report.ok


def test_str_names_the_fix() -> None:
    text = str(check_env(TaggedEnv(success_at=3)))
    assert "NOT ready" in text and "terminate_on_success=True" in text


@pytest.mark.parametrize(("name", "value"), [("n_episodes", 0), ("max_steps", -1), ("n_episodes", 1.5)])
def test_bad_arguments(name: str, value: Any) -> None:
    from r2wrap.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match=rf"`{name}`.*Received {value!r}"):
        check_env(r2_env(), **{name: value})


def test_not_an_env() -> None:
    from r2wrap.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="Received 3"):
        check_env(3)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="It built 3"):
        check_env(lambda: 3)  # type: ignore[arg-type, return-value]


def test_policy_drives_the_episodes() -> None:
    seen: list[np.ndarray] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        seen.append(obs)
        return np.zeros(1, dtype=np.float32)

    report = check_env(r2_env(), n_episodes=2, policy=policy)
    assert report.ok and len(seen) == report.steps == 6
    assert seen[0].tolist() == [0.0, 0.0, 0.0] and seen[1].tolist() == [0.0, 0.0, 1.0]


def test_bad_policy() -> None:
    from r2wrap.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="`policy`.*Received 3"):
        check_env(r2_env(), policy=3)  # type: ignore[arg-type]
